"""The closed loop: sample the plant, run every controller, hold the inputs, record."""

from __future__ import annotations

import dataclasses
import enum
import time as clock
from collections.abc import Callable

import numpy as np

from formation_mj.config.scene import Scene
from formation_mj.control.controller import ControllerSingularity, singularity_message
from formation_mj.control.leader import LeaderAutopilot
from formation_mj.control.network import NetworkController
from formation_mj.control.reference import SPEED_SINGULARITY, ReferenceSingularity
from formation_mj.native import header
from formation_mj.plants.base import Plant, PlantDiverged
from formation_mj.plants.spec import plant_spec

__all__ = ["Trajectory", "RunResult", "network_controller", "make_plant", "run", "PLANTS"]

PLANTS = ("mujoco", "mujoco-fluid", "model")


# What fleet.c's fm_run returns: OK, WARNING (MuJoCo raised a warning), NONFINITE (non-finite
# or huge MuJoCo state), BAD_INPUT (non-finite control input), YAW_SINGULAR (literal (23) with
# z3 == 0), SPEED_SINGULAR (literal (12) with vx_bar == 0); the codes are fleet.h's FM_STATUS.
NativeStatus = enum.IntEnum("NativeStatus", header.codes("FM_STATUS"))


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """Everything sampled at the control instants ``t_k = k * control_period``.

    ``K`` samples (the last one at the end of the run, or where it stopped), ``N``
    vessels in scene order (leader first), ``F`` followers in ``followers`` order.

    Attributes:
        time: (K,) s.
        poses: (K, N, 3) world-frame (x m, y m, theta rad).
        velocities: (K, N, 3) body-frame (vx m/s, vy m/s, omega rad/s).
        inputs: (K, N, 2) scaled inputs (tau1 m/s^2, tau2 rad/s^2) held from t_k.
        z: (K, F, 3) formation error coordinates (14) (m/s, m/s, rad/s).
        errors: (K, F, 3) configuration errors q_i - q_bar_i (m, m, rad).
        references: (K, F, 3) reference poses q_bar_i (m, m, rad).
        formation_error: (K, F) ||p_i - p_bar_i||, m.
        psi: (K, F) Psi of (21), m/s^2.
        low_speed: (K, F) whether the reference's low-speed treatment was active.
        saturated: (K, N) whether a commanded input exceeded its actuator limit.
    """

    names: tuple[str, ...]
    followers: tuple[str, ...]
    time: np.ndarray
    poses: np.ndarray
    velocities: np.ndarray
    inputs: np.ndarray
    z: np.ndarray
    errors: np.ndarray
    references: np.ndarray
    formation_error: np.ndarray
    psi: np.ndarray
    low_speed: np.ndarray
    saturated: np.ndarray

    @classmethod
    def from_arrays(cls, arrays) -> "Trajectory":
        """The inverse of ``arrays`` (e.g. from ``np.load('trajectory.npz')``)."""
        fields = {f.name: np.asarray(arrays[f.name]) for f in dataclasses.fields(cls) if f.name not in ("names", "followers")}
        return cls(names=tuple(str(n) for n in arrays["names"]), followers=tuple(str(n) for n in arrays["followers"]), **fields)

    def arrays(self) -> dict[str, np.ndarray]:
        """The fields as arrays, names included (for ``trajectory.npz``)."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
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
    engine: str = "python"  # "native": the loop in C; "python": the Python reference
    engine_note: str = ""  # why auto fell back to Python, "" if it did not
    setup_time: float = 0.0  # s to build the plant (compile, calibrate) before wall_time starts


def network_controller(scene: Scene) -> NetworkController:
    """The scene's controllers, fresh (theta_bar not yet initialised)."""
    models = dict(zip(scene.names, scene.models))
    autopilot = LeaderAutopilot(models[scene.leader.vessel], scene.leader.schedule, scene.leader.autopilot_gain)
    return NetworkController(
        scene.names,
        scene.models,
        scene.topology,
        autopilot,
        scene.gains,
        scene.reference,
        scene.simulation.control_period,
        scene.network,
    )


def make_plant(scene: Scene, plant: str, engine: str = "auto") -> Plant:
    """Build the named plant from a scene's plant spec (``engine``: see ``plants.mujoco_plant``)."""
    if plant not in PLANTS:
        raise ValueError(f"unknown plant {plant!r} (known: {', '.join(PLANTS)})")
    spec = plant_spec(scene)
    if plant == "model":
        from formation_mj.plants.model import ModelPlant

        return ModelPlant(spec)
    if plant in ("mujoco", "mujoco-fluid"):
        from formation_mj.plants.mujoco_plant import MujocoPlant

        return MujocoPlant(spec, fluid=plant == "mujoco-fluid", engine=engine)
    raise ValueError(f"unknown plant {plant!r} (known: {', '.join(PLANTS)})")


