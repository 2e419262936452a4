"""Figures of a run: the paper's Fig. 2 (paths) and Fig. 3 (errors), the inputs against
their limits, and the formation-error norm; in PNG, PDF or SVG."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from formation_mj.control.topology import Topology  # noqa: E402
from formation_mj.outputs.metrics import MANY_FOLLOWERS  # noqa: E402
from formation_mj.simulation import Trajectory  # noqa: E402

__all__ = ["FigureOptions", "FORMATS", "plot_paths", "plot_errors", "plot_inputs", "plot_error_norm", "plot_overlay",
           "vessel_colours", "save"]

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


def save(fig, path: Path, options: "FigureOptions", *, title: str = "", ax=None) -> None:
    """Title (unless switched off), lay out, and write without a timestamp (reproducible files)."""
    if options.titles and title:
        (ax or fig.axes[0]).set_title(title, fontsize=10)
    fig.tight_layout()
    metadata = {"Software": None} if options.format == "png" else {"Creator": None} if options.format == "svg" else \
        {"Creator": None, "Producer": None, "CreationDate": None}
    fig.savefig(path, dpi=options.dpi, metadata=metadata)
    plt.close(fig)

HULL = np.array([[0.5, 0.0], [0.2, 0.18], [-0.5, 0.18], [-0.5, -0.18], [0.2, -0.18]])  # unit-length outline


def vessel_colours(n: int) -> list[str]:
    """One colour per vessel, leader first (matplotlib's tab10 cycle)."""
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    return [cycle[i % len(cycle)] for i in range(n)]


def _hull(pose: np.ndarray, length: float) -> np.ndarray:
    c, s = np.cos(pose[2]), np.sin(pose[2])
    pts = HULL * length
    return np.stack([pose[0] + c * pts[:, 0] - s * pts[:, 1], pose[1] + s * pts[:, 0] + c * pts[:, 1]], axis=1)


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
    fig, ax = plt.subplots(figsize=(8, 6))
    colours = vessel_colours(len(traj.names))
    xy = traj.poses[..., :2]
    span = max(np.ptp(xy[..., 0]), np.ptp(xy[..., 1]), 1.0)
    start = xy[0]
    gaps = np.linalg.norm(start[:, None] - start[None], axis=-1) + np.diag(np.full(len(start), np.inf))
    length = min(0.04 * span, 0.6 * float(np.median(gaps.min(axis=1))))  # hulls never hide each other
    many = len(traj.followers) > MANY_FOLLOWERS  # no per-vessel legend, thinner lines
    picks = np.unique(np.linspace(0, len(traj.time) - 1, snapshots).round().astype(int))
    index = {name: i for i, name in enumerate(traj.names)}
    for k in picks:
        for link in topology.links:
            a, b = xy[k, index[link.follower]], xy[k, index[link.neighbour]]
            ax.plot([a[0], b[0]], [a[1], b[1]], color="0.55", lw=0.3 if many else 0.8, ls="--", zorder=1)
        for i in range(len(traj.names)):
            ax.add_patch(Polygon(_hull(traj.poses[k, i], length), closed=True, fc=colours[i], ec="k", lw=0.5, zorder=3))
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
    rows = [traj.position_errors[..., 0], traj.position_errors[..., 1]]
    labels = ["$x_i - \\bar{x}_i$ (m)", "$y_i - \\bar{y}_i$ (m)"]
    if traj.errors is not None:
        rows.append(traj.errors[..., 2])
        labels.append("$\\theta_i - \\bar{\\theta}_i$ (rad)")
    fig, axes = plt.subplots(len(rows), 1, figsize=(8, 2 * len(rows)), sharex=True)
    colours = vessel_colours(len(traj.names))
    many = len(traj.followers) > MANY_FOLLOWERS  # thinner lines and an envelope
    for values, label, ax in zip(rows, labels, axes):
        for i, name in enumerate(traj.followers):
            ax.plot(traj.time, values[:, i], color=colours[traj.names.index(name)],
                    lw=0.5 if many else 1.2, alpha=0.5 if many else 1.0, label=None if many else name)
        if many:  # the envelope: what a reader of a large fleet's figure needs
            worst = np.nanmax(np.abs(values), axis=1)
            ax.plot(traj.time, worst, color="k", lw=1.0, label=f"max over {len(traj.followers)} followers")
            ax.plot(traj.time, -worst, color="k", lw=1.0)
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
    fig, axes = plt.subplots(4, 1, figsize=(8, 8), sharex=True)
    colours = vessel_colours(len(traj.names))
    many = len(traj.names) > MANY_FOLLOWERS + 1
    t, u = traj.time, traj.inputs
    applied = np.clip(u, -limits, limits)
    ones = np.ones(len(traj.names))
    rows = [(u[..., 0], ones, limits[:, 0], "$\\tau_1$ commanded (m/s$^2$)"),
            (u[..., 1], ones, limits[:, 1], "$\\tau_2$ commanded (rad/s$^2$)"),
            (applied[..., 0], m11, limits[:, 0], "surge force applied (N)"),
            (applied[..., 1], m33, limits[:, 1], "yaw moment applied (N m)")]
    for ax, (values, scale, limit, label) in zip(axes, rows):
        for i, name in enumerate(traj.names):
            k = float(scale[i])
            ax.plot(t, k * values[:, i], color=colours[i], lw=0.5 if many else 1.0, label=None if many else name)
            bound = k * limit[i]
            if np.isfinite(bound):
                ax.axhline(bound, color=colours[i], lw=0.8, ls="--")
                ax.axhline(-bound, color=colours[i], lw=0.8, ls="--")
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
    fig, ax = plt.subplots(figsize=(8, 3.6))
    colours = vessel_colours(len(traj.names))
    many = len(traj.followers) > MANY_FOLLOWERS
    floor = 1e-9  # m: exact zeros are drawn at the floor of the log axis
    for i, name in enumerate(traj.followers):
        ax.semilogy(traj.time, np.maximum(traj.formation_error[:, i], floor), color=colours[traj.names.index(name)],
                    lw=0.5 if many else 1.2, alpha=0.5 if many else 1.0, label=None if many else name)
    if many:
        ax.semilogy(traj.time, np.maximum(np.nanmax(traj.formation_error, axis=1), floor), color="k", lw=1.0,
                    label=f"max over {len(traj.followers)} followers")
    ax.axhline(threshold, color="0.3", ls="--", lw=0.8, label=f"settle threshold {threshold:g} m")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("$\\|p_i - \\bar{p}_i\\|$ (m)")
    ax.grid(True, which="both", lw=0.3)
    _legend_outside(ax)
    save(fig, path, options, title=title or "Formation error of each follower")


def plot_overlay(trajectories: dict[str, Trajectory], path: Path, *, title: str = "",
                 options: FigureOptions = FigureOptions()) -> None:
    """The paths of one scene on several plants: one colour per vessel, one line style per plant."""
    fig, ax = plt.subplots(figsize=(8, 6))
    styles = ["-", "--", ":", "-."]
    first = next(iter(trajectories.values()))
    colours = vessel_colours(len(first.names))
    for (plant, traj), style in zip(trajectories.items(), styles):
        for i, name in enumerate(traj.names):
            ax.plot(traj.poses[:, i, 0], traj.poses[:, i, 1], ls=style, color=colours[i], lw=1.3,
                    label=f"{name}, {plant}")
    _finish_map(fig, ax, path, title or "Paths on each plant (lines of identical runs coincide)", options)
