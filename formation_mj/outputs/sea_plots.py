"""The figure of a run's sea and wind: the elevation spectrum against its target, the elevation
at each hull, and the environmental loads on the leader by kind."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy.signal import welch

from formation_mj.config.scene import Scene
from formation_mj.outputs.plots import FigureOptions, new_figure, save
from formation_mj.simulation import Trajectory

__all__ = ["plot_environment"]

KIND_COLOURS = {"waves": "tab:blue", "drift": "tab:orange", "wind": "tab:green"}


def plot_environment(traj: Trajectory, scene: Scene, path: Path, *, title: str = "",
                     options: FigureOptions = FigureOptions()) -> None:
    """Three panels: (a) the target spectrum S(omega), the drawn components' a^2 / (2 d omega)
    and Welch's estimate from the elevation at a fixed point over the run; (b) the elevation
    at every hull; (c) the leader's sway force (solid) and surge force (dashed) by kind."""
    fig, (spectrum_ax, elevation_ax, load_ax) = new_figure(3, 1, figsize=(6.5, 7.0))
    t = traj.time
    if scene.sea is not None:
        components = scene.sea.draw(scene.simulation.seed)
        grid = np.linspace(*scene.sea.spectrum.energy_band(0.0005, 0.999), 400)
        spectrum_ax.plot(grid, scene.sea.spectrum.density(grid), color="k", lw=1.2, label="target S($\\omega$)")
        spectrum_ax.plot(components.frequency, components.amplitude**2 / (2 * components.bin_width), ".",
                         color="tab:blue", ms=3, label=f"{len(components.amplitude)} components")
        dt = min(2 * math.pi / grid[-1] / 4, float(t[1] - t[0]) if len(t) > 1 else 0.1)
        fixed = components.elevation_series(np.arange(0.0, max(float(t[-1]), 60 * 2 * math.pi / grid[0]), dt),
                                            (0.0, 0.0))
        f, p = welch(fixed, fs=1 / dt, nperseg=min(len(fixed), 2048))
        spectrum_ax.plot(2 * math.pi * f, p / (2 * math.pi), color="tab:red", lw=0.9, alpha=0.8,
                         label="Welch, record at a fixed point")
        spectrum_ax.set_xlim(grid[0], grid[-1])
        spectrum_ax.set_xlabel("$\\omega$ (rad/s)")
        spectrum_ax.set_ylabel("S (m$^2$ s/rad)")
        spectrum_ax.legend(fontsize=7, frameon=False)
        hs, tp = 4 * math.sqrt(components.variance), 2 * math.pi / scene.sea.spectrum.peak_frequency
        spectrum_ax.text(0.99, 0.6, f"Hs {hs:.3g} m, Tp {tp:.3g} s", transform=spectrum_ax.transAxes, ha="right",
                         fontsize=8)
    else:
        spectrum_ax.text(0.5, 0.5, "no sea", transform=spectrum_ax.transAxes, ha="center")
        spectrum_ax.set_axis_off()
    elevation = traj.extras.get("wave_elevation")
    if elevation is not None:
        elevation_ax.plot(t, elevation, lw=0.6, color="tab:blue", alpha=0.35)
        elevation_ax.plot(t, elevation[:, 0], lw=0.9, color="k", label=f"{traj.names[0]} (leader)")
        elevation_ax.legend(fontsize=7, frameon=False, loc="upper right")
    elevation_ax.set_ylabel("$\\zeta$ at the hulls (m)")
    elevation_ax.set_xlabel("t (s)")
    for kind, colour in KIND_COLOURS.items():
        force = traj.extras.get(f"{kind}_force")
        if force is None or not np.any(force[:, 0]):
            continue
        load_ax.plot(t, force[:, 0, 1], color=colour, lw=0.8, label=f"{kind}: sway")
        load_ax.plot(t, force[:, 0, 0], color=colour, lw=0.8, ls="--", label=f"{kind}: surge")
    load_ax.set_ylabel(f"force on {traj.names[0]} (N)")
    load_ax.set_xlabel("t (s)")
    if load_ax.lines:
        load_ax.legend(fontsize=7, frameon=False, ncol=3, loc="upper right")
    save(fig, path, options, title=title)
