"""The closed loop: sample the plant, run every controller, hold the inputs, record."""

from __future__ import annotations

import copy
import dataclasses
import enum
import time as clock
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Union

import numpy as np

from formation_mj.config.scene import Scene
from formation_mj.control.controller import ControllerSingularity, PaperLaw, singularity_message
from formation_mj.control.formation import link_offsets
from formation_mj.control.interface import FollowerLaw, LawSpec, resolve_law
from formation_mj.control.leader import LeaderAutopilot
from formation_mj.control.network import NetworkController
from formation_mj.control.reference import SPEED_SINGULARITY, ReferenceSingularity
from formation_mj.native import header
from formation_mj.plants.base import Plant, PlantDiverged
from formation_mj.plants.spec import plant_spec

__all__ = ["Trajectory", "RunResult", "law_spec", "follower_laws", "network_controller", "make_plant", "slots", "run",
           "PLANTS"]

PLANTS = ("mujoco", "mujoco-fluid", "model")


# What fleet.c's fm_run returns: OK, WARNING (MuJoCo raised a warning), NONFINITE (non-finite
# or huge MuJoCo state), BAD_INPUT (non-finite control input), YAW_SINGULAR (literal (23) with
# z3 == 0), SPEED_SINGULAR (literal (12) with vx_bar == 0); the codes are fleet.h's FM_STATUS.
def _status_enum() -> Any:
    """Built from fleet.h at import (its one source): its members are unknown to a type checker."""
    return enum.IntEnum("NativeStatus", header.codes("FM_STATUS"))


NativeStatus = _status_enum()


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """Everything sampled at the control instants ``t_k = k * control_period``, for any law.

    ``K`` samples (the last one at the end of the run, or where it stopped), ``N``
    vessels in scene order (leader first), ``F`` followers in ``followers`` order.

    Attributes:
        time: (K,) s.
        poses: (K, N, 3) world-frame (x m, y m, theta rad).
        velocities: (K, N, 3) body-frame (vx m/s, vy m/s, omega rad/s).
        inputs: (K, N, 2) scaled inputs (tau1 m/s^2, tau2 rad/s^2) held from t_k.
        slots: (K, F, 2) each follower's slot p_bar_i = sum_j w_ij (p_j + d_ij) (8), m,
            from the true positions (what the testbed sees, not what a noisy sensor says).
        formation_error: (K, F) ||p_i - p_bar_i||, m.
        saturated: (K, N) whether a commanded input exceeded its actuator limit.
        nearest_distance: (K, N) each vessel's distance to its nearest other vessel,
            between hull centres, m.
        extras: the law's own diagnostics (``FollowerLaw.EXTRAS``), each (K, F, ...). The
            paper's law records ``z`` (14), ``errors`` (q_i - q_bar_i), ``psi`` (21) and
            ``low_speed``; they are also the properties of the same names (None for
            other laws).
    """

    names: tuple[str, ...]
    followers: tuple[str, ...]
    time: np.ndarray
    poses: np.ndarray
    velocities: np.ndarray
    inputs: np.ndarray
    slots: np.ndarray
    formation_error: np.ndarray
    saturated: np.ndarray
    nearest_distance: np.ndarray | None = None  # (K, N) m, to the nearest other vessel (centres)
    extras: Mapping[str, np.ndarray] = dataclasses.field(default_factory=dict)

    @property
    def z(self) -> np.ndarray | None:
        return self.extras.get("z")

    @property
    def errors(self) -> np.ndarray | None:
        return self.extras.get("errors")

    @property
    def psi(self) -> np.ndarray | None:
        return self.extras.get("psi")

    @property
    def low_speed(self) -> np.ndarray | None:
        return self.extras.get("low_speed")

    @property
    def references(self) -> np.ndarray | None:
        """(K, F, 3) the paper law's reference poses q_bar_i = q_i - errors (None for other laws)."""
        if self.errors is None:
            return None
        return self.poses[:, [self.names.index(name) for name in self.followers]] - self.errors

    @property
    def position_errors(self) -> np.ndarray:
        """(K, F, 2) p_i - p_bar_i, m."""
        return self.poses[:, [self.names.index(name) for name in self.followers], :2] - self.slots

    _ARRAYS = ("time", "poses", "velocities", "inputs", "slots", "formation_error", "saturated", "nearest_distance")

    @classmethod
    def from_arrays(cls, arrays) -> "Trajectory":
        """The inverse of ``arrays`` (e.g. from ``np.load('trajectory.npz')``); reads the
        paper-only layout of formation-mj 0.1 too."""
        keys = set(arrays.keys()) if hasattr(arrays, "keys") else set(arrays)
        extras = {k[len("extra_"):]: np.asarray(arrays[k]) for k in keys if k.startswith("extra_")}
        for old in ("z", "errors", "psi", "low_speed"):
            if old in keys and old not in extras:
                extras[old] = np.asarray(arrays[old])
        fields = {}
        for name in cls._ARRAYS:
            if name == "slots" and name not in keys:
                fields[name] = np.asarray(arrays["references"])[..., :2]  # 0.1: p_bar was part of q_bar
            elif name == "nearest_distance" and name not in keys:
                fields[name] = nearest_distances(np.asarray(arrays["poses"]))
            else:
                fields[name] = np.asarray(arrays[name])
        return cls(names=tuple(str(n) for n in arrays["names"]), followers=tuple(str(n) for n in arrays["followers"]),
                   extras=extras, **fields)

    def arrays(self) -> dict[str, np.ndarray]:
        """The fields as arrays, names included (for ``trajectory.npz``); extras as ``extra_<name>``."""
        out = {name: getattr(self, name) for name in self._ARRAYS if getattr(self, name) is not None}
        out.update({f"extra_{name}": value for name, value in self.extras.items()})
        out["names"] = np.array(self.names)
        out["followers"] = np.array(self.followers)
        return out


