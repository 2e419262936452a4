"""A campaign's report, rebuilt from its records: results.csv and the plots."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import matplotlib
import numpy as np

from formation_mj.outputs.output import atomic_write_bytes
from formation_mj.outputs.plots import FigureOptions, new_figure, place_legend, save, vessel_colours

__all__ = ["write_report", "group_table", "axis_label", "FOLLOWER_METRICS"]

SEPARATION_METRICS = ("min_separation_m", "close_approaches", "collisions")  # results.csv columns
SEPARATION_KEYS = ("min_distance_m", "close_approaches", "collisions")  # from summary["separation"]
FOLLOWER_METRICS = ("settle_time_s", "final_position_error_m", "ultimate_bound_m", "peak_abs_tau1", "peak_abs_tau2",
                    "peak_applied_abs_tau1", "peak_applied_abs_tau2", "saturated_s", "rms_error_second_half_m",
                    "p95_error_second_half_m", "p95_error_last_window_m", "max_error_last_window_m",
                    "max_error_after_first_entry_m", "thruster_saturated_s", "thruster_activity_rad_s2")


def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return json.dumps(value)
    return str(value)


def _rows(records: dict[int, dict]) -> tuple[list[str], list[list[str]]]:
    parameters = list(dict.fromkeys(k for r in records.values() for k in r["parameters"]))
    followers = list(dict.fromkeys(f for r in records.values() if r["summary"] for f in r["summary"]["followers"]))
    shapes = list(dict.fromkeys(shape["name"] for r in records.values() if r["summary"]
                                for shape in r["summary"].get("shapes", [])))
    header = ["index", "status", *parameters, "formation_settle_time_s", *SEPARATION_METRICS]
    header += [f"shape.{name}.settled_after_s" for name in shapes]
    header += [f"{f}.{m}" for f in followers for m in FOLLOWER_METRICS] + ["error"]
    rows = []
    for index, r in sorted(records.items()):
        s = r["summary"] or {}
        separation = s.get("separation", {})
        settled = {shape["name"]: shape["settled_after_s"] for shape in s.get("shapes", [])}
        row = [index, r["status"], *(r["parameters"].get(p) for p in parameters), s.get("formation_settle_time_s")]
        row += [separation.get(key) for key in SEPARATION_KEYS] + [settled.get(name) for name in shapes]
        row += [s.get("followers", {}).get(f, {}).get(m) for f in followers for m in FOLLOWER_METRICS]
        rows.append([_cell(x) for x in row + [r.get("error")]])
    return header, rows


def _numeric(records, name):
    values = [r["parameters"].get(name) for r in records.values()]
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


GROUP_COLUMNS = ("runs", "settled", "diverged", "failed", "median_settle_s", "worst_settle_s",
                 "median_final_error_m", "median_ultimate_bound_m", "median_max_error_last_window_m",
                 "within_0.1_m", "median_time_into_0.1_m_s", "median_peak_abs_tau2", "median_saturated_s",
                 "smallest_separation_m", "runs_with_close_approaches", "median_rms_error_m", "median_p95_error_m",
                 "median_thruster_saturated_s", "median_thruster_activity_rad_s2")


def _median(values) -> float | None:
    finite = [v for v in values if v is not None and np.isfinite(v)]
    return float(np.median(finite)) if finite else None


def group_table(records: dict[int, dict], name: str, by: str | None = None) -> list[dict]:
    """One row per value of the parameter ``name`` (e.g. a grid over ``controller.law``),
    and of ``by`` too where given (e.g. the report's x): how many runs settle, diverge or
    fail, how many enter and stay within 0.1 m (and when: the median), and medians over
    runs of the worst follower's final error, ultimate bound, largest error over the
    ultimate window (``ultimate_window_s``), peak
    |tau2|, time saturated, RMS and 95th percentile of its error over the second half of the
    run, and (crafts) its busiest thruster's saturated time and activity (``GROUP_COLUMNS``)."""
    def key(r):
        return (_cell(r["parameters"].get(name)), _cell(r["parameters"].get(by)) if by else None)

    rows = []
    for value, level in dict.fromkeys(key(r) for r in records.values()):
        group = [r for r in records.values() if key(r) == (value, level)]
        ok = [r["summary"] for r in group if r["summary"]]

        def worst(metric, summaries=ok):
            out = []
            for s in summaries:
                values = [f.get(metric) for f in s["followers"].values()]
                out.append(None if any(v is None for v in values) else max(values))
            return out

        settles = [s["formation_settle_time_s"] for s in ok if s["formation_settle_time_s"] is not None]
        inside = [entry for s in ok if (entry := s.get("formation_ball_entry_times_s", {}).get("0.1")) is not None]
        rows.append({name: value, **({by: level} if by else {}), "runs": len(group), "settled": len(settles),
                     "diverged": sum(r["status"] == "diverged" for r in group),
                     "failed": sum(r["status"] == "error" for r in group),
                     "median_settle_s": _median(settles), "worst_settle_s": max(settles) if settles else None,
                     "median_final_error_m": _median(worst("final_position_error_m")),
                     "median_ultimate_bound_m": _median(worst("ultimate_bound_m")),
                     "median_max_error_last_window_m": _median(worst("max_error_last_window_m")),
                     "within_0.1_m": len(inside), "median_time_into_0.1_m_s": _median(inside),
                     "median_peak_abs_tau2": _median(worst("peak_abs_tau2")),
                     "median_saturated_s": _median(worst("saturated_s")),
                     "smallest_separation_m": min((s["separation"]["min_distance_m"] for s in ok
                                                   if s.get("separation", {}).get("min_distance_m") is not None),
                                                  default=None),
                     "runs_with_close_approaches": sum(bool(s.get("separation", {}).get("close_approaches"))
                                                       for s in ok),
                     "median_rms_error_m": _median(worst("rms_error_second_half_m")),
                     "median_p95_error_m": _median(worst("p95_error_second_half_m")),
                     "median_thruster_saturated_s": _median(worst("thruster_saturated_s")),
                     "median_thruster_activity_rad_s2": _median(worst("thruster_activity_rad_s2"))})
    return rows


def _markdown(rows: list[dict]) -> str:
    def fmt(v):
        return "" if v is None else f"{v:.3g}" if isinstance(v, float) else str(v)
    header = list(rows[0])
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(fmt(row[k]) for k in header) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def _categorical(records) -> list[str]:
    """Parameters whose values are strings (a grid over laws, yaw laws, plants...)."""
    names = dict.fromkeys(k for r in records.values() for k in r["parameters"])
    return [n for n in names if all(isinstance(r["parameters"].get(n), str) for r in records.values())]


def axis_label(name: str, keys: tuple[str, ...] = ()) -> str:
    """An axis label with a unit: the parameter's name and the unit its scene key ends in
    (``_s``, ``_m``, ``_m_s``, ``_deg``, ...), ``steps`` or ``probability`` where the key says so."""
    for key in keys:
        last = key.split(".")[-1]
        for suffix, unit in UNITS:
            if last.endswith(suffix):
                return f"{name} ({unit})"
    return name


UNITS = (("_m_s", "m/s"), ("_rad_s", "rad/s"), ("_deg_s", "deg/s"), ("_m", "m"), ("_s", "s"), ("_deg", "deg"),
         ("_n", "N"), ("_nm", "N m"), ("_steps", "control periods"), ("_probability", "probability"),
         ("plant_scale.m11", "x nominal"), ("plant_scale.m22", "x nominal"), ("plant_scale.m33", "x nominal"),
         ("plant_scale.d11", "x nominal"), ("plant_scale.d22", "x nominal"), ("plant_scale.d33", "x nominal"),
         ("bound", "m/s^2 or rad/s^2"))


REPORT_FIGURES = ("ultimate_bound", "peak_inputs", "settle_times", "initial_conditions")


def report_files(out: Path) -> list[Path]:
    """The files of a campaign report in ``out`` (results.csv, the by_* tables, the figures
    in any format)."""
    from formation_mj.outputs.plots import FORMATS

    found = [out / "results.csv"] + sorted(out.glob("by_*.csv")) + sorted(out.glob("by_*.md"))
    found += [out / f"{stem}.{ext}" for stem in REPORT_FIGURES for ext in FORMATS]
    return [p for p in found if p.is_file()]


def write_report(records: dict[int, dict], out: Path, *, x: str | None = None, x_label: str | None = None,
                 figures: FigureOptions = FigureOptions()) -> list[Path]:
    """Write results.csv, a table by each categorical parameter (``by_<name>.csv`` and
    ``.md``) and the figures into ``out``; returns the files written.

    ``x_label``: the x axis' label with its unit (default: the parameter's name)."""
    header, rows = _rows(records)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    atomic_write_bytes(out / "results.csv", buffer.getvalue().encode())
    written = [out / "results.csv"]
    for name in _categorical(records):
        table = group_table(records, name, x if x and x != name and _numeric(records, x) else None)
        buffer = io.StringIO()
        table_writer = csv.DictWriter(buffer, fieldnames=list(table[0]), lineterminator="\n")
        table_writer.writeheader()
        table_writer.writerows({k: _cell(v) for k, v in row.items()} for row in table)
        stem = "by_" + "".join(c if c.isalnum() or c in "-_" else "_" for c in name)
        atomic_write_bytes(out / f"{stem}.csv", buffer.getvalue().encode())
        atomic_write_bytes(out / f"{stem}.md", _markdown(table).encode())
        written += [out / f"{stem}.csv", out / f"{stem}.md"]
    ok = {i: r for i, r in records.items() if r["summary"]}
    if not ok:
        return _as_a_set(out, written)
    followers = list(next(iter(ok.values()))["summary"]["followers"])
    params = list(next(iter(records.values()))["parameters"])
    x = x or next((p for p in params if _numeric(records, p) and p != "replicate"), None)
    groups = [g for g in _categorical(ok) if g != x][:1]  # one line per law (or other category) where there is one
    if x is not None and _numeric(ok, x):
        for metric, label, stem in (("ultimate_bound_m", "ultimate bound of |p - p_bar| (m)", "ultimate_bound"),
                                    ("peak_abs_tau2", "peak |$\\tau_2$| (rad/s$^2$)", "peak_inputs")):
            with figures.style():
                fig, ax = new_figure(figsize=figures.size(0.56))
                series = _series(ok, followers, groups[0] if groups else None)
                _distributions(ax, series, x, metric, followers, figures)
                ax.set_xlabel(x_label or x)
                ax.set_ylabel(label + "\nof the worst follower")
                ax.grid(True, axis="y", lw=0.3)
                place_legend(fig, ax, figures)
                path = figures.path(out, stem)
                by = f" by {groups[0]}" if groups else ""
                save(fig, path, figures, title=f"{label.split(' (')[0]} against {x}{by} ({len(ok)} runs)")
            written.append(path)
    with figures.style():
        fig, ax = new_figure(figsize=figures.size(0.56))
        settle = [r["summary"]["formation_settle_time_s"] for r in ok.values()]
        finite = [s for s in settle if s is not None]
        if finite:
            ax.hist(finite, bins=min(30, max(5, len(finite) // 5)), color="0.35", alpha=0.85)
        ax.set_xlabel(f"formation settle time (s)\n{len(finite)} of {len(records)} runs settle, "
                      f"{sum(s is None for s in settle)} never settle, {len(records) - len(ok)} failed")
        ax.set_ylabel("runs")
        ax.grid(True, lw=0.3)
        path = figures.path(out, "settle_times")
        save(fig, path, figures, title=f"settle times: {len(finite)} of {len(records)} runs settle "
             f"({len(records) - len(ok)} failed, {sum(s is None for s in settle)} never settle)")
    written.append(path)
    positions = [p for p in params if isinstance(next(iter(records.values()))["parameters"][p], list)]
    if positions:
        with figures.style():
            fig, ax = new_figure(figsize=figures.size(0.86))
            for p, marker in zip(positions, "os^D"):
                for converged in (True, False):
                    found = [r["parameters"][p] for r in records.values()
                             if (r["summary"] is not None and r["summary"]["formation_settle_time_s"] is not None)
                             == converged]
                    if found:
                        pts = np.array(found)
                        ax.scatter(pts[:, 0], pts[:, 1], marker=marker, s=18,
                                   facecolors="none" if converged else "tab:red",
                                   edgecolors="tab:green" if converged else "tab:red",
                                   label=f"{p}: {'settles' if converged else 'does not settle'} ({len(pts)})")
            ax.set_aspect("equal")
            ax.set_xlabel("x (m)")
            ax.set_ylabel("y (m)")
            ax.grid(True, lw=0.3)
            place_legend(fig, ax, figures)
            path = figures.path(out, "initial_conditions")
            save(fig, path, figures, title="sampled initial positions: does the formation settle (0.05 m) by the end?")
        written.append(path)
    return _as_a_set(out, written)


def _as_a_set(out: Path, written: list[Path]) -> list[Path]:
    """Remove the report files of ``out`` not in ``written``: nothing of an earlier report stays."""
    for stale in set(report_files(out)) - set(written):
        stale.unlink(missing_ok=True)
    return written


MAX_BOX_LEVELS = 12  # more distinct x values than this (a sampled parameter): points only, no boxes


def _distributions(ax, series: dict[str, list[dict]], x: str, metric: str, followers, figures: FigureOptions) -> None:
    """At each value of ``x``, one box (quartiles, whiskers to the extremes) per group of
    runs with every run drawn as a point over it, and above it the count of the group's runs
    there that settle: distributions, not a line through random samples. Where ``x`` takes
    more than MAX_BOX_LEVELS values (a sampled, continuous parameter), every run is a point
    on a plain numeric axis."""
    levels = np.unique(np.concatenate([[r["parameters"][x] for r in members] for members in series.values()]).astype(float))
    if len(levels) > MAX_BOX_LEVELS:
        _points(ax, series, x, metric, followers, figures)
        return
    spacing = float(np.min(np.diff(levels))) if len(levels) > 1 else 1.0
    count = len(series)
    width = 0.7 * spacing / count
    colours = vessel_colours(count + 1)[1:] if count > 1 else ["0.35"]
    rng = np.random.default_rng(0)  # the points' sideways jitter only: the same figure every time
    size = float(matplotlib.rcParams["legend.fontsize"])
    shown_values = []
    for g, ((name, members), colour) in enumerate(zip(series.items(), colours)):
        xs = np.array([r["parameters"][x] for r in members], float)
        worst = _worst(members, metric, followers)
        shown_values.append(worst)
        settled = np.array([r["summary"]["formation_settle_time_s"] is not None for r in members])
        centres = levels + (g - (count - 1) / 2) * width
        data = [worst[(xs == v) & np.isfinite(worst)] for v in levels]
        shown = [k for k, d in enumerate(data) if d.size]
        if shown:
            ax.boxplot([data[k] for k in shown], positions=centres[shown], widths=0.8 * width, whis=(0, 100),
                       showfliers=False, manage_ticks=False, patch_artist=True,
                       boxprops={"facecolor": matplotlib.colors.to_rgba(colour, 0.25), "edgecolor": colour},
                       medianprops={"color": colour, "lw": 1.4}, whiskerprops={"color": colour},
                       capprops={"color": colour})
        for k, v in enumerate(levels):
            here = xs == v
            jitter = rng.uniform(-0.3, 0.3, here.sum()) * width
            ax.scatter(centres[k] + jitter, worst[here], s=6 if figures.narrow else 9, color=colour, alpha=0.6, lw=0,
                       zorder=3)
            ax.annotate(f"{settled[here].sum()}/{here.sum()}", (centres[k], 1.0), xycoords=("data", "axes fraction"),
                        xytext=(0, 2 + (count - 1 - g) * (size + 1.5)), textcoords="offset points", ha="center",
                        va="bottom", color=colour, fontsize=size)  # one row of counts per group
        ax.plot([], [], "s", color=colour, alpha=0.5, label=(f"{name}: " if count > 1 else "") + "runs, box of quartiles")
    ax.plot([], [], " ", label="n/m above: runs that settle")
    _log_if_wide(ax, np.concatenate(shown_values))
    ax.set_xticks(levels)
    ax.set_xlim(levels[0] - 0.5 * spacing, levels[-1] + 0.5 * spacing)


def _worst(members: list[dict], metric: str, followers) -> np.ndarray:
    """Each run's largest ``metric`` over the followers (NaN where one has none)."""
    return np.array([max((r["summary"]["followers"][f][metric] or np.nan) for f in followers) for r in members], float)


def _points(ax, series: dict[str, list[dict]], x: str, metric: str, followers, figures: FigureOptions) -> None:
    """Every run as a point against a continuous ``x``; settled runs filled, others hollow."""
    count = len(series)
    colours = vessel_colours(count + 1)[1:] if count > 1 else ["0.35"]
    shown_values = []
    for (name, members), colour in zip(series.items(), colours):
        xs = np.array([r["parameters"][x] for r in members], float)
        worst = _worst(members, metric, followers)
        shown_values.append(worst)
        settled = np.array([r["summary"]["formation_settle_time_s"] is not None for r in members])
        size = 6 if figures.narrow else 9
        ax.scatter(xs[settled], worst[settled], s=size, color=colour, alpha=0.7, lw=0, zorder=3)
        ax.scatter(xs[~settled], worst[~settled], s=size, facecolors="none", edgecolors=colour, lw=0.6, zorder=3)
        ax.plot([], [], "o", color=colour, label=(f"{name}: " if count > 1 else "") + f"runs ({settled.sum()} of "
                f"{len(members)} settle)")
    ax.plot([], [], "o", mfc="none", mec="0.35", label="hollow: does not settle")
    _log_if_wide(ax, np.concatenate(shown_values))


def _log_if_wide(ax, values: np.ndarray) -> None:
    """A log y axis where the positive values span more than two decades (a linear one
    would squash all but the largest)."""
    positive = values[np.isfinite(values) & (values > 0)]
    if positive.size and positive.size == np.isfinite(values).sum() and positive.max() > 100 * positive.min():
        ax.set_yscale("log")


def _series(records: dict[int, dict], followers, group: str | None) -> dict[str, list[dict]]:
    """Runs split by the categorical parameter ``group`` (all together if None)."""
    if group is None:
        return {"all": list(records.values())}
    out: dict[str, list[dict]] = {}
    for r in records.values():
        out.setdefault(str(r["parameters"][group]), []).append(r)
    return out

