"""A run of a scene: the law chosen, the closed loop run, the trajectory recorded.

``run`` reads the scene once into specs (``formation_mj.config.specs.run_spec``), hands
them to the one loop owner (``formation_mj.closed_loop.ClosedLoop``) and turns what it
recorded into a ``Trajectory`` (slots, formation errors, saturation, separation).
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Union

import numpy as np

from formation_mj.closed_loop import PLANTS, ClosedLoop, NativeStatus, build_plant
from formation_mj.config.scene import Scene
from formation_mj.config.specs import RunSpec, run_spec
from formation_mj.control.batch import BatchLaw
from formation_mj.control.controller import PaperLaw
from formation_mj.control.formation import link_offsets
from formation_mj.control.interface import FollowerLaw
from formation_mj.control.laws import LawSpec, resolve_law
from formation_mj.control.leader import LeaderAutopilot
from formation_mj.control.network import NetworkController
from formation_mj.dynamics.geometry import nearest_distances
from formation_mj.plants.base import Plant

__all__ = ["Trajectory", "RunResult", "law_spec", "follower_laws", "network_controller", "make_plant", "slots", "run",
           "PLANTS", "NativeStatus", "nearest_distances"]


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
            ``low_speed``, ``sway_residual``; they are also the properties of the same names (None for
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
    def sway_residual(self) -> np.ndarray | None:
        """(K, F) the residual of (12) in the paper law's reference, m/s^2 (``reference.py``)."""
        return self.extras.get("sway_residual")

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
        names, followers = tuple(str(n) for n in arrays["names"]), tuple(str(n) for n in arrays["followers"])
        _check_shapes(names, followers, fields, extras)
        return cls(names=names, followers=followers, extras=extras, **fields)

    def arrays(self) -> dict[str, np.ndarray]:
        """The fields as arrays, names included (for ``trajectory.npz``); extras as ``extra_<name>``."""
        out = {name: getattr(self, name) for name in self._ARRAYS if getattr(self, name) is not None}
        out.update({f"extra_{name}": value for name, value in self.extras.items()})
        out["names"] = np.array(self.names)
        out["followers"] = np.array(self.followers)
        return out



def _check_shapes(names: tuple[str, ...], followers: tuple[str, ...], fields: dict[str, np.ndarray],
                  extras: Mapping[str, np.ndarray]) -> None:
    """ValueError (one line) unless the arrays of a trajectory fit together: K >= 1 increasing
    finite times, N distinct names, F followers among them, and each array (K, N or F, ...)."""
    time = fields["time"]
    if time.ndim != 1 or len(time) < 1 or not np.issubdtype(time.dtype, np.number):
        raise ValueError(f"time must be a non-empty 1-D array of numbers, got shape {time.shape}")
    if not np.all(np.isfinite(time)) or np.any(np.diff(time) <= 0):
        raise ValueError("time must be finite and increasing")
    if len(set(names)) != len(names) or not names or not set(followers) <= set(names):
        raise ValueError(f"names must be distinct and hold every follower: {len(names)} names, followers {followers}")
    k, n, f = len(time), len(names), len(followers)
    expected = {"poses": (k, n, 3), "velocities": (k, n, 3), "inputs": (k, n, 2), "slots": (k, f, 2),
                "formation_error": (k, f), "saturated": (k, n), "nearest_distance": (k, n)}
    for name, shape in expected.items():
        array = fields.get(name)
        if array is not None and array.shape[:len(shape)] != shape:
            raise ValueError(f"{name} must have shape {shape} for {k} samples of {n} vessels ({f} followers), "
                             f"got {array.shape}")
    for name, array in extras.items():  # a law's diagnostics per follower, the sea's records per vessel
        if array.ndim < 2 or array.shape[0] != k or array.shape[1] not in (f, n):
            raise ValueError(f"extra_{name} must have shape ({k}, {f} or {n}, ...), got {array.shape}")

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
    thrusters: Mapping[str, Any] | None = None  # crafts: per vessel, saturation and commanded vs applied force
    environment: Mapping[str, Any] | None = None  # the sea and wind as run (EnvironmentField.summary)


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
    elif isinstance(controller, type) and issubclass(controller, (FollowerLaw, BatchLaw)):
        spec = LawSpec(f"{controller.__module__}:{controller.__qualname__}", controller, {}, "passed to run")
    else:
        raise TypeError(f"controller must be a law name, a FollowerLaw subclass or a LawSpec, got {controller!r}")
    if parameters is not None:
        spec = dataclasses.replace(spec, parameters=dict(parameters))
    return spec