@dataclasses.dataclass(frozen=True)
class RunResult:
    scene: Scene
    plant: str
    trajectory: Trajectory
    wall_time: float  # s of the closed loop itself
    diverged: bool
    reason: str  # why the run stopped early, "" if it did not
    engine: str = "python"  # the plant's forces: "native" (fleet.c) or "python"
    engine_note: str = ""  # why auto fell back to Python, "" if it did not
    setup_time: float = 0.0  # s to build the plant (compile, calibrate) before wall_time starts
    law: str = "paper"  # the follower law that ran (LawSpec.name)
    law_parameters: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    loop: str = "python"  # where the control loop ran: "native" (fleet.c's fm_run) or "python"
    contacts: tuple[int, float] | None = None  # hull contacts begun, and time in contact s ([mujoco] collisions)
    law_origin: str = ""  # where the law's class was found (module:Class and its file)


ControllerChoice = Union[str, LawSpec, type, None]


def law_spec(scene: Scene, controller: ControllerChoice = None, parameters: Mapping[str, Any] | None = None) -> LawSpec:
    """The law a run uses: the scene's (``controller=None``), a name or import path, a
    ``FollowerLaw`` subclass, or a LawSpec; ``parameters`` replaces the scene's."""
    if controller is None:
        spec = scene.law
    elif isinstance(controller, LawSpec):
        spec = controller
    elif isinstance(controller, str):
        factory, origin = resolve_law(controller, Path(scene.path).resolve().parent)
        spec = LawSpec(controller, factory, {}, origin)
    elif isinstance(controller, type) and issubclass(controller, FollowerLaw):
        spec = LawSpec(f"{controller.__module__}:{controller.__qualname__}", controller, {}, "passed to run")
    else:
        raise TypeError(f"controller must be a law name, a FollowerLaw subclass or a LawSpec, got {controller!r}")
    if parameters is not None:
        spec = dataclasses.replace(spec, parameters=dict(parameters))
    return spec


def follower_laws(scene: Scene, spec: LawSpec) -> dict[str, FollowerLaw]:
    """One instance of the law per follower (``Scene.build_laws``)."""
    return scene.build_laws(spec)


def network_controller(scene: Scene, spec: LawSpec | None = None) -> NetworkController:
    """The scene's network of controllers (leader autopilot and one law per follower), fresh."""
    spec = spec or scene.law
    models = dict(zip(scene.names, scene.models))
    autopilot = LeaderAutopilot(models[scene.leader.vessel], scene.leader.schedule, scene.leader.autopilot_gain)
    return NetworkController(scene.names, scene.models, scene.topology, autopilot, follower_laws(scene, spec),
                             scene.simulation.control_period, scene.network, scene.formation)


def make_plant(scene: Scene, plant: str, engine: str = "auto") -> Plant:
    """Build the named plant from a scene's plant spec (``engine``: see ``plants.mujoco_plant``)."""
    if plant not in PLANTS:
        raise ValueError(f"unknown plant {plant!r} (known: {', '.join(PLANTS)})")
    spec = plant_spec(scene)
    if plant == "model":
        from formation_mj.plants.model import ModelPlant

        return ModelPlant(spec)
    from formation_mj.plants.mujoco_plant import MujocoPlant

    return MujocoPlant(spec, fluid=plant == "mujoco-fluid", engine=engine)


