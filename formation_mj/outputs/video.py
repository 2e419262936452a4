"""Formation videos rendered headless from a run's trajectory.

Each frame poses the compiled scene at the frame's time (poses linearly interpolated
between control samples), renders it with ``mujoco.Renderer`` from a top-down camera
and adds what a formation researcher looks for: each vessel's trail, each follower's
desired slot p_bar_i (a disc in its colour), the communication links (grey lines,
follower to neighbour), the time and each follower's formation error. mediapy writes
the MP4 with the ffmpeg binary of the imageio-ffmpeg package.

Import this module only after ``formation_mj.outputs.gl.select_backend`` (or with MUJOCO_GL set):
MuJoCo fixes its OpenGL backend at import.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from pathlib import Path

import imageio_ffmpeg
import mediapy
import mujoco
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from formation_mj.config.scene import Scene
from formation_mj.outputs.sea_overlay import SeaOverlay, plane_homography
from formation_mj.plants.colours import vessel_colours
from formation_mj.plants.mjcf import CompiledScene, compile_scene
from formation_mj.simulation import Trajectory

__all__ = ["VideoOptions", "FrameRenderer", "render_video", "playback_speed", "round_length", "CAMERAS", "NAMES"]

CAMERAS = ("follow", "overview", "top")
NAMES = ("auto", "on", "off")  # vessel names beside the hulls: "auto" for fleets of up to NAMED_FLEET
NAMED_FLEET = 20  # beyond this many vessels, "auto" names only the leader and the worst follower
LONGEST_AUTO_VIDEO_S = 60.0  # the default playback speed keeps a video within a minute
SPEEDS = (1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0)  # the default's choices
MARKER_PX = 8  # a hull drawn shorter than this many pixels gets a marker, so every vessel shows
CAPTION_FOLLOWERS = 6  # beyond this many followers the caption gives the worst and the median (a panel of
                       # ten rows covers a third of a 640x360 frame)
TRAIL_TURN_RAD = 0.05  # a trail vertex wherever the path has turned this much since the last one
TRAIL_MAX_GAP_M = 2.0  # ... or run this far (every vertex is a line geom, which costs render time)
SLOT_RADIUS_M = 0.08
WATER_Z = 0.002  # overlays float just above the water plane, m


MAX_FPS = 240.0  # frames per second of video
MAX_SIZE = (7680, 4320)  # px: 8K
MAX_FRAMES = 216_000  # frames of one video: an hour at 60 frames/s

@dataclasses.dataclass(frozen=True)
class VideoOptions:
    """What a video looks like."""

    fps: float = 30.0  # frames per second of video
    width: int = 640  # px
    height: int = 360  # px
    camera: str = "follow"  # "follow" the formation, "overview" of the whole run, or the MJCF "top" camera
    trail_s: float = 30.0  # trail length, s of simulated time (0: the whole path so far)
    speed: float | None = None  # simulated seconds per video second (None: playback_speed of the run's length)
    margin: float = 1.4  # follow camera: view size over the formation's extent
    multisamples: int = 2  # MSAA samples (4 looks the same from above and costs ~10 % more on llvmpipe)
    names: str = "auto"  # vessel names beside the hulls: one of NAMES
    scale_bar: bool = True  # a bar of a round length in metres, bottom left

    def __post_init__(self) -> None:
        if self.camera not in CAMERAS:
            raise ValueError(f"camera must be one of {', '.join(CAMERAS)}, got {self.camera!r}")
        if self.names not in NAMES:
            raise ValueError(f"names must be one of {', '.join(NAMES)}, got {self.names!r}")
        positive = ("fps", "width", "height", "margin") + (() if self.speed is None else ("speed",))
        for name in (*positive, "trail_s"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite, got {getattr(self, name)!r}")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")
        for name, most in (("fps", MAX_FPS), ("width", MAX_SIZE[0]), ("height", MAX_SIZE[1])):
            if getattr(self, name) > most:
                raise ValueError(f"{name} must be at most {most}, got {getattr(self, name)!r}")
        if not 0 <= self.multisamples <= 16:
            raise ValueError(f"multisamples must be between 0 and 16, got {self.multisamples!r}")
        if self.trail_s < 0:
            raise ValueError(f"trail_s must be >= 0, got {self.trail_s!r}")

    def playback(self, duration_s: float) -> float:
        """Simulated seconds per video second for a run of ``duration_s``: ``speed``, or
        ``playback_speed``'s default."""
        return self.speed if self.speed is not None else playback_speed(duration_s)

    def frame_count(self, duration_s: float) -> int:
        """Frames of the video of a run of ``duration_s``; ValueError beyond MAX_FRAMES."""
        count = int(math.floor(duration_s * self.fps / self.playback(duration_s) + 1e-9)) + 1
        if count > MAX_FRAMES:
            raise ValueError(f"speed {self.playback(duration_s):g} at {self.fps:g} frames/s makes {count:.3g} frames of "
                             f"a {duration_s:g} s run, more than {MAX_FRAMES} (an hour at 60 frames/s): raise the speed")
        return count


