"""Figures of a run: the paper's Fig. 2 (paths) and Fig. 3 (errors), the inputs against
their limits, and the formation-error norm; in PNG, PDF or SVG."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure

from formation_mj.control.topology import Topology
from formation_mj.outputs.metrics import MANY_FOLLOWERS
from formation_mj.simulation import Trajectory

__all__ = ["FigureOptions", "FORMATS", "plot_paths", "plot_errors", "plot_inputs", "plot_error_norm", "plot_overlay",
           "vessel_colours", "new_figure", "save"]

FORMATS = ("png", "pdf", "svg")


@dataclasses.dataclass(frozen=True)
class FigureOptions:
    """How figures are written: file format, titles on or off, raster resolution."""

    format: str = "png"  # one of FORMATS (pdf and svg are vector: the dpi only sizes raster parts)
    titles: bool = True  # a paper sets its own captions: False leaves the axes untitled
    dpi: int = 200  # dots per inch of PNGs

    def __post_init__(self) -> None:
        if self.format not in FORMATS:
            raise ValueError(f"figure format must be one of {', '.join(FORMATS)}, got {self.format!r}")
        if not (isinstance(self.dpi, int) and 50 <= self.dpi <= 1200):
            raise ValueError(f"dpi must be an integer between 50 and 1200, got {self.dpi!r}")

    def path(self, folder: Path, stem: str) -> Path:
        return folder / f"{stem}.{self.format}"


def new_figure(nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float],
               **subplots: Any) -> tuple[Figure, Any]:
    """A figure and its axes (as ``pyplot.subplots``), drawn by its own Agg canvas outside
    pyplot: writing figures neither chooses nor changes the user's backend, nor touches
    pyplot's figures."""
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig, fig.subplots(nrows, ncols, **subplots)


def save(fig: Figure, path: Path, options: "FigureOptions", *, title: str = "", ax=None) -> None:
    """Title (unless switched off), lay out, and write without a timestamp (reproducible files)."""
    if options.titles and title:
        (ax or fig.axes[0]).set_title(title, fontsize=10)
    fig.tight_layout()
    metadata = {"Software": None} if options.format == "png" else {"Creator": None} if options.format == "svg" else \
        {"Creator": None, "Producer": None, "CreationDate": None}
    fig.savefig(path, dpi=options.dpi, metadata=metadata)


HULL = np.array([[0.5, 0.0], [0.2, 0.18], [-0.5, 0.18], [-0.5, -0.18], [0.2, -0.18]])  # unit-length outline


def vessel_colours(n: int) -> list[str]:
    """One colour per vessel, leader first (matplotlib's tab10 cycle)."""
    cycle = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    return [cycle[i % len(cycle)] for i in range(n)]


def _hull(pose: np.ndarray, length: float) -> np.ndarray:
    c, s = np.cos(pose[2]), np.sin(pose[2])
    pts = HULL * length
    return np.stack([pose[0] + c * pts[:, 0] - s * pts[:, 1], pose[1] + s * pts[:, 0] + c * pts[:, 1]], axis=1)


TOLERANCE_PX = 0.05  # how far a PNG's line may move for samples left out: a twentieth of a pixel
CHORD = 32  # samples per stretch that may be drawn as one straight segment