def run(
    scene: Scene,
    plant: str = "mujoco",
    *,
    progress: Callable[[float, float], None] | None = None,
    engine: str | None = None,
) -> RunResult:
    """Run a scene's closed loop on a plant.

    Args:
        scene: the validated scene.
        plant: a name in PLANTS.
        progress: called as ``progress(t, duration)`` about every 1 % of the run.
        engine: "auto", "native" or "python" (default: the scene's ``simulation.engine``).
            With the native engine a MuJoCo plant runs the loop below in C, network faults
            included (their draws are the same in both: ``formation_mj.control.draws``).

    Returns:
        The recorded trajectory; a run whose state or controller blows up stops there
        with ``diverged=True`` and the reason.
    """
    sim = scene.simulation
    controller = network_controller(scene)
    steps = sim.control_steps
    followers = scene.topology.order
    n, f = len(scene.names), len(followers)
    rec = {
        "poses": np.full((steps + 1, n, 3), np.nan),
        "velocities": np.full((steps + 1, n, 3), np.nan),
        "inputs": np.full((steps + 1, n, 2), np.nan),
        "z": np.full((steps + 1, f, 3), np.nan),
        "errors": np.full((steps + 1, f, 3), np.nan),
        "references": np.full((steps + 1, f, 3), np.nan),
        "psi": np.full((steps + 1, f), np.nan),
        "low_speed": np.zeros((steps + 1, f), dtype=bool),
    }
    report_every = max(1, steps // 100)
    setup = clock.perf_counter()
    with make_plant(scene, plant, engine or sim.engine) as engine_plant:
        start = clock.perf_counter()
        native = getattr(engine_plant, "engine", "python") == "native"
        note = getattr(engine_plant, "engine_note", "")
        if native:
            diverged, reason, k = _run_native(engine_plant, scene, rec, steps, sim, report_every, progress)
        else:
            diverged, reason, k = _run_python(engine_plant, controller, rec, scene, report_every, progress)
    wall = clock.perf_counter() - start
    setup = start - setup
    kept = k + 1 if not diverged else max(k, 1)
    rec = {key: value[:kept] for key, value in rec.items()}
    times = np.arange(kept) * sim.control_period
    trajectory = Trajectory(
        names=scene.names,
        followers=followers,
        time=times,
        formation_error=np.hypot(rec["errors"][..., 0], rec["errors"][..., 1]),
        saturated=np.any(np.abs(rec["inputs"]) > scene.input_limits, axis=-1),
        **rec,
    )
    return RunResult(scene, plant, trajectory, wall, diverged, reason, "native" if native else "python", note, setup)


def _run_python(engine, controller, rec, scene, report_every, progress) -> tuple[bool, str, int]:
    """The loop in Python; returns ``(diverged, reason, k)`` with rows ``0 .. kept - 1`` valid."""
    sim, followers = scene.simulation, scene.topology.order
    steps = sim.control_steps
    k = 0
    for k in range(steps + 1):
        t = k * sim.control_period
        q, v = engine.state()
        rec["poses"][k], rec["velocities"][k] = q, v
        try:
            out = controller.step(t, q, v)
        except (ControllerSingularity, ReferenceSingularity) as exc:
            return True, f"t = {t:.3f} s: {exc}", k
        rec["inputs"][k] = out.tau
        for i, name in enumerate(followers):
            o = out.followers[name]
            rec["z"][k, i], rec["errors"][k, i], rec["psi"][k, i] = o.z, o.error, o.psi
            rec["references"][k, i] = q[scene.names.index(name)] - o.error
            rec["low_speed"][k, i] = o.reference.low_speed_active
        if not np.all(np.isfinite(out.tau)):
            return True, f"t = {t:.3f} s: non-finite control input", k
        if k == steps:
            break
        try:
            engine.advance(out.tau, sim.control_period)
        except PlantDiverged as exc:
            return True, str(exc), k + 1
        if progress is not None and k % report_every == 0:
            progress(t, sim.duration)
    return False, "", k


def _run_native(engine, scene, rec, steps, sim, report_every, progress) -> tuple[bool, str, int]:
    """The same loop in C (``MujocoPlant.run_native``), in chunks of ``report_every`` instants."""
    for k0 in range(0, steps + 1, report_every):
        k1 = min(k0 + report_every, steps + 1)
        status, k, cross, problem = engine.run_native(scene, rec, k0, k1, steps)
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
