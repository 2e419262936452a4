"""Frames of an episode as it runs, drawn by the video renderer (``render_mode="rgb_array"``)."""

from __future__ import annotations

import numpy as np

from formation_mj import simulation
from formation_mj.config.scene import Scene
from formation_mj.outputs.video import FrameRenderer, VideoOptions

__all__ = ["LiveRenderer"]


def _reach(scene: Scene) -> float:
    """Half the size of the area an episode can cover, m: the starts' spread plus the
    leader's scheduled path length (a bound: the renderer's clipping and water are fixed
    when its GL context is made)."""
    starts = np.array([v.position for v in scene.vessels], dtype=float)
    path = sum(abs(s.surge_speed) * s.duration for s in scene.leader.schedule.segments)
    return 0.5 * float(np.ptp(starts, axis=0).max()) + path + 1.0


class LiveRenderer:
    """One GL context for an environment's episodes; ``frame`` draws the last pose of the
    poses so far, with trails, slots and caption as the videos draw them."""

    def __init__(self, scene: Scene, options: VideoOptions = VideoOptions(speed=1.0)):
        self.options = options
        self.restart(scene)

    def restart(self, scene: Scene) -> None:
        """A new episode (its scene may start elsewhere)."""
        self.scene = scene
        self._slots: list[np.ndarray] = []  # (F, 2) per instant, computed once each
        self._renderer: FrameRenderer | None = getattr(self, "_renderer", None)
        if self._renderer is not None:
            self._renderer.__exit__(None, None, None)
            self._renderer = None

    def frame(self, poses: np.ndarray, period: float, leader_heading0: float | None) -> np.ndarray:
        """(height, width, 3) uint8: the frame at the last of ``poses`` (K, N, 3), one per control period."""
        times = np.arange(len(poses)) * period
        if leader_heading0 is None:  # before the leader's first instant: its heading at the start
            leader_heading0 = float(poses[0, self.scene.names.index(self.scene.leader.vessel), 2])
        new = slice(len(self._slots), len(poses))
        if new.start < new.stop:
            self._slots.extend(simulation.slots(self.scene, poses[new], times[new], leader_heading0))
        slots = np.array(self._slots)
        order = [self.scene.names.index(name) for name in self.scene.topology.order]
        trajectory = simulation.Trajectory(
            names=self.scene.names, followers=self.scene.topology.order, time=times, poses=poses,
            velocities=np.zeros_like(poses), inputs=np.zeros(poses.shape[:2] + (2,)), slots=slots,
            formation_error=np.hypot(*np.moveaxis(poses[:, order, :2] - slots, -1, 0)),
            saturated=np.zeros(poses.shape[:2], dtype=bool))
        if self._renderer is None:
            self._renderer = FrameRenderer(self.scene, trajectory, self.options, reach_m=_reach(self.scene))
        else:
            self._renderer.follow(trajectory)
        return self._renderer.render(float(times[-1]))

    def __exit__(self, *exc) -> None:
        if self._renderer is not None:
            self._renderer.__exit__(None, None, None)
            self._renderer = None