def _kept(t: np.ndarray, lines: np.ndarray, fig: Figure, options: FigureOptions) -> np.ndarray | None:
    """(M, K) which samples of each of ``lines`` (M, K) against ``t`` (K,) a PNG needs, or
    None (all: a vector format, or a short run).

    A stretch of CHORD samples whose every sample lies within a tolerance of the straight
    line between its two ends is drawn as that line: the drawn curve then moves by at
    most TOLERANCE_PX of a pixel. The tolerance in data units is the pixel's height at
    most: the data's range over the figure's full height (the axes are shorter, and
    their limits wider). Each line's lowest and highest finite samples are kept, so the
    axes' limits do not change; a stretch with a NaN or inf is kept whole. A 100-vessel
    run of 10,001 samples draws about a tenth of its samples, and looks the same.
    """
    k = len(t)
    if options.format != "png" or k < 4 * CHORD or not lines.size:
        return None
    finite = np.isfinite(lines)
    whole = bool(finite.all())
    values = lines if whole else lines[finite]
    if not values.size:
        return None
    tolerance = TOLERANCE_PX * float(values.max() - values.min()) / (fig.get_figheight() * options.dpi)
    blocks = (k - 1) // CHORD
    n = blocks * CHORD
    stretch = lines[:, :n].reshape(len(lines), blocks, CHORD)
    span = t[:n].reshape(blocks, CHORD)
    fraction = (span - span[:, :1]) / (t[CHORD:n + 1:CHORD, None] - span[:, :1])  # (blocks, CHORD) from 0 to 1
    with np.errstate(invalid="ignore", over="ignore"):
        rise = lines[:, CHORD:n + 1:CHORD] - stretch[:, :, 0]  # (M, blocks) end minus start
        off = stretch - stretch[:, :, :1]
        off -= rise[:, :, None] * fraction
        np.abs(off, out=off)
        straight = off.max(axis=2) <= tolerance  # NaN: not straight
    keep = np.ones(lines.shape, dtype=bool)
    keep[:, :n].reshape(len(lines), blocks, CHORD)[:, :, 1:] &= ~straight[:, :, None]
    if whole:
        rows = np.arange(len(lines))
        keep[rows, lines.argmin(axis=1)] = keep[rows, lines.argmax(axis=1)] = True
    else:  # the extremes of the finite samples, in the lines that have some
        rows = np.flatnonzero(finite.any(axis=1))
        masked = np.where(finite[rows], lines[rows], np.nan)
        keep[rows, np.nanargmin(masked, axis=1)] = keep[rows, np.nanargmax(masked, axis=1)] = True
    return keep


def _series(ax, t: np.ndarray, values: np.ndarray, colours: list[str], labels: list[str | None],
            options: FigureOptions, *, log: bool = False, lw: float = 1.0, alpha: float | None = None) -> None:
    """One line per column of ``values`` (K, M) against ``t``, drawn from the samples that
    show at the figure's resolution (``_kept``); on a log y axis where ``log`` (values > 0).
    In a PNG, unlabelled lines (a large fleet's) are one LineCollection, styled as the
    lines would be: one artist instead of hundreds."""
    if log and values.shape[1]:
        ax.set_yscale("log")
    lines = np.ascontiguousarray(values.T)
    keep = _kept(t, np.log10(lines) if log else lines, ax.figure, options)
    if keep is None:
        for m, line in enumerate(lines):
            ax.plot(t, line, color=colours[m], label=labels[m], lw=lw, alpha=alpha)
    elif len(lines) > 1 and not any(labels):
        ax.add_collection(LineCollection([np.column_stack([t[k], line[k]]) for line, k in zip(lines, keep)],
                                         colors=colours, linewidths=lw, alpha=alpha, capstyle="projecting",
                                         joinstyle="round"))
    else:
        for m, line in enumerate(lines):
            ax.plot(t[keep[m]], line[keep[m]], color=colours[m], label=labels[m], lw=lw, alpha=alpha)


def _finish_map(fig, ax, path: Path, title: str, options: FigureOptions) -> None:
    """Equal axes in metres, legend outside on the right."""
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, lw=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False)
    save(fig, path, options, title=title, ax=ax)


