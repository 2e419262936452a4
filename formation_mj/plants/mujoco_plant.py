"""The MuJoCo plants: the controller driving vessels simulated by MuJoCo.

``mujoco``: MuJoCo's fluid model off; a passive-force callback adds, for every vessel,
``M * a`` where ``M = diag(m, m, izz)`` is read back from the compiled model and ``a`` is
the generalized acceleration that model (1b) gives without the inputs
(``plants.model.fleet_rhs`` with tau = 0: the paper's f_x, f_y, f_omega, the disturbances,
and the rotating-frame terms ``omega x v`` that slide joints do not have), and the held
surge force ``m11 tau1`` along the body x axis (``CompiledScene.thrust``: the hull's surge
motor, applied at every RK4 stage as the motor was; the force is ``data.ctrl`` of the
vessel's ``surge`` actuator, limited to its ``ctrlrange``); the yaw motor adds ``m33 tau2``
about z. So MuJoCo's RK4 integrates exactly (1a)-(1b), in the same coordinates as the
model plant.

``mujoco-fluid``: MuJoCo's ellipsoid fluid model on each hull (calibrated drag, its own
velocity-dependent added-mass terms) supplies all hydrodynamics; the body has mass m11 in
both surge and sway (MuJoCo applies no added-mass inertia) and yaw inertia m33; the
callback adds only the disturbances, as forces ``m * delta``, and the surge force. The controller keeps its
nominal paper model: physics it was not designed on.

``engine``: ``"native"`` runs the callback in C (``formation_mj.native``, the same
equations as ``fleet_rhs``), on which ``formation_mj.native.loop`` can run the whole control loop in C;
``"python"`` is the reference implementation; ``"auto"`` takes native where it builds.
"""

from __future__ import annotations

import contextlib
import ctypes
from typing import Any

import mujoco
import numpy as np

from formation_mj.config.scene import ENGINES
from formation_mj.dynamics.vessel import coefficients
from formation_mj.errors import PlantError
from formation_mj.plants.base import PlantDiverged, whole_steps
from formation_mj.plants.callback import native_can_chain, native_forces, passive_forces
from formation_mj.plants.fluid import calibrate
from formation_mj.plants.mjcf import CompiledScene, compile_plant
from formation_mj.plants.model import environment_delta, fleet_rhs
from formation_mj.config.specs import PlantSpec

__all__ = ["MujocoPlant", "resolve_engine"]


def resolve_engine(engine: str) -> tuple[str, str]:
    """``(engine, why)``: "native" or "python", and why auto fell back to Python ("" if not)."""
    if engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r} (known: {', '.join(ENGINES)})")
    if engine == "python":
        return "python", ""
    from formation_mj import native

    try:
        native.load()
    except native.NativeUnavailable as exc:
        if engine == "native":
            raise
        return "python", str(exc)
    if not native_can_chain():
        if engine == "native":
            raise RuntimeError("a Python passive callback is installed: the native engine cannot chain to it")
        return "python", "a Python passive callback is installed"
    return "native", ""

_WARNINGS = {int(v): name for name, v in mujoco.mjtWarning.__members__.items() if name != "mjNWARNING"}


