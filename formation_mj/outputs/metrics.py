"""Summary metrics of a run: settle times, final errors, peak inputs."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from formation_mj.dynamics.geometry import pair_separation
from formation_mj.simulation import RunResult

MANY_FOLLOWERS = 12  # beyond this many followers, figures, videos and reports summarise instead of listing each
ULTIMATE_WINDOW_S = 20.0  # the last window of a run over which the ultimate error is measured (at most half the run)
BALL_RADII_M = (0.05, 0.1, 0.2)  # radii of the balls whose entry (to stay) times every summary gives

__all__ = ["settle_time", "summarize", "separation", "shape_settle_times", "ultimate_window", "BALL_RADII_M"]


def settle_time(time: np.ndarray, error: np.ndarray, threshold: float) -> float | None:
    """First time after which ``error`` stays below ``threshold`` to the end, s.

    None if the last sample is not below the threshold.
    """
    above = np.nonzero(~(error < threshold))[0]
    if not len(above):
        return float(time[0])
    if above[-1] == len(error) - 1:
        return None
    return float(time[above[-1] + 1])


def separation(traj, safety_distance: float, period: float) -> dict:
    """The closest two hulls came (centre to centre), when and which, and how many times a
    pair came closer than ``safety_distance`` (entries into that state, per pair).

    The paper's controller has no collision avoidance: these numbers say where that bites.
    """
    n = traj.poses.shape[1]
    if n < 2 or not len(traj.poses):
        return {"min_distance_m": None, "time_s": None, "pair": None, "safety_distance_m": safety_distance,
                "close_approaches": 0, "time_below_safety_s": 0.0}
    sep = pair_separation(traj.poses, safety_distance)  # in blocks of instants: no (K, N(N-1)/2) table
    i, j = sep.pair
    return {"min_distance_m": _finite(sep.min_distance), "time_s": float(traj.time[sep.sample]),
            "pair": [traj.names[i], traj.names[j]], "safety_distance_m": safety_distance,
            "close_approaches": sep.close_approaches, "time_below_safety_s": float(sep.samples_below * period)}


def shape_settle_times(result: RunResult) -> list[dict]:
    """For each scheduled shape ([formation]): when its change began, and the first time
    after which every follower stays within the settle threshold until the next shape
    begins (or the run ends); None if that never happens."""
    scene, traj = result.scene, result.trajectory
    shapes = scene.formation.shapes
    if not shapes:
        return []
    worst = np.nanmax(traj.formation_error, axis=1) if traj.formation_error.size else np.zeros(len(traj.time))
    out = []
    for k, shape in enumerate(shapes):
        end = shapes[k + 1].start if k + 1 < len(shapes) else np.inf
        window = (traj.time >= shape.start) & (traj.time < end)
        settle = None
        if window.any() and not result.diverged:
            settle = settle_time(traj.time[window], worst[window], scene.simulation.settle_threshold)
            if settle is not None and end < np.inf and traj.time[-1] < end:
                settle = settle if traj.time[window][-1] == traj.time[-1] else None
        out.append({"name": shape.name, "start_s": shape.start, "settle_time_s": settle,
                    "settled_after_s": None if settle is None else settle - shape.start})
    return out


def _latest(times: list[float | None]) -> float | None:
    """The last of the followers' times, None if any is None (or there are none)."""
    return None if not times or any(t is None for t in times) else max(t for t in times if t is not None)


