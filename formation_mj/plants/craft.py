"""Plants for real craft: Fossen's 3-DOF model with thrusters, in numpy and in MuJoCo.

Both plants hold shaft-speed commands (rad/s, one per thruster) for a whole step and
integrate the same equations (``dynamics.craft.body_derivative``) with RK4 in the same
variables: MuJoCo's generalized coordinates ``qpos = (x, y, theta)``, ``qvel`` (world
frame) and the shaft speeds. In MuJoCo each thruster is an actuator: ``data.ctrl`` holds
its command, limited by the actuator's ``ctrlrange``, and MuJoCo integrates its shaft
speed ``data.act`` with the actuator's first-order dynamics (``dyntype="filter"``,
time constant ``dynprm[0]``). The propeller force ``k n |n|`` is not affine in ``act``,
which MuJoCo's built-in gains need, so the actuator's own gain is zero and the
passive-force callback applies the thrust of ``data.act`` together with the
hydrodynamics, at every RK4 stage: MuJoCo's acceleration is then exactly the model's.
The actuators act on the yaw hinge (a joint transmission), which costs nothing per DOF
of the fleet.
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
from collections.abc import Callable

import mujoco
import numpy as np

from formation_mj.dynamics.craft import Craft, body_derivative
from formation_mj.dynamics.current import Current
from formation_mj.dynamics.disturbances import DisturbanceField
from formation_mj.environment.field import EnvironmentField
from formation_mj.errors import NativeUnavailable, PlantDiverged, PlantError
from formation_mj.plants.base import whole_steps
from formation_mj.plants.callback import native_forces, passive_forces
from formation_mj.plants.mjcf import compile_crafts
from formation_mj.plants.mujoco_plant import resolve_engine

__all__ = ["CraftFleet", "CraftModelPlant", "CraftMujocoPlant", "CRAFT_PLANTS"]


@dataclasses.dataclass(frozen=True)
class CraftFleet:
    """Crafts to simulate.

    Attributes:
        names: one per craft.
        crafts: the craft of each.
        initial_poses: (N, 3) world frame (x m, y m, theta rad).
        initial_velocities: (N, 3) body frame (u m/s, v m/s, r rad/s).
        physics_step: RK4 step, s.
        current: the ocean current.
        disturbance: None, or ``delta(t) -> (N, 3)`` body-frame disturbance accelerations.
        environment: None, or the sea and wind (``environment.EnvironmentField``): body-frame
            forces, a pure function of time, poses and body velocities.
    """

    names: tuple[str, ...]
    crafts: tuple[Craft, ...]
    initial_poses: np.ndarray
    initial_velocities: np.ndarray
    physics_step: float
    current: Current = Current()
    disturbance: Callable[[float], np.ndarray] | None = None
    environment: EnvironmentField | None = None

    def __post_init__(self) -> None:
        n = len(self.names)
        if len(self.crafts) != n or np.shape(self.initial_poses) != (n, 3) or np.shape(self.initial_velocities) != (n, 3):
            raise PlantError(f"a fleet of {n} crafts needs {n} crafts, poses (N, 3) and velocities (N, 3)")
        if not self.physics_step > 0:
            raise PlantError(f"physics_step must be positive, got {self.physics_step!r}")

    @property
    def thruster_slices(self) -> list[slice]:
        """Where each craft's thrusters sit in the fleet's flat command and shaft-speed arrays."""
        out, start = [], 0
        for craft in self.crafts:
            p = len(craft.thrusters.propellers)
            out.append(slice(start, start + p))
            start += p
        return out

    def groups(self) -> list[tuple[Craft, np.ndarray, np.ndarray]]:
        """``(craft, rows (G,), thruster indices (G, p))`` for each distinct craft type."""
        slices, out = self.thruster_slices, []
        for craft in dict.fromkeys(self.crafts):
            rows = np.array([i for i, c in enumerate(self.crafts) if c == craft])
            out.append((craft, rows, np.array([np.arange(slices[i].start, slices[i].stop) for i in rows])))
        return out

    @property
    def thruster_count(self) -> int:
        return sum(len(c.thrusters.propellers) for c in self.crafts)

    def command_limits(self) -> tuple[np.ndarray, np.ndarray]:
        low = np.concatenate([c.thrusters.limits[0] for c in self.crafts])
        high = np.concatenate([c.thrusters.limits[1] for c in self.crafts])
        return low, high


def _body(q, qdot):
    c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
    return c, s, np.stack([c * qdot[:, 0] + s * qdot[:, 1], -s * qdot[:, 0] + c * qdot[:, 1], qdot[:, 2]], axis=1)


def fleet_accelerations(fleet: CraftFleet, groups, t: float, q: np.ndarray, qdot: np.ndarray, n: np.ndarray,
                        command: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Generalized accelerations (N, 3) (world frame) and shaft accelerations (P,) of the fleet;
    ``groups`` is ``fleet.groups()``."""
    c, s, nu = _body(q, qdot)
    if fleet.current.zero:
        flow = rate = np.zeros((len(q), 2))
    else:
        world, world_rate = fleet.current(q[:, :2], qdot[:, :2], t)
        flow = np.stack([c * world[:, 0] + s * world[:, 1], -s * world[:, 0] + c * world[:, 1]], axis=1)
        rate = np.stack([c * world_rate[:, 0] + s * world_rate[:, 1], -s * world_rate[:, 0] + c * world_rate[:, 1]],
                        axis=1)
    delta = np.zeros((len(q), 3)) if fleet.disturbance is None else fleet.disturbance(t)
    external = None if fleet.environment is None else fleet.environment.total(t, q, nu)
    nu_dot = np.empty((len(q), 3))
    n_dot = np.empty(len(n))
    for craft, rows, thr in groups:
        nu_dot[rows], n_dot[thr] = body_derivative(craft, nu[rows], n[thr], command[thr], flow[rows], rate[rows],
                                                   delta[rows], None if external is None else external[rows])
    ax = nu_dot[:, 0] - nu[:, 2] * nu[:, 1]  # the body frame rotates: add omega x v
    ay = nu_dot[:, 1] + nu[:, 2] * nu[:, 0]
    return np.stack([c * ax - s * ay, s * ax + c * ay, nu_dot[:, 2]], axis=1), n_dot