def playback_speed(duration_s: float) -> float:
    """The default playback speed of a run lasting ``duration_s``: the smallest of SPEEDS
    that keeps the video within LONGEST_AUTO_VIDEO_S (real time for a run of up to a
    minute, 2x for the paper's 100 s, 20x for a 20-minute sea trial)."""
    return next((v for v in SPEEDS if duration_s / v <= LONGEST_AUTO_VIDEO_S), SPEEDS[-1])


def round_length(most: float) -> float:
    """The largest 1, 2 or 5 times a power of ten not above ``most`` (> 0): a scale bar's length."""
    power = 10.0 ** math.floor(math.log10(most))
    return next(f * power for f in (5.0, 2.0, 1.0) if f * power <= most * (1 + 1e-12))


def _font(size: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow without FreeType
        return ImageFont.load_default()


def _trail_vertices(poses: np.ndarray) -> np.ndarray:
    """Sample indices where a path (K, 3) has turned TRAIL_TURN_RAD or run TRAIL_MAX_GAP_M
    since the previous vertex: straight legs become one segment."""
    keys, last = [0], 0
    direction = np.unwrap(np.arctan2(*np.diff(poses[:, :2], axis=0).T[::-1])) if len(poses) > 1 else np.zeros(0)
    for j in range(1, len(poses) - 1):
        turned = abs(direction[j - 1] - direction[last]) if j - 1 >= last else 0.0
        if turned > TRAIL_TURN_RAD or np.hypot(*(poses[j, :2] - poses[keys[-1], :2])) > TRAIL_MAX_GAP_M:
            keys.append(j)
            last = j
    return np.array(keys, dtype=int)


class FrameRenderer:
    """Renders frames of one trajectory; use as a context manager (it owns a GL context)."""

    def __init__(self, scene: Scene, trajectory: Trajectory, options: VideoOptions = VideoOptions(),
                 compiled: CompiledScene | None = None, reach_m: float | None = None):
        """``reach_m``: half the size of the area the frames show, m (default: the trajectory's);
        a renderer that is given a growing trajectory (``follow``) needs it."""
        self.scene, self.options = scene, options
        self.compiled = compiled or compile_scene(scene)
        self.model = self.compiled.model
        self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, options.width)
        self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, options.height)
        self.model.vis.quality.offsamples = options.multisamples
        # MuJoCo's clipping planes and its drawing of the infinite water plane scale with the
        # model's extent, computed at compile time with every vessel at the origin (0.5 m), and
        # fixed when the GL context is made: a 200 m fleet would be clipped and float over a
        # 60 m square of water. Give both the run's area before the Renderer exists.
        xy = trajectory.poses[..., :2].reshape(-1, 2)
        reach = 0.5 * float(np.ptp(xy, axis=0).max()) + 1.0 if len(xy) else 1.0
        self.model.stat.extent = max(float(self.model.stat.extent), reach, reach_m or 0.0)
        self.data = mujoco.MjData(self.model)
        self.renderer = mujoco.Renderer(self.model, options.height, options.width)
        for flag in ("mjRND_SHADOW", "mjRND_REFLECTION", "mjRND_SKYBOX", "mjRND_HAZE"):  # nothing to see top-down
            self.renderer.scene.flags[getattr(mujoco.mjtRndFlag, flag)] = 0
        self.camera = mujoco.MjvCamera()
        if options.camera == "top":
            self.camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
            self.camera.fixedcamid = self.model.camera("top").id
        else:
            self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
            self.camera.elevation, self.camera.azimuth = -90.0, 90.0  # x right, y up on screen
        self._fovy = math.radians(self.model.vis.global_.fovy)
        self._distance: float | None = None
        names = trajectory.names
        self._index = {name: i for i, name in enumerate(names)}
        self._links = [(self._index[l.follower], self._index[l.neighbour]) for l in scene.topology.links if l.weight > 0]
        self._followers = [self._index[name] for name in trajectory.followers]
        self._rgba = np.c_[vessel_colours(len(names)), np.ones(len(names))].astype(np.float32)
        self._font = _font(max(12, options.height // 24))
        self._masks: dict[str, np.ndarray] = {}
        self._sea = _sea_overlay(scene)
        crowded = options.names == "auto" and len(names) > NAMED_FLEET  # then the leader and the worst follower
        self._named = set() if options.names == "off" else {0} if crowded else set(range(len(names)))
        self._name_worst = crowded
        self._label_font = _font(max(10, options.height // 30))
        self._labels: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self._lengths = _hull_lengths(self.model, self.compiled.body_index)
        self.follow(trajectory)

    def follow(self, trajectory: Trajectory) -> None:
        """Render frames of ``trajectory`` from now on: the same scene's vessels (e.g. a run so far)."""
        self.traj = trajectory
        self._slots = trajectory.slots  # p_bar_i, (K, F, 2)
        xy = np.concatenate([trajectory.poses[..., :2].reshape(-1, 2), self._slots.reshape(-1, 2)])
        self._overview = (0.5 * (xy.min(axis=0) + xy.max(axis=0)), xy.max(axis=0) - xy.min(axis=0))
        self._trail_keys = [_trail_vertices(trajectory.poses[:, i]) for i in range(len(trajectory.names))]
        self.speed = self.options.playback(float(trajectory.time[-1]))

    def __enter__(self) -> "FrameRenderer":
        return self

    def __exit__(self, *exc) -> None:
        self.renderer.close()

    @property
    def frame_times(self) -> np.ndarray:
        """Simulated time of every frame, s."""
        count = self.options.frame_count(float(self.traj.time[-1]))
        return np.arange(count) * self.speed / self.options.fps

    def _sample(self, t: float) -> tuple[np.ndarray, np.ndarray, int]:
        """Poses (N, 3) and slots (F, 2) at time t, and the last sample index at or before t."""
        times = self.traj.time
        k = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 1))
        if k == len(times) - 1:
            return self.traj.poses[k], self._slots[k], k
        a = (t - times[k]) / (times[k + 1] - times[k])
        poses = (1 - a) * self.traj.poses[k] + a * self.traj.poses[k + 1]
        return poses, (1 - a) * self._slots[k] + a * self._slots[k + 1], k

    def _aim(self, poses: np.ndarray, slots: np.ndarray) -> None:
        if self.options.camera == "top":
            return
        aspect = self.options.width / self.options.height
        if self.options.camera == "overview":
            centre, size = self._overview
            size = size * 1.1 + 1.0
        else:
            xy = np.concatenate([poses[:, :2], slots])
            centre = 0.5 * (xy.min(axis=0) + xy.max(axis=0))
            size = (xy.max(axis=0) - xy.min(axis=0)) * self.options.margin + 1.0
        half_height = 0.5 * max(size[1], size[0] / aspect)
        distance = half_height / math.tan(0.5 * self._fovy)
        # smooth zoom (time constant ~1 s of video) so the picture does not breathe
        if self._distance is None or self.options.camera == "overview":
            self._distance = distance
        else:
            self._distance += (distance - self._distance) * min(1.0, 1.0 / self.options.fps)
            self._distance = max(self._distance, distance * 0.8)
        self.camera.lookat[:] = [centre[0], centre[1], 0.0]
        self.camera.distance = self._distance

    def _add_geom(self, kind: int, size, pos, rgba, mat=None) -> mujoco.MjvGeom | None:
        scn = self.renderer.scene
        if scn.ngeom >= scn.maxgeom:
            return None
        geom = scn.geoms[scn.ngeom]
        mujoco.mjv_initGeom(geom, kind, np.asarray(size, float), np.asarray(pos, float),
                            (np.eye(3) if mat is None else mat).ravel(), np.asarray(rgba, np.float32))
        scn.ngeom += 1
        return geom

    def _add_line(self, a, b, rgba, width: float) -> None:
        geom = self._add_geom(mujoco.mjtGeom.mjGEOM_LINE, [0, 0, 0], [0, 0, 0], rgba)
        if geom is not None:
            mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_LINE, width,
                                 np.array([a[0], a[1], WATER_Z]), np.array([b[0], b[1], WATER_Z]))

    def _overlays(self, t: float, poses: np.ndarray, slots: np.ndarray, k: int) -> None:
        times, traj = self.traj.time, self.traj
        start = 0 if self.options.trail_s == 0 else int(np.searchsorted(times, t - self.options.trail_s))
        for i in range(len(traj.names)):
            keys = self._trail_keys[i]
            picks = [start, *keys[np.searchsorted(keys, start, side="right") : np.searchsorted(keys, k, side="right")], k]
            pts = [traj.poses[j, i, :2] for j in picks] + [poses[i, :2]]
            colour = self._rgba[i]  # overlays are opaque: transparency costs MuJoCo a sorted pass
            for a, b in zip(pts[:-1], pts[1:]):
                if np.any(a != b):
                    self._add_line(a, b, colour, 2.0)
        for i, j in self._links:
            self._add_line(poses[i, :2], poses[j, :2], [0.85, 0.85, 0.85, 1.0], 1.5)
        for f, i in enumerate(self._followers):
            rgba = 0.5 * self._rgba[i] + 0.5  # a pale disc of the vessel's colour
            rgba[3] = 1.0
            self._add_geom(mujoco.mjtGeom.mjGEOM_CYLINDER, [SLOT_RADIUS_M, 0.001, 0.0],
                           [slots[f, 0], slots[f, 1], WATER_Z], rgba)

    def _text(self, text: str) -> np.ndarray:
        """Coverage mask (h, w) of a caption line in [0, 1], cached (most lines repeat)."""
        mask = self._masks.get(text)
        if mask is None:
            _, _, right, bottom = self._font.getbbox(text)
            image = Image.new("L", (max(1, int(right)), max(1, int(bottom))))
            ImageDraw.Draw(image).text((0, 0), text, fill=255, font=self._font)
            mask = np.asarray(image, np.float32)[..., None] / 255.0
            if len(self._masks) > 4096:
                self._masks.clear()
            self._masks[text] = mask
        return mask

    def _caption(self, frame: np.ndarray, t: float, k: int) -> np.ndarray:
        """Time and each follower's formation error (a large fleet's worst and median) on a dark panel."""
        white = np.array([255.0, 255.0, 255.0])
        rows = [(f"t = {t:6.2f} s" + ("" if self.speed == 1.0 else f"  ({self.speed:g}x)"), white)]
        errors = self.traj.formation_error[k]
        if len(self._followers) > CAPTION_FOLLOWERS:  # many: the worst follower and the median
            worst = int(np.nanargmax(errors)) if np.isfinite(errors).any() else 0
            i = self._followers[worst]
            rows.append((f"largest |p - p_bar| = {errors[worst]:.3f} m ({self.traj.names[i]})", 255.0 * self._rgba[i, :3]))
            rows.append((f"median over {len(errors)} followers = {np.nanmedian(errors):.3f} m", white))
        else:
            for f, i in enumerate(self._followers):
                rows.append((f"{self.traj.names[i]}: |p - p_bar| = {errors[f]:.3f} m", 255.0 * self._rgba[i, :3]))
        masks = [self._text(text) for text, _ in rows]
        line = max(m.shape[0] for m in masks) + 4
        height = min(frame.shape[0], 8 + line * len(rows))
        width = min(frame.shape[1], 16 + max(m.shape[1] for m in masks))
        frame[:height, :width] = (frame[:height, :width] * 0.35).astype(np.uint8)
        for row, ((_, colour), mask) in enumerate(zip(rows, masks)):
            _blend(frame, mask, 4 + line * row, 8, colour)
        return frame

    def render(self, t: float) -> np.ndarray:
        """The frame at simulated time t: (height, width, 3) uint8."""
        poses, slots, k = self._sample(t)
        self.data.qpos[self.compiled.qpos_index] = poses
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)
        self._aim(poses, slots)
        self.renderer.update_scene(self.data, self.camera)
        self._overlays(t, poses, slots, k)
        frame = self.renderer.render()
        if self._sea is not None:
            centre = poses[:, :2].mean(axis=0)
            homography = plane_homography(self.project, centre, max(1.0, 0.25 * self.camera.distance))
            frame = self._sea.apply(frame, t, poses, homography, self.project)
        frame = self._annotate(frame, poses, k)
        return self._caption(frame, t, k)

    def _annotate(self, frame: np.ndarray, poses: np.ndarray, k: int) -> np.ndarray:
        """Markers for hulls too small to see, vessel names and the scale bar, drawn in pixels
        (in place) from cached masks: a name is rasterised once, not every frame."""
        pixels = self.project(np.c_[poses[:, :2], np.full(len(poses), WATER_Z)])
        centre = self.project(np.array([[*self.camera.lookat[:2], 0.0], [self.camera.lookat[0] + 1.0,
                                                                          self.camera.lookat[1], 0.0]]))
        px_per_m = float(np.hypot(*(centre[1] - centre[0])))
        small = self._lengths * px_per_m < MARKER_PX
        named = set(self._named)
        if self._name_worst and self._followers:
            errors = self.traj.formation_error[k]
            if np.isfinite(errors).any():
                named.add(self._followers[int(np.nanargmax(errors))])
        white = np.array([255.0, 255.0, 255.0])
        for tiny in np.flatnonzero(small):
            col, row = pixels[tiny]
            _blend(frame, _DOT_RING, int(round(row)) - 3, int(round(col)) - 3, white)
            _blend(frame, _DOT, int(round(row)) - 3, int(round(col)) - 3, 255.0 * self._rgba[tiny, :3])
        for i in sorted(named):
            col, row = pixels[i]
            offset = 0.6 * self._lengths[i] * px_per_m + 4
            outline, fill = self._label(self.traj.names[i] + (" (leader)" if i == 0 else ""))
            top, left = int(row - offset), int(col + offset)
            _blend(frame, outline, top, left, np.zeros(3))
            _blend(frame, fill, top, left, white)
        if self.options.scale_bar and px_per_m > 0:
            self._scale_bar(frame, px_per_m)
        return frame

    def _label(self, text: str) -> tuple[np.ndarray, np.ndarray]:
        """(outline, fill) coverage masks in [0, 1] of a vessel's name: white text with a
        2-pixel dark outline, readable on water and on the hulls; cached."""
        cached = self._labels.get(text)
        if cached is not None:
            return cached
        _, _, right, bottom = self._label_font.getbbox(text, stroke_width=2)
        size = (max(1, int(right) + 2), max(1, int(bottom) + 2))
        outline, fill = Image.new("L", size), Image.new("L", size)
        ImageDraw.Draw(outline).text((1, 1), text, font=self._label_font, fill=255, stroke_width=2, stroke_fill=255)
        ImageDraw.Draw(fill).text((1, 1), text, font=self._label_font, fill=255)
        masks = (np.asarray(outline, np.float32)[..., None] / 255.0, np.asarray(fill, np.float32)[..., None] / 255.0)
        if len(self._labels) > 4096:
            self._labels.clear()
        self._labels[text] = masks
        return masks

    def _scale_bar(self, frame: np.ndarray, px_per_m: float) -> None:
        """A white bar of a round length (at most a fifth of the frame's width) on a dark
        panel, bottom left, its length in metres above it."""
        metres = round_length(0.2 * self.options.width / px_per_m)
        length = int(round(metres * px_per_m))
        _, fill = self._label(f"{metres:g} m")
        text_h, text_w = fill.shape[:2]
        height, width = frame.shape[:2]
        left, bottom = 10, height - 10
        top = max(0, bottom - text_h - 14)
        frame[top:min(height, bottom + 4), max(0, left - 6):min(width, left + max(length, text_w) + 6)] = (24, 32, 40)
        frame[bottom - 4:bottom, left:min(width, left + length + 1)] = 255
        for x in (left, left + length):
            frame[bottom - 8:bottom, max(0, x - 1):min(width, x + 1)] = 255
        _blend(frame, fill, bottom - text_h - 10, left, np.array([255.0, 255.0, 255.0]))

    def frames(self) -> Iterator[np.ndarray]:
        for t in self.frame_times:
            yield self.render(float(t))

    def project(self, points: np.ndarray) -> np.ndarray:
        """Pixel (column, row) of world points (n, 3) in the last rendered frame."""
        cam = self.renderer.scene.camera[0]
        pos, forward, up = np.array(cam.pos), np.array(cam.forward), np.array(cam.up)
        right = np.cross(forward, up)
        rel = np.asarray(points, float) - pos
        depth = rel @ forward
        x = (rel @ right) / depth * cam.frustum_near
        y = (rel @ up) / depth * cam.frustum_near
        half_h = 0.5 * (cam.frustum_top - cam.frustum_bottom)
        half_w = half_h * self.options.width / self.options.height
        col = (x - cam.frustum_center + half_w) / (2 * half_w) * self.options.width
        row = (half_h - (y - 0.5 * (cam.frustum_top + cam.frustum_bottom))) / (2 * half_h) * self.options.height
        return np.stack([col, row], axis=-1)