def slots(scene: Scene, poses: np.ndarray, times: np.ndarray | None = None,
          leader_heading0: float | None = None) -> np.ndarray:
    """(K, F, 2) p_bar_i = p_i + sum_j w_ij (p_j - p_i + d_ij) of every follower (8), m;
    with a time-varying formation, d_ij(t) in the leader's true reference frame (its
    scheduled heading from ``leader_heading0``, default the leader's heading in
    ``poses[0]``), not the relayed one a follower may hold. ``times``: of each pose row,
    s (default the control instants from 0)."""
    index = {name: i for i, name in enumerate(scene.names)}
    out = np.empty(poses.shape[:1] + (len(scene.topology.order), 2))
    if times is None:
        times = np.arange(len(poses)) * scene.simulation.control_period
    offsets = None
    if not scene.formation.constant:
        leader = scene.names.index(scene.leader.vessel)
        autopilot = LeaderAutopilot(scene.models[leader], scene.leader.schedule, scene.leader.autopilot_gain)
        start = poses[0, leader, 2] if leader_heading0 is None else leader_heading0
        frames = [autopilot.frame(t, start) for t in times]
        offsets = {name: np.array([link_offsets(scene.formation, scene.topology.neighbours(name), t, frame)[:, 0]
                                   for t, frame in zip(times, frames)]) for name in scene.topology.order}
    for f, name in enumerate(scene.topology.order):
        i, links = index[name], scene.topology.neighbours(name)
        p_i = poses[:, i, :2]
        d = [np.asarray(link.offset) if offsets is None else offsets[name][:, n] for n, link in enumerate(links)]
        out[:, f] = p_i + sum(link.weight * (poses[:, index[link.neighbour], :2] - p_i + d_n)
                              for link, d_n in zip(links, d))
    return out


def nearest_distances(poses: np.ndarray) -> np.ndarray:
    """(K, N) each vessel's distance to its nearest other vessel, centre to centre, m."""
    p = poses[..., :2]
    gaps = np.linalg.norm(p[:, :, None] - p[:, None, :], axis=-1)
    n = p.shape[1]
    gaps[:, np.arange(n), np.arange(n)] = np.inf
    return gaps.min(axis=2)