def _legend_outside(ax) -> None:
    """A legend beside the axes, never over the data."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False, borderaxespad=0.0)


def plot_paths(traj: Trajectory, topology: Topology, path: Path, *, snapshots: int = 6, title: str = "",
               options: FigureOptions = FigureOptions()) -> None:
    """Every vessel's path with the formation (hulls and links) at evenly spaced instants,
    each snapshot labelled with its time at the formation's centre (between the paths)."""
    fig, ax = new_figure(figsize=(8, 6))
    colours = vessel_colours(len(traj.names))
    xy = traj.poses[..., :2]
    span = max(np.ptp(xy[..., 0]), np.ptp(xy[..., 1]), 1.0)
    start = xy[0]
    gaps = np.linalg.norm(start[:, None] - start[None], axis=-1) + np.diag(np.full(len(start), np.inf))
    length = min(0.04 * span, 0.6 * float(np.median(gaps.min(axis=1))))  # hulls never hide each other
    many = len(traj.followers) > MANY_FOLLOWERS  # no per-vessel legend, thinner lines
    picks = np.unique(np.linspace(0, len(traj.time) - 1, snapshots).round().astype(int))
    index = {name: i for i, name in enumerate(traj.names)}
    # the links and the hulls of every snapshot: two artists (a large fleet's are a thousand)
    ends = np.array([[index[link.follower], index[link.neighbour]] for link in topology.links], dtype=int)
    links = xy[picks][:, ends.reshape(-1, 2)].reshape(-1, 2, 2)  # (snapshots x links, 2 ends, x y)
    links = links[np.isfinite(links).all(axis=(1, 2))]  # a line to NaN draws nothing
    if len(links):
        ax.add_collection(LineCollection(links, colors="0.55", linewidths=0.3 if many else 0.8, linestyles="--",
                                         capstyle="butt", zorder=1))
    hulls = [(_hull(traj.poses[k, i], length), colours[i]) for k in picks for i in range(len(traj.names))]
    hulls = [(h, c) for h, c in hulls if np.isfinite(h).all()]
    if hulls:
        ax.add_collection(PolyCollection([h for h, _ in hulls], closed=True, facecolors=[c for _, c in hulls],
                                         edgecolors="k", linewidths=0.5, joinstyle="miter", zorder=3))
    for k in picks:
        if not many:
            centre = np.nanmean(xy[k], axis=0)
            ax.annotate(f"{traj.time[k]:.0f} s", tuple(centre), ha="center", va="center", fontsize=7, color="0.25",
                        zorder=4, bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.85})
    for i, name in enumerate(traj.names):
        role = "leader" if name == topology.leader else "follower"
        label = f"{name} ({role})" if not many or name == topology.leader else None
        ax.plot(xy[:, i, 0], xy[:, i, 1], color=colours[i], lw=0.6 if many else 1.3, label=label, zorder=2)
    if many:
        ax.plot([], [], color="0.4", lw=0.6, label=f"{len(traj.followers)} followers")
    title = title or "Paths of the vessels in formation (hulls and links at equal intervals)"
    if many:  # too crowded to label each snapshot
        title += "\nhulls and links at t = " + ", ".join(f"{traj.time[k]:.0f}" for k in picks) + " s"
    _finish_map(fig, ax, path, title, options)


def plot_errors(traj: Trajectory, path: Path, *, title: str = "", options: FigureOptions = FigureOptions()) -> None:
    """Each follower's errors x - x_bar, y - y_bar from its slot (8), and theta - theta_bar
    where the law has a reference heading (the paper's), over time."""
    position = traj.position_errors
    rows = [position[..., 0], position[..., 1]]
    labels = ["$x_i - \\bar{x}_i$ (m)", "$y_i - \\bar{y}_i$ (m)"]
    if traj.errors is not None:
        rows.append(traj.errors[..., 2])
        labels.append("$\\theta_i - \\bar{\\theta}_i$ (rad)")
    fig, axes = new_figure(len(rows), 1, figsize=(8, 2 * len(rows)), sharex=True)
    colours = vessel_colours(len(traj.names))
    many = len(traj.followers) > MANY_FOLLOWERS  # thinner lines and an envelope
    followers = [colours[traj.names.index(name)] for name in traj.followers]
    names = [None if many else name for name in traj.followers]
    for values, label, ax in zip(rows, labels, axes):
        _series(ax, traj.time, values, followers, names, options, lw=0.5 if many else 1.2, alpha=0.5 if many else 1.0)
        if many:  # the envelope: what a reader of a large fleet's figure needs
            worst = np.nanmax(np.abs(values), axis=1)
            _series(ax, traj.time, np.stack([worst, -worst], axis=1), ["k", "k"],
                    [f"max over {len(traj.followers)} followers", None], options, lw=1.0)
        ax.axhline(0.0, color="0.5", lw=0.5)
        ax.set_ylabel(label)
        ax.grid(True, lw=0.3)
    _legend_outside(axes[0])
    axes[-1].set_xlabel("t (s)")
    save(fig, path, options, title=title or "Errors of the followers from their slots", ax=axes[0])


