"""The short way in from Python: ``formation_mj.run`` on a scene, a file or a shipped name."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from formation_mj import simulation
from formation_mj.config.catalog import scene_path
from formation_mj.config.scene import Scene, load_scene

__all__ = ["run"]


def run(
    scene: Scene | str | Path,
    plant: str = "mujoco",
    *,
    controller: simulation.ControllerChoice = None,
    parameters: Mapping[str, Any] | None = None,
    overrides: tuple[str, ...] = (),
    engine: str | None = None,
    progress: Callable[[float, float], None] | None = None,
) -> simulation.RunResult:
    """Run one scene's closed loop.

    Args:
        scene: a loaded Scene, a scene file, or a shipped scene's name (``"paper_triangle"``).
        plant: ``"mujoco"``, ``"mujoco-fluid"`` or ``"model"``.
        controller: the follower law: None (the scene's ``[controller] law``), a built-in
            name (``formation_mj.LAWS``), ``"module:Class"``, or a ``FollowerLaw`` subclass.
        parameters: keyword arguments for each follower's law (default: the scene's
            ``[controller.parameters]``).
        overrides: ``KEY=VALUE`` assignments, as ``formation-mj run --set`` (file or name only).
        engine: where the forces run (``"auto"``, ``"native"``, ``"python"``).
        progress: called as ``progress(t, duration)`` about every 1 % of the run.

    Returns:
        The RunResult; ``formation_mj.write_run`` writes its folder.
    """
    if not isinstance(scene, Scene):
        scene = load_scene(scene_path(str(scene)), tuple(overrides))
    elif overrides:
        raise ValueError("overrides apply to a scene file or name, not to a loaded Scene")
    return simulation.run(scene, plant, controller=controller, parameters=parameters, progress=progress, engine=engine)