def run(
    scene: Scene,
    plant: str = "mujoco",
    *,
    controller: ControllerChoice = None,
    parameters: Mapping[str, Any] | None = None,
    progress: Callable[[float, float], None] | None = None,
    engine: str | None = None,
) -> RunResult:
    """Run a scene's closed loop on a plant.

    Args:
        scene: the validated scene.
        plant: a name in PLANTS.
        controller: the follower law (``law_spec``); default the scene's ``[controller] law``.
        parameters: the law's keyword parameters (default: the scene's).
        progress: called as ``progress(t, duration)`` about every 1 % of the run.
        engine: "auto", "native" or "python" (default: the scene's ``simulation.engine``):
            where the plant's forces are computed. With native forces on a MuJoCo plant, the
            paper's law runs the whole loop in C (network faults included: their draws are
            the same in both, ``formation_mj.control.draws``); any other law runs in Python
            between C physics steps. ``RunResult.loop`` says which ran.

    Returns:
        The recorded trajectory; a run whose state or controller blows up stops there
        with ``diverged=True`` and the reason.
    """
    spec = law_spec(scene, controller, parameters)
    if spec.factory is PaperLaw and "gains" in spec.parameters:  # the C loop reads the scene's gains
        gains = spec.parameters["gains"]
        data = copy.deepcopy(scene.data)  # and a run folder's scene.toml must say which ran
        data.setdefault("controller", {}).update({("target_filter_s" if f.name == "target_filter" else f.name):
                                                  getattr(gains, f.name) for f in dataclasses.fields(gains)})
        scene = dataclasses.replace(scene, gains=gains, data=data)
        spec = dataclasses.replace(spec, parameters={})
    network = network_controller(scene, spec)
    first = next(iter(network.laws.values()), None)
    law_parameters = first.parameters() if first is not None else {}
    sim = scene.simulation
    steps = sim.control_steps
    n, f = len(scene.names), len(scene.topology.order)
    rec = {
        "poses": np.full((steps + 1, n, 3), np.nan),
        "velocities": np.full((steps + 1, n, 3), np.nan),
        "inputs": np.full((steps + 1, n, 2), np.nan),
    }
    for name, shape in spec.factory.EXTRAS.items():
        dtype = spec.factory.EXTRA_TYPES.get(name, float)
        rec["extra_" + name] = np.full((steps + 1, f) + tuple(shape), False if dtype is bool else np.nan, dtype=dtype)
    report_every = max(1, steps // 100)
    setup = clock.perf_counter()
    with make_plant(scene, plant, engine or sim.engine) as engine_plant:
        start = clock.perf_counter()
        forces = getattr(engine_plant, "engine", "python")
        note = getattr(engine_plant, "engine_note", "")
        c_loop = forces == "native" and spec.factory is PaperLaw
        if c_loop:
            diverged, reason, k = _run_native(engine_plant, scene, rec, steps, sim, report_every, progress)
        else:
            diverged, reason, k = _run_python(engine_plant, network, rec, scene, report_every, progress)
        contacts = getattr(engine_plant, "contacts", None)
    wall = clock.perf_counter() - start
    setup = start - setup
    kept = k + 1 if not diverged else max(k, 1)
    if progress is not None:  # where it ended: the whole run, or where it stopped
        progress((kept - 1) * sim.control_period, sim.duration)
    rec = {key: value[:kept] for key, value in rec.items()}
    poses = rec.pop("poses")
    slot = slots(scene, poses)
    follower_index = [scene.names.index(name) for name in scene.topology.order]
    trajectory = Trajectory(
        names=scene.names,
        followers=scene.topology.order,
        time=np.arange(kept) * sim.control_period,
        poses=poses,
        velocities=rec.pop("velocities"),
        inputs=rec["inputs"],
        slots=slot,
        formation_error=np.hypot(*np.moveaxis(poses[:, follower_index, :2] - slot, -1, 0)),
        saturated=np.any(np.abs(rec.pop("inputs")) > scene.input_limits, axis=-1),
        nearest_distance=nearest_distances(poses),
        extras={key[len("extra_"):]: value for key, value in rec.items() if key.startswith("extra_")},
    )
    return RunResult(scene, plant, trajectory, wall, diverged, reason, forces, note, setup, spec.name,
                     law_parameters, "native" if c_loop else "python", contacts, spec.origin)


def _run_python(engine, network, rec, scene, report_every, progress) -> tuple[bool, str, int]:
    """The loop in Python; returns ``(diverged, reason, k)`` with rows ``0 .. kept - 1`` valid."""
    sim, followers = scene.simulation, scene.topology.order
    steps = sim.control_steps
    extras = [(key, key[len("extra_"):]) for key in rec if key.startswith("extra_")]
    laws = [network.laws[name] for name in followers]
    poses, velocities, inputs = rec["poses"], rec["velocities"], rec["inputs"]
    k = 0
    for k in range(steps + 1):
        t = k * sim.control_period
        q, v = engine.state()
        poses[k], velocities[k] = q, v
        try:
            tau = network.step(t, q, v)
        except (ControllerSingularity, ReferenceSingularity) as exc:
            return True, f"t = {t:.3f} s: {exc}", k
        inputs[k] = tau
        if extras:
            for i, law in enumerate(laws):
                values = law.extras()
                for key, name in extras:
                    rec[key][k, i] = values[name]
        if not np.all(np.isfinite(tau)):
            return True, f"t = {t:.3f} s: non-finite control input", k
        if k == steps:
            break
        try:
            engine.advance(tau, sim.control_period)
        except PlantDiverged as exc:
            return True, str(exc), k + 1
        if progress is not None and k % report_every == 0:
            progress(t, sim.duration)
    return False, "", k


def _run_native(engine, scene, rec, steps, sim, report_every, progress) -> tuple[bool, str, int]:
    """The paper's loop in C (``MujocoPlant.run_native``), in chunks of ``report_every`` instants."""
    f = len(scene.topology.order)
    record = {"poses": rec["poses"], "velocities": rec["velocities"], "inputs": rec["inputs"],
              "z": rec["extra_z"], "errors": rec["extra_errors"], "references": np.full((steps + 1, f, 3), np.nan),
              "psi": rec["extra_psi"], "low_speed": rec["extra_low_speed"]}
    for k0 in range(0, steps + 1, report_every):
        k1 = min(k0 + report_every, steps + 1)
        status, k, cross, problem = engine.run_native(scene, record, k0, k1, steps)
        t = k * sim.control_period
        if status in (NativeStatus.WARNING, NativeStatus.NONFINITE):  # rows 0 .. k are valid
            return True, problem, k + 1
        if status == NativeStatus.BAD_INPUT:
            return True, f"t = {t:.3f} s: non-finite control input", k
        if status == NativeStatus.YAW_SINGULAR:
            return True, f"t = {t:.3f} s: {singularity_message(cross)}", k
        if status == NativeStatus.SPEED_SINGULAR:
            return True, f"t = {t:.3f} s: {SPEED_SINGULARITY}", k
        if progress is not None and k1 <= steps:
            progress((k1 - 1) * sim.control_period, sim.duration)
    return False, "", steps