def plot_inputs(traj: Trajectory, m11: np.ndarray, m33: np.ndarray, limits: np.ndarray, path: Path, *,
                title: str = "", options: FigureOptions = FigureOptions()) -> None:
    """Each vessel's held inputs: tau1 and tau2 as commanded (scaled), and the surge force
    m11 tau1 and yaw moment m33 tau2 as applied (clipped to the actuator limits, drawn
    dashed where finite). ``m11``, ``m33``: (N,) nominal inertias; ``limits``: (N, 2)
    limits on |tau1|, |tau2|."""
    fig, axes = new_figure(4, 1, figsize=(8, 8), sharex=True)
    colours = vessel_colours(len(traj.names))
    many = len(traj.names) > MANY_FOLLOWERS + 1
    t, u = traj.time, traj.inputs
    applied = np.clip(u, -limits, limits)
    ones = np.ones(len(traj.names))
    rows = [(u[..., 0], ones, limits[:, 0], "$\\tau_1$ commanded (m/s$^2$)"),
            (u[..., 1], ones, limits[:, 1], "$\\tau_2$ commanded (rad/s$^2$)"),
            (applied[..., 0], m11, limits[:, 0], "surge force applied (N)"),
            (applied[..., 1], m33, limits[:, 1], "yaw moment applied (N m)")]
    names = [None if many else name for name in traj.names]
    for ax, (values, scale, limit, label) in zip(axes, rows):
        _series(ax, t, values * scale, colours, names, options, lw=0.5 if many else 1.0)
        # one dashed line per colour and bound (a type's vessels share them), the last vessel's on top
        bounds: dict[tuple[str, float], None] = {}
        for i in range(len(traj.names)):
            bound = float(scale[i]) * limit[i]
            if np.isfinite(bound):
                bounds.pop((colours[i], bound), None)
                bounds[colours[i], bound] = None
        for colour, bound in bounds:
            ax.axhline(bound, color=colour, lw=0.8, ls="--")
            ax.axhline(-bound, color=colour, lw=0.8, ls="--")
        ax.set_ylabel(label, fontsize=8)
        ax.grid(True, lw=0.3)
    if np.isfinite(limits).any():
        axes[0].plot([], [], color="0.4", ls="--", lw=0.8, label="actuator limit")
    _legend_outside(axes[0])
    axes[-1].set_xlabel("t (s)")
    save(fig, path, options, title=title or "Inputs: commanded and applied", ax=axes[0])


def plot_error_norm(traj: Trajectory, threshold: float, path: Path, *, title: str = "",
                    options: FigureOptions = FigureOptions()) -> None:
    """Each follower's formation error ||p_i - p_bar_i|| on a log scale, with the settle
    threshold."""
    fig, ax = new_figure(figsize=(8, 3.6))
    colours = vessel_colours(len(traj.names))
    many = len(traj.followers) > MANY_FOLLOWERS
    floor = 1e-9  # m: exact zeros are drawn at the floor of the log axis
    followers = [colours[traj.names.index(name)] for name in traj.followers]
    _series(ax, traj.time, np.maximum(traj.formation_error, floor), followers,
            [None if many else name for name in traj.followers], options, log=True,
            lw=0.5 if many else 1.2, alpha=0.5 if many else 1.0)
    if many:
        _series(ax, traj.time, np.maximum(np.nanmax(traj.formation_error, axis=1), floor)[:, None], ["k"],
                [f"max over {len(traj.followers)} followers"], options, log=True, lw=1.0)
    ax.axhline(threshold, color="0.3", ls="--", lw=0.8, label=f"settle threshold {threshold:g} m")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("$\\|p_i - \\bar{p}_i\\|$ (m)")
    ax.grid(True, which="both", lw=0.3)
    _legend_outside(ax)
    save(fig, path, options, title=title or "Formation error of each follower")


def plot_overlay(trajectories: dict[str, Trajectory], path: Path, *, title: str = "",
                 options: FigureOptions = FigureOptions()) -> None:
    """The paths of one scene on several plants: one colour per vessel, one line style per plant."""
    fig, ax = new_figure(figsize=(8, 6))
    styles = ["-", "--", ":", "-."]
    first = next(iter(trajectories.values()))
    colours = vessel_colours(len(first.names))
    for (plant, traj), style in zip(trajectories.items(), styles):
        for i, name in enumerate(traj.names):
            ax.plot(traj.poses[:, i, 0], traj.poses[:, i, 1], ls=style, color=colours[i], lw=1.3,
                    label=f"{name}, {plant}")
    _finish_map(fig, ax, path, title or "Paths on each plant (lines of identical runs coincide)", options)
