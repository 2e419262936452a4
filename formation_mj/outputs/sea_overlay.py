"""The sea and wind drawn on a video frame: the elevation field shaded on the water, a wind arrow.

The elevation ``zeta(x, y, t)`` is evaluated on a coarse grid of the frame's pixels (one
point every ``GRID_PX`` pixels, mapped to the water plane through the camera's
homography), smoothly upsampled and added to the water's brightness: crests lighter,
troughs darker, at full strength for ``|zeta| >= Hs / 2``. The hulls' footprints (length x
beam rectangles at their poses) are left unshaded. The wind arrow in the lower right corner
points where the mean wind blows, with its speed at the hulls' scale.
"""

from __future__ import annotations

import math

import numpy as np
from PIL import Image, ImageDraw

from formation_mj.environment.waves import WaveComponents, direction_toward
from formation_mj.environment.wind import Wind

__all__ = ["SeaOverlay", "plane_homography"]

GRID_PX = 8  # px between elevation samples
SHADE = 70.0  # brightness change at |zeta| = Hs / 2, of 255


def plane_homography(project, centre: np.ndarray, size: float) -> np.ndarray:
    """The 3x3 map from pixels (col, row, 1) to world points (x, y, 1) on the water plane z = 0,
    from ``project`` (world points (n, 3) -> pixels (n, 2)) applied to four points around
    ``centre`` (2,) ``size`` m apart."""
    world = centre + size * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    pixels = project(np.column_stack([world, np.zeros(4)]))
    rows = []
    for (u, v), (x, y) in zip(pixels, world):  # x = (h11 u + h12 v + h13) / (h31 u + h32 v + 1), y likewise
        rows.append([u, v, 1, 0, 0, 0, -x * u, -x * v])
        rows.append([0, 0, 0, u, v, 1, -y * u, -y * v])
    h = np.linalg.solve(np.array(rows), world.ravel())
    return np.append(h, 1.0).reshape(3, 3)


class SeaOverlay:
    """Shades one run's sea onto its frames and draws its wind arrow."""

    def __init__(self, components: WaveComponents | None, hs: float, footprints: np.ndarray, wind: Wind | None):
        """``footprints``: (N, 2) length and beam of each vessel, m."""
        self.components, self.hs, self.footprints, self.wind = components, hs, np.asarray(footprints, float), wind

    def apply(self, frame: np.ndarray, t: float, poses: np.ndarray, homography: np.ndarray,
              project) -> np.ndarray:
        """``frame`` (h, w, 3) uint8 with the sea shaded under poses (N, 3) at time t."""
        height, width = frame.shape[:2]
        if self.components is not None and self.hs > 0:
            cols = np.arange(0, width + GRID_PX, GRID_PX, dtype=float)
            rows = np.arange(0, height + GRID_PX, GRID_PX, dtype=float)
            u, v = np.meshgrid(cols, rows)
            world = np.stack([u.ravel(), v.ravel(), np.ones(u.size)]).T @ homography.T
            xy = world[:, :2] / world[:, 2:3]
            zeta = self.components.elevation(t, xy).reshape(u.shape)
            shade = np.clip(zeta / (0.5 * self.hs), -1.0, 1.0) * SHADE
            image = Image.fromarray(shade.astype(np.float32)).resize(
                (len(cols) * GRID_PX, len(rows) * GRID_PX), Image.Resampling.BICUBIC)
            field = np.asarray(image)[:height, :width]
            mask = self._water(poses, project, (width, height))
            out = frame.astype(np.float32)
            out += (field * mask)[..., None]
            frame = np.clip(out, 0, 255).astype(np.uint8)
        if self.wind is not None:
            frame = self._arrow(frame, project, poses)
        return frame

    def _water(self, poses: np.ndarray, project, size: tuple[int, int]) -> np.ndarray:
        """1 on water, 0 on the hulls' footprints, (h, w)."""
        image = Image.new("L", size, 255)
        draw = ImageDraw.Draw(image)
        corners = np.array([[0.5, 0.5], [0.5, -0.5], [-0.5, -0.5], [-0.5, 0.5]])
        for (x, y, heading), (length, beam) in zip(poses, self.footprints):
            c, s = math.cos(heading), math.sin(heading)
            local = corners * [length * 1.1, beam * 1.2]
            world = np.column_stack([x + c * local[:, 0] - s * local[:, 1], y + s * local[:, 0] + c * local[:, 1],
                                     np.zeros(4)])
            draw.polygon([tuple(p) for p in project(world)], fill=0)
        return np.asarray(image, np.float32) / 255.0

    def _arrow(self, frame: np.ndarray, project, poses: np.ndarray) -> np.ndarray:
        """The mean wind's direction as an arrow in the lower right corner, its speed under it."""
        assert self.wind is not None
        toward = direction_toward(self.wind.from_direction)
        here = poses[:, :2].mean(axis=0)
        a, b = project(np.array([[*here, 0.0], [here[0] + math.cos(toward), here[1] + math.sin(toward), 0.0]]))
        direction = (b - a) / max(float(np.hypot(*(b - a))), 1e-9)  # on screen
        normal = np.array([-direction[1], direction[0]])
        height, width = frame.shape[:2]
        length = 0.08 * min(width, height) + 8
        centre = np.array([width - length - 16, height - length - 16])
        tail, tip = centre - direction * length / 2, centre + direction * length / 2
        box = (int(centre[0] - length), int(centre[1] - length / 2 - 8), int(centre[0] + length),
               int(centre[1] + length / 2 + 22))
        frame = frame.copy()
        frame[max(box[1], 0):box[3], max(box[0], 0):box[2]] = (
            frame[max(box[1], 0):box[3], max(box[0], 0):box[2]] * 0.35).astype(np.uint8)  # a dark panel, as the caption's
        image = Image.fromarray(frame)
        draw = ImageDraw.Draw(image)
        draw.line([tuple(tail), tuple(tip - direction * 6)], fill=(255, 255, 255), width=3)
        draw.polygon([tuple(tip), tuple(tip - direction * 10 + normal * 6), tuple(tip - direction * 10 - normal * 6)],
                     fill=(255, 255, 255))
        label = f"wind {self.wind.model_speed:.1f} m/s"
        left, top, right, bottom = draw.textbbox((0, 0), label)
        draw.text((centre[0] - (right - left) / 2, centre[1] + length / 2 + 4), label, fill=(255, 255, 255))
        return np.array(image)