class _CraftPlant:
    """What both craft plants share: commands, limits, state as (q, v, n)."""

    name = ""

    def __init__(self, fleet: CraftFleet):
        self.fleet = fleet
        self.step = fleet.physics_step
        self._low, self._high = fleet.command_limits()
        self.command = np.zeros(fleet.thruster_count)  # held shaft-speed commands, rad/s
        self._steps = 0
        self._groups = fleet.groups()
        q0 = np.asarray(fleet.initial_poses, dtype=float)
        v0 = np.asarray(fleet.initial_velocities, dtype=float)
        c, s = np.cos(q0[:, 2]), np.sin(q0[:, 2])
        self._q0 = q0
        self._qdot0 = np.stack([c * v0[:, 0] - s * v0[:, 1], s * v0[:, 0] + c * v0[:, 1], v0[:, 2]], axis=1)

    @property
    def time(self) -> float:
        return self._steps * self.step

    def set_commands(self, command: np.ndarray) -> None:
        """Hold shaft-speed commands (P,) rad/s, limited to each thruster's range."""
        command = np.asarray(command, dtype=float)
        if command.shape != self.command.shape or not np.all(np.isfinite(command)):
            raise ValueError(f"shaft commands must be {self.command.shape} finite values, got {command!r}")
        self.command = np.clip(command, self._low, self._high)

    def thrusts(self) -> np.ndarray:
        """(N, 3) body force and moment the thrusters give now, N, N, N m."""
        n, out = self.shaft_speeds(), np.empty((len(self.fleet.names), 3))
        for craft, rows, thrusters in self._groups:
            out[rows] = craft.thrusters.body_force(n[thrusters])
        return out

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """Poses q (N, 3) and body velocities v (N, 3)."""
        raise NotImplementedError

    def shaft_speeds(self) -> np.ndarray:
        """(P,) shaft speeds, rad/s."""
        raise NotImplementedError

    def advance_commands(self, duration: float) -> None:
        """Integrate ``duration`` s (a whole number of steps) with the held commands."""
        raise NotImplementedError

    def __enter__(self) -> "_CraftPlant":
        return self

    def __exit__(self, *exc) -> None:
        return None


class CraftModelPlant(_CraftPlant):
    """The reference: the fleet's ODEs with fixed-step RK4 in numpy."""

    name = "model"

    def __init__(self, fleet: CraftFleet):
        super().__init__(fleet)
        self._q, self._qdot, self._n = self._q0.copy(), self._qdot0.copy(), np.zeros(fleet.thruster_count)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        return self._q.copy(), _body(self._q, self._qdot)[2]

    def shaft_speeds(self) -> np.ndarray:
        return self._n.copy()

    def advance_commands(self, duration: float) -> None:
        h, u = self.step, self.command
        f = fleet_accelerations
        for _ in range(whole_steps(duration, h)):
            t = self.time
            q, qd, n = self._q, self._qdot, self._n
            a1, b1 = f(self.fleet, self._groups, t, q, qd, n, u)
            q2, qd2, n2 = q + 0.5 * h * qd, qd + 0.5 * h * a1, n + 0.5 * h * b1
            a2, b2 = f(self.fleet, self._groups, t + 0.5 * h, q2, qd2, n2, u)
            q3, qd3, n3 = q + 0.5 * h * qd2, qd + 0.5 * h * a2, n + 0.5 * h * b2
            a3, b3 = f(self.fleet, self._groups, t + 0.5 * h, q3, qd3, n3, u)
            q4, qd4, n4 = q + h * qd3, qd + h * a3, n + h * b3
            a4, b4 = f(self.fleet, self._groups, t + h, q4, qd4, n4, u)
            self._q = q + (h / 6.0) * (qd + 2.0 * qd2 + 2.0 * qd3 + qd4)
            self._qdot = qd + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            self._n = n + (h / 6.0) * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
            self._steps += 1
            if not (np.all(np.isfinite(self._qdot)) and np.all(np.isfinite(self._q))):
                raise PlantDiverged(f"non-finite craft state at t = {self.time:.3f} s")


