"""The low-speed regime measured (issue 19 item 2; docs/yaw-law.md, "Low speed").

    python scripts/low_speed_benchmark.py [--starts N] [--workers W] [--laws ...] [--json FILE]

The paper scene with its leader on a straight line at each speed of SPEEDS (0: at rest
throughout), and a leader that stops and starts (0.3 m/s for 30 s, at rest for 30 s, and
again; it ends at rest); the followers from the first N random starts of
``scenes/campaigns/random_initial_conditions.toml`` (poses uniform in [-6, 6]^2 m, headings
uniform), mujoco plant, 5 ms step, 120 s, no actuator limits. For every yaw law of the
paper's controller (default reference: the "bounded" low-speed treatment) and both
baselines, with their defaults: how many settle (within 0.05 m from then on to 120 s),
the ultimate error (the worst follower's largest error over the last 20 s), the peak
commanded inputs, and the runs that stopped (diverged, or the literal reference's
vx_bar = 0).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CAMPAIGN = ROOT / "scenes" / "campaigns" / "random_initial_conditions.toml"
HORIZON = 120.0  # s
SPEEDS = (0.0, 0.01, 0.02, 0.05, 0.1, 0.3, 1.0)  # m/s
STOP_START = "stop-start"
LAWS = {
    "backstepping": {"controller.yaw_law": "backstepping"},
    "literal": {"controller.yaw_law": "literal"},
    "bounded": {"controller.yaw_law": "bounded"},
    "cascade": {"controller.law": "cascade"},
    "los": {"controller.law": "los"},
}


def leader(case: float | str) -> list[dict]:
    """The leader's segments of one case: a straight line at ``case`` m/s, or stop-start."""
    if case == STOP_START:
        moving = {"duration_s": 30.0, "surge_speed_m_s": 0.3, "yaw_rate_deg_s": 0.0}
        resting = {"duration_s": 30.0, "surge_speed_m_s": 0.0, "yaw_rate_deg_s": 0.0}
        return [moving, resting, moving, resting]
    return [{"duration_s": HORIZON, "surge_speed_m_s": float(case), "yaw_rate_deg_s": 0.0}]


def trial(job: tuple[float | str, str, int]) -> dict:
    """One law on one start in one case."""
    from formation_mj import simulation
    from formation_mj.campaigns.campaign import load_campaign
    from formation_mj.outputs import metrics

    case, law, index = job
    campaign = load_campaign(CAMPAIGN)
    fixed = {**campaign.fixed, **LAWS[law], "simulation.duration_s": HORIZON, "leader.segments": leader(case)}
    campaign = dataclasses.replace(campaign, fixed=fixed)
    summary = metrics.summarize(simulation.run(campaign.scene(campaign.run(index)), campaign.plant))
    followers = summary["followers"].values()
    ultimate = [f["max_error_last_window_m"] for f in followers]
    peak = lambda key: max((f[key] for f in followers if f[key] is not None), default=math.nan)  # noqa: E731
    return {"case": case, "law": law, "start": index, "diverged": summary["diverged"],
            "settle": None if summary["diverged"] else summary["formation_settle_time_s"],
            "ultimate": math.nan if summary["diverged"] or None in ultimate else max(ultimate),
            "tau1": peak("peak_abs_tau1"), "tau2": peak("peak_abs_tau2")}


def _median_worst(values: list[float], digits: str = ".2g") -> str:
    x = np.array(values, dtype=float)
    x = x[np.isfinite(x)]
    return f"{np.median(x):{digits}} / {np.max(x):{digits}}" if x.size else "-"


def table(rows: list[dict], laws: list[str], cases: list) -> str:
    out = ["| leader | law | settled by 120 s | stopped | ultimate error median / worst (m) "
           "| peak abs(tau1) median / worst (m/s²) | peak abs(tau2) median / worst (rad/s²) |",
           "|---|---|---|---|---|---|---|"]
    for case in cases:
        label = "stops and starts" if case == STOP_START else f"{case:g} m/s"
        for law in laws:
            mine = [r for r in rows if r["case"] == case and r["law"] == law]
            settled = sum(r["settle"] is not None for r in mine)
            out.append(f"| {label} | {law} | {settled}/{len(mine)} | {sum(r['diverged'] for r in mine)} "
                       f"| {_median_worst([r['ultimate'] for r in mine])} "
                       f"| {_median_worst([r['tau1'] for r in mine], '.3g')} "
                       f"| {_median_worst([r['tau2'] for r in mine], '.3g')} |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=10, help="random starts per law and case (10)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--laws", default=",".join(LAWS), help="comma-separated, of " + ", ".join(LAWS))
    parser.add_argument("--json", type=Path, default=None, help="also write every run here")
    args = parser.parse_args(argv)
    laws = args.laws.split(",")
    for law in laws:
        if law not in LAWS:
            parser.error(f"--laws: unknown law {law!r} (one of {', '.join(LAWS)})")
    if not 1 <= args.starts <= 200 or args.workers < 1:
        parser.error("--starts must be 1-200 (the campaign's samples) and --workers at least 1")
    cases: list = [*SPEEDS, STOP_START]
    began = time.perf_counter()
    jobs = [(case, law, i) for case in cases for law in laws for i in range(args.starts)]
    jobs.sort(key=lambda j: j[1] in ("cascade", "los"))  # the slow Python laws last, the fast ones first
    with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) as pool:
        rows = list(pool.map(trial, jobs, chunksize=2))
    print(f"Low speed: {args.starts} random starts per row (the campaign's), {HORIZON:g} s, mujoco plant, "
          f"5 ms step, no limits\n")
    print(table(rows, laws, cases))
    print(f"\n({time.perf_counter() - began:.0f} s on {args.workers} workers)")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
