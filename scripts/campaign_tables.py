"""The tables of docs/findings.md from a campaign's results.csv.

    python scripts/campaign_tables.py RESULTS_CSV --rows AXIS [--columns AXIS] [--metric NAME]

Without ``--columns``: one row per value of AXIS, each follower's METRIC (default
``ultimate_bound_m``) as mean [min, max] over the runs there, and how many runs settled
(a formation settle time). With ``--columns``: a grid of AXIS x COLUMNS whose cells are the
mean over the runs there (the replicates) of the largest METRIC over the followers, "—"
where a run diverged or failed.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path


def _number(text: str) -> float | None:
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


def _key(text: str):
    value = _number(text)
    return (0, value, "") if value is not None else (1, 0.0, text)


def followers(header: list[str], metric: str) -> list[str]:
    """The follower names with a ``NAME.METRIC`` column, in column order."""
    return [c[: -len(metric) - 1] for c in header if c.endswith("." + metric)]


def by_axis(rows: list[dict], axis: str, metric: str, names: list[str]) -> str:
    out = [f"| {axis} | " + " | ".join(f"{n} {metric}, mean [min, max]" for n in names) + " | runs settled |",
           "|---" * (len(names) + 2) + "|"]
    for value in sorted({r[axis] for r in rows}, key=_key):
        group = [r for r in rows if r[axis] == value]
        cells = []
        for name in names:
            x = [v for r in group if (v := _number(r[f"{name}.{metric}"])) is not None]
            cells.append(f"{sum(x) / len(x):.3f} [{min(x):.3f}, {max(x):.3f}]" if x else "—")
        settled = sum(_number(r["formation_settle_time_s"]) is not None for r in group)
        out.append(f"| {value} | " + " | ".join(cells) + f" | {settled}/{len(group)} |")
    return "\n".join(out)


def grid(rows: list[dict], axis: str, columns: str, metric: str, names: list[str]) -> str:
    values = sorted({r[columns] for r in rows}, key=_key)
    out = [f"| {axis} \\ {columns} | " + " | ".join(values) + " |", "|---" * (len(values) + 1) + "|"]
    for value in sorted({r[axis] for r in rows}, key=_key):
        cells = []
        for column in values:
            group = [r for r in rows if r[axis] == value and r[columns] == column]
            worst = [max((_number(r[f"{n}.{metric}"]) for n in names), key=lambda v: -1 if v is None else v)
                     for r in group if r["status"] == "ok"]
            ok = group and len(worst) == len(group) and None not in worst
            cells.append(f"{sum(worst) / len(worst):.3f}" if ok else "—")
        out.append(f"| {value} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path)
    parser.add_argument("--rows", required=True, help="the campaign axis of the rows")
    parser.add_argument("--columns", default=None, help="a second axis: a grid of the worst follower's mean")
    parser.add_argument("--metric", default="ultimate_bound_m", help="a follower column of results.csv")
    args = parser.parse_args(argv)
    try:
        with open(args.results, newline="") as f:
            reader = csv.DictReader(f)
            header, rows = list(reader.fieldnames or []), list(reader)
    except OSError as exc:
        print(f"campaign_tables: {args.results}: cannot read ({exc.strerror})", file=sys.stderr)
        return 2
    names = followers(header, args.metric)
    for axis in filter(None, (args.rows, args.columns)):
        if axis not in header:
            print(f"campaign_tables: {args.results}: no column {axis!r}", file=sys.stderr)
            return 2
    if not names:
        print(f"campaign_tables: {args.results}: no follower column ends in {args.metric!r}", file=sys.stderr)
        return 2
    print(grid(rows, args.rows, args.columns, args.metric, names) if args.columns
          else by_axis(rows, args.rows, args.metric, names))
    return 0


if __name__ == "__main__":
    sys.exit(main())