def follower_laws(scene: Scene, spec: LawSpec | None = None) -> dict[str, FollowerLaw | BatchLaw]:
    """The law (default the scene's) for every follower, fresh (``ControlSpec.build_laws``)."""
    return run_spec(scene, spec).control.build_laws()


def network_controller(scene: Scene, spec: LawSpec | None = None) -> NetworkController:
    """The scene's network of controllers (leader autopilot and the followers' laws), fresh."""
    return ClosedLoop(run_spec(scene, spec)).network


def make_plant(scene: Scene, plant: str, engine: str = "auto") -> Plant:
    """The named plant of a scene (``closed_loop.build_plant``)."""
    return build_plant(run_spec(scene), plant, engine)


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
    scene, spec = _gains_in_scene(scene, spec)
    specs = run_spec(scene, spec)
    with ClosedLoop(specs, plant, engine=engine or scene.simulation.engine) as loop:
        outcome = loop.run(progress)
        engine_used, note = loop.engine, loop.engine_note
        contacts = getattr(loop.plant, "contacts", None)
        law_parameters = _law_parameters(loop.network)
        report = getattr(loop.plant, "thruster_report", None)
        thrusters = report() if report is not None else None
        environment = getattr(loop.plant, "environment", None)
    recorded = trajectory(specs, scene, outcome.record)
    if environment is not None:  # its loads are pure functions of time and state: evaluated again at the samples
        extras = environment.record(recorded.time, recorded.poses, recorded.velocities)
        recorded = dataclasses.replace(recorded, extras={**recorded.extras, **extras})
    return RunResult(scene, plant, recorded, outcome.wall_time, outcome.diverged,
                     outcome.reason, engine_used, note, outcome.setup_time, spec.name, law_parameters, outcome.loop,
                     contacts, spec.origin, thrusters, None if environment is None else environment.summary())


def _gains_in_scene(scene: Scene, spec: LawSpec) -> tuple[Scene, LawSpec]:
    """The paper's law with ``gains`` passed in: the scene takes them (the compiled loop and a
    run folder's ``scene.toml`` read the scene's gains)."""
    if not (spec.factory is PaperLaw and "gains" in spec.parameters):
        return scene, spec
    from formation_mj.config.scene import gains_scene_keys

    gains = spec.parameters["gains"]
    data = copy.deepcopy(scene.data)
    data.setdefault("controller", {}).update(gains_scene_keys(gains))
    return dataclasses.replace(scene, gains=gains, data=data), dataclasses.replace(spec, parameters={})


def _law_parameters(network: NetworkController) -> dict[str, Any]:
    """The parameters of the first follower's law (every follower runs one law in a run)."""
    first = next(iter(network.laws.values()), None)
    return first.parameters() if first is not None else {}


def trajectory(specs: RunSpec, scene: Scene, record: Mapping[str, np.ndarray]) -> Trajectory:
    """The ``Trajectory`` of a loop's record (``LoopOutcome.record``)."""
    control = specs.control
    rec = dict(record)
    poses = rec.pop("poses")
    kept = len(poses)
    slot = slots(scene, poses)
    follower_index = [control.names.index(name) for name in control.topology.order]
    inputs = rec.pop("inputs")
    return Trajectory(
        names=control.names,
        followers=control.topology.order,
        time=np.arange(kept) * control.period,
        poses=poses,
        velocities=rec.pop("velocities"),
        inputs=inputs,
        slots=slot,
        formation_error=np.hypot(*np.moveaxis(poses[:, follower_index, :2] - slot, -1, 0)),
        saturated=np.any(np.abs(inputs) > control.input_limits, axis=-1),
        nearest_distance=nearest_distances(poses),
        extras={key[len("extra_"):]: value for key, value in rec.items() if key.startswith("extra_")},
    )