def _finite(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def _peak(values: np.ndarray) -> float | None:
    """Largest finite |value|, None if there is none."""
    finite = np.abs(values[np.isfinite(values)])
    return float(finite.max()) if finite.size else None


def _second_half(time: np.ndarray, error: np.ndarray) -> dict:
    """RMS and 95th percentile of a follower's formation error over the run's second half, m
    (the steady part of a run in waves, where the error never settles to zero)."""
    late = error[time >= 0.5 * time[-1]] if len(time) else error
    late = late[np.isfinite(late)]
    if not late.size:
        return {"rms_error_second_half_m": None, "p95_error_second_half_m": None}
    return {"rms_error_second_half_m": float(np.sqrt(np.mean(late**2))),
            "p95_error_second_half_m": float(np.percentile(late, 95))}


def ultimate_window(time: np.ndarray) -> float:
    """The length of the window at the end of a run over which the ultimate error is taken,
    s: ULTIMATE_WINDOW_S, or half the run if it is shorter than twice that."""
    return min(ULTIMATE_WINDOW_S, 0.5 * float(time[-1] - time[0])) if len(time) else 0.0


def _ultimate(time: np.ndarray, error: np.ndarray, threshold: float, diverged: bool) -> dict:
    """What "final error" alone hides: the 95th percentile and the largest error over the
    run's last ``ultimate_window``, the time after which the error stays inside each ball of
    BALL_RADII_M (None: it does not by the end), and the largest error after the error
    first came within the settle threshold (how far it wanders once it has arrived)."""
    out: dict = {"p95_error_last_window_m": None, "max_error_last_window_m": None,
                 "ball_entry_times_s": {f"{r:g}": None for r in BALL_RADII_M}, "max_error_after_first_entry_m": None}
    if not len(time) or diverged:
        return out
    window = ultimate_window(time)
    late = error[time >= time[-1] - window - 1e-12]
    late = late[np.isfinite(late)]
    if late.size:
        out["p95_error_last_window_m"] = float(np.percentile(late, 95))
        out["max_error_last_window_m"] = float(late.max())
    out["ball_entry_times_s"] = {f"{r:g}": settle_time(time, error, r) for r in BALL_RADII_M}
    inside = np.flatnonzero(error < threshold)
    if len(inside):
        after = error[inside[0]:]
        out["max_error_after_first_entry_m"] = _finite(float(np.nanmax(after))) if np.isfinite(after).any() else None
    return out


def _residual_peak(residual: np.ndarray | None, i: int) -> float | None:
    """Follower i's largest residual of (12) (m/s^2), the size of its reference's infeasibility;
    None where the law records none (other laws, records made before it was recorded)."""
    if residual is None:
        return None
    column = residual[:, i]
    return _finite(float(np.nanmax(np.abs(column)))) if np.isfinite(column).any() else None


def _thruster_summary(thrusters, name: str) -> dict:
    """A craft's busiest thruster: its saturated time (s) and activity (rad/s^2); {} for the paper's hulls."""
    report = (thrusters or {}).get(name)
    if report is None:
        return {}
    return {"thruster_saturated_s": max(report["saturated_s"].values()),
            "thruster_activity_rad_s2": max(report["shaft_command_rate_rad_s2"].values())}


def summarize(result: RunResult) -> dict:
    """The ``summary.json`` contents of a run (see docs/scenes.md, "Outputs")."""
    scene, traj = result.scene, result.trajectory
    sim = scene.simulation
    # The last sample's input of a completed run is computed but never applied.
    applied = traj.inputs if result.diverged else traj.inputs[:-1]
    saturated = traj.saturated if result.diverged else traj.saturated[:-1]
    followers = {}
    for i, name in enumerate(traj.followers):
        j = traj.names.index(name)
        err = traj.formation_error[:, i]
        model = scene.models[j]
        settle = None if result.diverged else settle_time(traj.time, err, sim.settle_threshold)
        tau1, tau2 = _peak(applied[:, j, 0]), _peak(applied[:, j, 1])
        limit = scene.input_limits[j]
        held1, held2 = (None if x is None else min(x, bound) for x, bound in zip((tau1, tau2), limit))
        followers[name] = {
            "settle_time_s": settle,
            "final_position_error_m": _finite(err[-1]),
            "final_heading_error_rad": None if traj.errors is None else _finite(traj.errors[-1, i, 2]),
            "peak_abs_tau1": tau1,
            "peak_abs_tau2": tau2,
            "peak_applied_abs_tau1": held1,
            "peak_applied_abs_tau2": held2,
            "peak_surge_force_n": None if held1 is None else held1 * model.inertia.m11,
            "peak_yaw_moment_nm": None if held2 is None else held2 * model.inertia.m33,
            "low_speed_active_s": (None if traj.low_speed is None
                                   else float(np.count_nonzero(traj.low_speed[:, i]) * sim.control_period)),
            "reference_sway_residual_max_m_s2": _residual_peak(traj.sway_residual, i),
            "saturated_s": float(np.count_nonzero(saturated[:, j]) * sim.control_period),
            **_second_half(traj.time, err),
            **_ultimate(traj.time, err, sim.settle_threshold, result.diverged),
            **_thruster_summary(result.thrusters, name),
        }
    settles: list[float | None] = [f["settle_time_s"] for f in followers.values()]
    paper = result.law == "paper"
    simulated = float(traj.time[-1])
    return {
        "scene": scene.name,
        "scene_file": str(Path(scene.path).resolve()),
        "scene_overrides": list(scene.overrides),
        "plant": result.plant,
        "controller": {"law": result.law, "parameters": result.law_parameters, "source": result.law_origin or None},
        "engine": result.engine,
        "loop": result.loop,
        "engine_note": result.engine_note or None,
        "integrator": sim.integrator,
        "physics_step_s": sim.physics_step,
        "control_period_s": sim.control_period,
        "yaw_law": scene.gains.yaw_law if paper else None,
        "yaw_law_parameters": scene.gains.law_parameters if paper else None,
        "low_speed": scene.reference.low_speed,
        "speed_scale_m_s": scene.reference.speed_scale,
        "max_yaw_rate_rad_s": scene.reference.max_yaw_rate,
        "theorem_1_gain_condition": scene.gains.satisfies_theorem_1 if paper else None,
        "duration_s": sim.duration,
        "simulated_s": simulated,
        "wall_time_s": result.wall_time,
        "setup_time_s": result.setup_time,
        "real_time_factor": simulated / result.wall_time if result.wall_time > 0 else None,
        "diverged": result.diverged,
        "divergence_reason": result.reason or None,
        "settle_threshold_m": sim.settle_threshold,
        "ultimate_window_s": ultimate_window(traj.time),
        "formation_ball_entry_times_s": {f"{r:g}": _latest([f["ball_entry_times_s"][f"{r:g}"] for f in followers.values()])
                                         for r in BALL_RADII_M},
        "formation_settle_time_s": None if any(s is None for s in settles) else max(s for s in settles if s is not None),
        "shapes": shape_settle_times(result),
        "separation": {**separation(traj, sim.safety_distance, sim.control_period),
                       "collisions": None if result.contacts is None else result.contacts[0],
                       "contact_time_s": None if result.contacts is None else result.contacts[1]},
        "followers": followers,
        "thrusters": None if result.thrusters is None else dict(result.thrusters),
        "environment": None if result.environment is None else dict(result.environment),
    }