class CraftMujocoPlant(_CraftPlant):
    """The fleet in MuJoCo: thrusters as actuators, the hydrodynamics and thrust in the callback.

    ``engine``: ``"native"`` computes the callback in C (``fleet.c``'s crafts, the same
    equations) and steps in C; ``"python"`` is the reference; ``"auto"`` takes native where
    it builds (``plants.mujoco_plant.resolve_engine``).
    """

    name = "mujoco"

    def __init__(self, fleet: CraftFleet, *, engine: str = "auto"):
        super().__init__(fleet)
        self.engine, self.engine_note = resolve_engine(engine)
        if self.engine == "native":
            from formation_mj.native.structs import check_crafts

            try:
                check_crafts(fleet.crafts)
            except NativeUnavailable as exc:
                if engine == "native":
                    raise
                self.engine, self.engine_note = "python", str(exc)
        if self.engine == "native" and not (fleet.disturbance is None or isinstance(fleet.disturbance, DisturbanceField)):
            self.engine, self.engine_note = "python", "a disturbance that is not a DisturbanceField runs in Python"
        self.model, self.index = compile_crafts(fleet.names, fleet.crafts, fleet.physics_step)
        self.data = mujoco.MjData(self.model)
        self.data.qpos[self.index["qpos"]] = self._q0
        self.data.qvel[self.index["dof"]] = self._qdot0
        self._stack: contextlib.ExitStack | None = None
        self._contacts = np.zeros(3, dtype=np.int64)

    def __enter__(self) -> "CraftMujocoPlant":
        self._stack = contextlib.ExitStack()
        if self.engine == "native":
            from formation_mj import native
            from formation_mj.native.structs import pack_forces

            n = len(self.fleet.names)
            field = self.fleet.disturbance or DisturbanceField(self.fleet.names, (), 0)
            assert isinstance(field, DisturbanceField)  # checked in __init__
            self._forces = pack_forces(self.index["qpos"], self.index["dof"], self.index["mass"],
                                       [c.nominal for c in self.fleet.crafts], field, self.fleet.current, False,
                                       np.zeros((n, 3)), np.zeros(n), self.fleet.crafts, self.index["act"],
                                       self.fleet.environment)
            self._stack.enter_context(native_forces(self.data, self._forces))
            self._stack.enter_context(native.timers_off())
            lib = native.load()
            self._advance = lib.fm_advance
            self._mj_step = ctypes.cast(native.mujoco_library().mj_step, ctypes.c_void_p)
            self._done = ctypes.c_int(0)
        else:
            self._stack.enter_context(passive_forces(self.data, self._passive))
        return self

    def __exit__(self, *exc) -> None:
        if self._stack is not None:
            self._stack.close()
        self._stack = None

    def _passive(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        q, qdot = data.qpos[self.index["qpos"]], data.qvel[self.index["dof"]]
        n = data.act[self.index["act"]]
        command = data.ctrl[self.index["actuator"]]  # the shaft dynamics are MuJoCo's; only the thrust is read
        accel, _ = fleet_accelerations(self.fleet, self._groups, data.time, q, qdot, n, command)
        data.qfrc_passive[self.index["dof"]] += self.index["mass"] * accel

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        q = self.data.qpos[self.index["qpos"]].copy()
        return q, _body(q, self.data.qvel[self.index["dof"]])[2]

    def shaft_speeds(self) -> np.ndarray:
        return self.data.act[self.index["act"]].copy()

    def advance_commands(self, duration: float) -> None:
        if self._stack is None:
            raise RuntimeError("use the plant as a context manager: with CraftMujocoPlant(...) as plant")
        self.data.ctrl[self.index["actuator"]] = self.command
        steps = whole_steps(duration, self.step)
        self.data.time = self._steps * self.step
        if self.engine == "native":  # the steps in C, checked after each as below
            status = self._advance(self.model._address, self.data._address, steps, ctypes.byref(self._done),
                                   self._contacts.ctypes.data, self._mj_step)
            self._steps += self._done.value
            if status:
                raise PlantDiverged(f"MuJoCo warned, or a non-finite or huge craft state, at t = {self.time:.3f} s")
            return
        for _ in range(steps):
            self.data.time = self._steps * self.step
            mujoco.mj_step(self.model, self.data)
            self._steps += 1
            if not (np.all(np.isfinite(self.data.qvel)) and np.all(np.abs(self.data.qpos) < mujoco.mjMAXVAL)):
                raise PlantDiverged(f"non-finite or huge MuJoCo craft state at t = {self.time:.3f} s")
            if any(self.data.warning[w].number for w in range(len(self.data.warning))):
                raise PlantDiverged(f"MuJoCo warned at t = {self.time:.3f} s")


CRAFT_PLANTS = {"model": CraftModelPlant, "mujoco": CraftMujocoPlant}