class MujocoPlant:
    """A fleet in MuJoCo, paper forces (``fluid=False``) or MuJoCo's fluid model."""

    def __init__(
        self, spec: PlantSpec, *, fluid: bool = False, compiled: CompiledScene | None = None, engine: str = "auto"
    ):
        self.name = "mujoco-fluid" if fluid else "mujoco"
        self.spec = spec
        if spec.has_crafts:
            raise PlantError(f"{spec.source}: crafts run on plants.craft_loop.CraftLoopPlant (closed_loop.build_plant)")
        try:
            self.engine, self.engine_note = resolve_engine(engine)
        except RuntimeError as exc:  # "native" asked for (scene or caller) and unavailable here
            raise PlantError(f"{spec.source}: simulation.engine: native engine unavailable: {exc}") from None
        self.fluid = fluid
        self.calibration = calibrate(spec) if fluid else None
        self.compiled = compiled or compile_plant(spec, fluid=self.calibration)
        self.model = self.compiled.model
        self.data = mujoco.MjData(self.model)
        self.step = spec.physics_step
        self.coeffs = coefficients(list(spec.models))
        self.field = spec.disturbance_field()
        self.environment = spec.environment_field()  # the sea and wind, or None
        self._qpos = self.compiled.qpos_index
        self._dof = self.compiled.dof_index
        self._yaw = self.compiled.yaw_actuator
        self._thrust_dir = self.compiled.thrust  # (N, 3) body-frame force and moment per newton
        surge = self.compiled.surge_actuator
        if surge is None or not np.array_equal(surge, np.arange(surge[0], surge[0] + len(surge))):
            raise PlantError(f"{spec.source}: the surge commands are not side by side in data.ctrl")
        # the held surge force, N: data.ctrl of the surge actuators, read in place by the callback (C or Python)
        self._thrust = self.data.ctrl[surge[0]:surge[0] + len(surge)]
        self._surge_limit = spec.force_limits[:, 0]
        self._mass = self.compiled.inertia  # (N, 3) read back from the compiled model
        # the controller commands force m11 tau1 and moment m33 tau2 with its nominal m11, m33
        self._gear = spec.force_per_input
        self._zero_tau = np.zeros((len(spec.hulls), 2))
        self._steps = 0
        self.current = spec.current
        if fluid and not spec.current.uniform:
            raise PlantError(f"{spec.source}: current.gradient_per_s: mujoco-fluid takes only a spatially "
                             "uniform current (MuJoCo's wind)")
        self._stack: contextlib.ExitStack | None = None
        self._native_state: Any = None  # fleet.c's fm_state while the native forces are installed
        self._held_steps: tuple[float, int] = (0.0, 0)  # (duration, physics steps) of the last advance
        self._contacts = np.zeros(3, dtype=np.int64)  # steps in contact, onsets, touching now
        q0, v0 = spec.initial_poses, spec.initial_velocities
        c, s = np.cos(q0[:, 2]), np.sin(q0[:, 2])
        self.data.qpos[self._qpos] = q0
        self.data.qvel[self._dof] = np.stack(
            [c * v0[:, 0] - s * v0[:, 1], s * v0[:, 0] + c * v0[:, 1], v0[:, 2]], axis=1
        )

    def __enter__(self) -> "MujocoPlant":
        self._stack = contextlib.ExitStack()
        if self.engine == "native":
            from formation_mj.native.structs import pack_forces

            self._forces = pack_forces(self._qpos, self._dof, self._mass, self.spec.models, self.field,
                                       self.current, self.fluid, self._thrust_dir, self._thrust,
                                       environment=self.environment)
            self._stack.enter_context(native_forces(self.data, self._forces))
            from formation_mj import native

            self._stack.enter_context(native.timers_off())  # nothing physical reads MuJoCo's timers
            self._native_state = native.load().fm_state
            self._indices = (np.ascontiguousarray(self._qpos, np.int32), np.ascontiguousarray(self._dof, np.int32))
            self._index_pointers = tuple(a.ctypes.data for a in self._indices)
        else:
            self._stack.enter_context(passive_forces(self.data, self._passive))
        return self

    def __exit__(self, *exc) -> None:
        if self._stack is not None:
            self._stack.close()
        self._stack = None
        self._native_state = None

    @property
    def entered(self) -> bool:
        """Whether the plant's callbacks are installed (inside ``with``)."""
        return self._stack is not None

    @property
    def held_thrust(self) -> np.ndarray:
        """(N,) the held surge force of each vessel, N: the array the callback reads (C or Python)."""
        return self._thrust

    def counters(self) -> tuple[int, tuple[int, int, int]]:
        """Physics steps taken, and the contact counters (steps in contact, onsets, touching now)."""
        return self._steps, (int(self._contacts[0]), int(self._contacts[1]), int(self._contacts[2]))

    def set_counters(self, steps: int, contacts: tuple[int, int, int]) -> None:
        """After the compiled loop advanced the plant (``formation_mj.native.loop``)."""
        self._steps = int(steps)
        self._contacts[:] = contacts

    @property
    def time(self) -> float:
        return self._steps * self.step

    def _passive(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        q, qdot = data.qpos[self._qpos], data.qvel[self._dof]
        delta = self.field(data.time)
        if self.environment is not None:  # as a force on the fluid plant's bodies, else through (1b)'s m11, m22, m33
            delta = delta + environment_delta(self.environment, self._mass if self.fluid else self.coeffs[0],
                                              data.time, q, qdot)
        if self.fluid:  # disturbances only, rotated from body to world
            c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
            accel = np.stack([c * delta[:, 0] - s * delta[:, 1], s * delta[:, 0] + c * delta[:, 1], delta[:, 2]], axis=1)
        else:
            flow = None if self.current.zero else self.current(q[:, :2], qdot[:, :2], data.time)
            accel = fleet_rhs(self.coeffs, q, qdot, self._zero_tau, delta, flow)
        data.qfrc_passive[self._dof] += self._mass * accel
        c, s, t = np.cos(q[:, 2]), np.sin(q[:, 2]), self._thrust_dir  # the surge motor's force, world frame
        data.qfrc_passive[self._dof] += self._thrust[:, None] * np.stack(
            [c * t[:, 0] - s * t[:, 1], s * t[:, 0] + c * t[:, 1], t[:, 2]], axis=1)

    @property
    def contacts(self) -> tuple[int, float] | None:
        """``(onsets, time in contact s)`` of hull contacts so far; None where collisions are off."""
        if not self.spec.collisions:
            return None
        return int(self._contacts[1]), float(self._contacts[0] * self.step)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        if self._native_state is not None:  # fleet.c's fm_state: the same arithmetic, one call
            q, v = np.empty((len(self._qpos), 3)), np.empty((len(self._qpos), 3))
            self._native_state(self.data._address, len(self._qpos), *self._index_pointers, q.ctypes.data, v.ctypes.data)
            return q, v
        q = self.data.qpos[self._qpos].copy()
        qdot = self.data.qvel[self._dof]
        c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
        v = np.stack([c * qdot[:, 0] + s * qdot[:, 1], -s * qdot[:, 0] + c * qdot[:, 1], qdot[:, 2]], axis=1)
        return q, v

    def advance(self, tau: np.ndarray, duration: float) -> None:
        if self._stack is None:
            raise RuntimeError("use the plant as a context manager: with MujocoPlant(...) as plant")
        if duration != self._held_steps[0]:
            self._held_steps = (duration, whole_steps(duration, self.step))
        n = self._held_steps[1]
        self.data.ctrl[self._yaw] = self._gear[:, 1] * tau[:, 1]
        np.minimum(np.maximum(self._gear[:, 0] * tau[:, 0], -self._surge_limit, out=self._thrust), self._surge_limit,
                   out=self._thrust)
        if self.fluid and not self.current.zero:  # MuJoCo's wind, held over the control period
            self.model.opt.wind[:2] = self.current(np.zeros((1, 2)), np.zeros((1, 2)), self.time)[0][0]
        self.data.time = self._steps * self.step
        if self.engine == "native":  # the steps in C, checked as below
            from formation_mj import native

            if getattr(self, "_advance", None) is None:
                self._advance = native.load().fm_advance
                self._mj_step = ctypes.cast(native.mujoco_library().mj_step, ctypes.c_void_p)
                self._done = ctypes.c_int(0)
                self._addresses = (self.model._address, self.data._address)
            status = self._advance(*self._addresses, n, ctypes.byref(self._done), self._contacts.ctypes.data,
                                   self._mj_step)
            self._steps += self._done.value
            if status:
                raise PlantDiverged(self.problem())
            return
        for _ in range(n):  # checked after every step: stepping on from a bad state can crash MuJoCo
            mujoco.mj_step(self.model, self.data)
            self._steps += 1
            touching = int(self.data.ncon > 0)  # fleet.c's count_contacts
            self._contacts += (touching, touching and not self._contacts[2], 0)
            self._contacts[2] = touching
            problem = self.problem()
            if problem:
                raise PlantDiverged(problem)

    def problem(self) -> str:
        """Why the state cannot be trusted after the last step ("" if it can).

        A state is bad where MuJoCo warned, or where a coordinate is non-finite or beyond
        MuJoCo's mjMAXVAL (1e10, what its own checks call bad). Stepping on from such a
        state crashed MuJoCo 4.0.1 (a segfault in mj_fwdActuation, in a 100-vessel run
        that had blown up), so the plants check after every physics step.
        """
        warned = [name for index, name in _WARNINGS.items() if self.data.warning[index].number]
        if warned:
            return f"MuJoCo warning {', '.join(warned)} at t = {self.time:.3f} s"
        if not (np.all(np.abs(self.data.qpos) <= mujoco.mjMAXVAL) and np.all(np.abs(self.data.qvel) <= mujoco.mjMAXVAL)):
            return f"non-finite or huge (> 1e10) MuJoCo state at t = {self.time:.3f} s"
        return ""
