"""Plants compared on one scene: the MuJoCo plants against the independent model plant."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from formation_mj import simulation
from formation_mj.config.scene import Scene
from formation_mj.outputs import metrics
from formation_mj.simulation import RunResult

__all__ = ["compare", "validate", "plants_for", "VALIDATED_PLANTS", "CRAFT_PLANTS"]

VALIDATED_PLANTS = ("model", "mujoco", "mujoco-fluid")
CRAFT_PLANTS = ("model", "mujoco")  # crafts have no mujoco-fluid plant: their hydrodynamics are Fossen's
PAIRS = (("mujoco", "model"), ("mujoco-fluid", "model"), ("mujoco-fluid", "mujoco"))


def compare(a: RunResult, b: RunResult) -> dict:
    """Deviation of run ``a`` from run ``b`` over their common samples (all vessels).

    Position deviation is the Euclidean distance between a vessel's positions in the two
    runs at the same instant, m; heading deviation |theta_a - theta_b|, rad.
    """
    n = min(len(a.trajectory.time), len(b.trajectory.time))
    pa, pb = a.trajectory.poses[:n], b.trajectory.poses[:n]
    distance = np.linalg.norm(pa[..., :2] - pb[..., :2], axis=-1)
    settle_a = metrics.summarize(a)["formation_settle_time_s"]
    settle_b = metrics.summarize(b)["formation_settle_time_s"]
    return {
        "a": a.plant,
        "b": b.plant,
        "max_position_deviation_m": float(distance.max()),
        "rms_position_deviation_m": float(np.sqrt(np.mean(distance**2))),
        "max_heading_deviation_rad": float(np.max(np.abs(pa[..., 2] - pb[..., 2]))),
        "settle_time_difference_s": None if settle_a is None or settle_b is None else settle_a - settle_b,
        "compared_s": float(a.trajectory.time[n - 1]),
        "diverged": {a.plant: a.diverged, b.plant: b.diverged},
    }


def plants_for(scene: Scene) -> tuple[str, ...]:
    """The plants a scene is validated on: all three, or the model and MuJoCo plants for crafts."""
    return CRAFT_PLANTS if any(v.type.craft is not None for v in scene.vessels) else VALIDATED_PLANTS


def validate(scene: Scene, plants: tuple[str, ...] | None = None, *,
             progress: Callable[[str, float, float], None] | None = None) -> tuple[dict[str, RunResult], dict]:
    """Run the scene on every plant (default ``plants_for(scene)``) and compare each pair (MuJoCo plants first)."""
    plants = plants_for(scene) if plants is None else plants
    def reporter(plant):
        return None if progress is None else (lambda t, duration: progress(plant, t, duration))

    results = {plant: simulation.run(scene, plant, progress=reporter(plant)) for plant in plants}
    pairs = [compare(results[a], results[b]) for a, b in PAIRS if a in results and b in results]
    report = {
        "scene": scene.name,
        "integrator": scene.simulation.integrator,
        "physics_step_s": scene.simulation.physics_step,
        "pairs": pairs,
    }
    return results, report