def _disc(radius: float) -> np.ndarray:
    """Coverage (7, 7, 1) of a disc of ``radius`` px centred in a 7-pixel square."""
    rows, cols = np.mgrid[-3:4, -3:4]
    return np.clip(radius + 0.5 - np.hypot(rows, cols), 0.0, 1.0).astype(np.float32)[..., None]


_DOT_RING, _DOT = _disc(3.4), _disc(2.4)  # a vessel's dot: its colour inside a white ring


def _blend(frame: np.ndarray, mask: np.ndarray, top: int, left: int, colour: np.ndarray) -> None:
    """Paint ``colour`` (3,) into ``frame`` with coverage ``mask`` (h, w, 1) at (top, left), clipped to the frame."""
    height, width = frame.shape[:2]
    r0, c0 = max(0, top), max(0, left)
    r1, c1 = min(height, top + mask.shape[0]), min(width, left + mask.shape[1])
    if r0 >= r1 or c0 >= c1:
        return
    m = mask[r0 - top:r1 - top, c0 - left:c1 - left]
    region = frame[r0:r1, c0:c1]
    region[:] = (region * (1.0 - m) + colour * m).astype(np.uint8)


def _hull_lengths(model: mujoco.MjModel, bodies: np.ndarray) -> np.ndarray:
    """(N,) each vessel's drawn length, m: twice the largest bounding radius of its body's geoms."""
    return np.array([2.0 * float(model.geom_rbound[model.geom_bodyid == b].max(initial=0.0)) for b in bodies])


def _sea_overlay(scene: Scene) -> SeaOverlay | None:
    """The scene's sea and wind for its frames (drawn again from the scene's seed), or None."""
    if scene.sea is None and scene.wind is None:
        return None
    components = None if scene.sea is None else scene.sea.draw(scene.simulation.seed)
    hs = 0.0 if components is None else 4.0 * math.sqrt(components.variance)
    crafts = [v.type.craft for v in scene.vessels]  # a sea or wind is for crafts only (config.scene)
    footprints = [(c.length, c.beam) for c in crafts if c is not None]
    return SeaOverlay(components, hs, np.array(footprints), scene.wind)


def render_video(scene: Scene, trajectory: Trajectory, path: Path, options: VideoOptions = VideoOptions(),
                 *, progress=None) -> int:
    """Write ``path`` (MP4, H.264); returns the number of frames."""
    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    with FrameRenderer(scene, trajectory, options) as frames:
        times = frames.frame_times
        with mediapy.VideoWriter(path, shape=(options.height, options.width), fps=options.fps) as writer:
            for n, t in enumerate(times):
                writer.add_image(frames.render(float(t)))
                if progress is not None and n % max(1, len(times) // 100) == 0:
                    progress(float(t), float(times[-1]))
    return len(times)
