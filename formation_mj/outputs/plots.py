"""The paper's figures from a trajectory: Fig. 2 (paths) and Fig. 3 (configuration errors)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from formation_mj.control.topology import Topology  # noqa: E402
from formation_mj.outputs.metrics import MANY_FOLLOWERS  # noqa: E402
from formation_mj.simulation import Trajectory  # noqa: E402

__all__ = ["plot_paths", "plot_errors", "plot_overlay", "vessel_colours"]

HULL = np.array([[0.5, 0.0], [0.2, 0.18], [-0.5, 0.18], [-0.5, -0.18], [0.2, -0.18]])  # unit-length outline


def vessel_colours(n: int) -> list[str]:
    """One colour per vessel, leader first (matplotlib's tab10 cycle)."""
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    return [cycle[i % len(cycle)] for i in range(n)]


def _hull(pose: np.ndarray, length: float) -> np.ndarray:
    c, s = np.cos(pose[2]), np.sin(pose[2])
    pts = HULL * length
    return np.stack([pose[0] + c * pts[:, 0] - s * pts[:, 1], pose[1] + s * pts[:, 0] + c * pts[:, 1]], axis=1)


def _finish_map(fig, ax, path: Path, title: str) -> None:
    """Equal axes in metres, legend outside on the right, saved without a timestamp."""
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, lw=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)


def plot_paths(traj: Trajectory, topology: Topology, path: Path, *, snapshots: int = 6, title: str = "") -> None:
    """Every vessel's path with the formation (hulls and links) at evenly spaced instants."""
    fig, ax = plt.subplots(figsize=(8, 6), dpi=150)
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
            ax.annotate(f"t = {traj.time[k]:.0f} s", tuple(xy[k, index[topology.leader]]),
                        textcoords="offset points", xytext=(0, 8), ha="center", fontsize=7, color="0.3")
    for i, name in enumerate(traj.names):
        role = "leader" if name == topology.leader else "follower"
        label = f"{name} ({role})" if not many or name == topology.leader else None
        ax.plot(xy[:, i, 0], xy[:, i, 1], color=colours[i], lw=0.6 if many else 1.3, label=label, zorder=2)
    if many:
        ax.plot([], [], color="0.4", lw=0.6, label=f"{len(traj.followers)} followers")
    title = title or "Paths of the vessels in formation (hulls and links at equal intervals)"
    if many:  # too crowded to label each snapshot
        title += "\nhulls and links at t = " + ", ".join(f"{traj.time[k]:.0f}" for k in picks) + " s"
    _finish_map(fig, ax, path, title)


def plot_errors(traj: Trajectory, path: Path, *, title: str = "") -> None:
    """Each follower's errors x - x_bar, y - y_bar from its slot (8), and theta - theta_bar
    where the law has a reference heading (the paper's), over time."""
    rows = [traj.position_errors[..., 0], traj.position_errors[..., 1]]
    labels = ["$x_i - \\bar{x}_i$ (m)", "$y_i - \\bar{y}_i$ (m)"]
    if traj.errors is not None:
        rows.append(traj.errors[..., 2])
        labels.append("$\\theta_i - \\bar{\\theta}_i$ (rad)")
    fig, axes = plt.subplots(len(rows), 1, figsize=(7, 2 * len(rows)), dpi=150, sharex=True)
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
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("t (s)")
    axes[0].set_title(title or "Errors of the followers from their slots", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)


def plot_overlay(trajectories: dict[str, Trajectory], path: Path, *, title: str = "") -> None:
    """The paths of one scene on several plants: one colour per vessel, one line style per plant."""
    fig, ax = plt.subplots(figsize=(8, 6), dpi=150)
    styles = ["-", "--", ":", "-."]
    first = next(iter(trajectories.values()))
    colours = vessel_colours(len(first.names))
    for (plant, traj), style in zip(trajectories.items(), styles):
        for i, name in enumerate(traj.names):
            ax.plot(traj.poses[:, i, 0], traj.poses[:, i, 1], ls=style, color=colours[i], lw=1.3,
                    label=f"{name}, {plant}")
    _finish_map(fig, ax, path, title or "Paths on each plant (lines of identical runs coincide)")
