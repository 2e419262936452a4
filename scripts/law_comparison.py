"""The paper's law against the baselines on the same random starts, phase by phase.

    python scripts/law_comparison.py [--starts N] [--workers W] [--laws paper,cascade,los]

The starts are the first N of scenes/campaigns/law_comparison.toml (the 200 of
random_initial_conditions), run for the whole 100 s U of the paper scene: a straight leg
to t = 35 s, the turn to about 66 s, a straight leg to 100 s. Per law it prints how many
runs are formed (error < the scene's 0.05 m from then on) by the end of the first leg,
the median largest error during the turn among those, how many settle by the end and
when, the median final error and the median peak |tau2|. The campaign's own table
(by_law.md) measures 60 s runs, which end inside the turn.
"""

from __future__ import annotations

import argparse
import concurrent.futures
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CAMPAIGN = ROOT / "scenes" / "campaigns" / "law_comparison.toml"
TURN = (35.0, 70.0)  # s: the turn and its transients


def one(args: tuple[int, str]) -> dict:
    index, law = args
    from formation_mj import simulation
    from formation_mj.campaigns.campaign import load_campaign
    from formation_mj.outputs.metrics import settle_time, summarize

    campaign = load_campaign(CAMPAIGN)
    spec = campaign.run(index)  # grid point 0 of the campaign: its starts are every law's
    data = campaign.scene_data(spec)
    data["simulation"]["duration_s"] = 100.0
    data["controller"]["law"] = law
    from formation_mj.config.scene import parse_scene

    scene = parse_scene(data, str(campaign.base))
    result = simulation.run(scene, "mujoco")
    traj = result.trajectory
    err = np.nanmax(traj.formation_error, axis=1)  # the worst follower at each instant
    t, threshold = traj.time, scene.simulation.settle_threshold
    before = t <= TURN[0]
    formed = not result.diverged and settle_time(t[before], err[before], threshold) is not None
    turn = (t >= TURN[0]) & (t <= TURN[1])
    summary = summarize(result)
    peaks = [f["peak_abs_tau2"] for f in summary["followers"].values()]
    return {"law": law, "formed_before_turn": formed, "turn_peak_error_m": float(np.max(err[turn])) if formed else None,
            "settle_s": summary["formation_settle_time_s"], "final_error_m": float(err[-1]), "diverged": result.diverged,
            "peak_abs_tau2": None if None in peaks else max(peaks)}


def median(values):
    values = [v for v in values if v is not None]
    return float(np.median(values)) if values else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=50)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--laws", default="paper,cascade,los")
    args = parser.parse_args()
    laws = args.laws.split(",")
    jobs = [(i, law) for law in laws for i in range(args.starts)]
    with concurrent.futures.ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(one, jobs))
    fmt = lambda v, f=".3g": "" if v is None else format(v, f)  # noqa: E731
    print(f"{args.starts} random starts of {CAMPAIGN.name}, 100 s paper U, mujoco plant")
    print("| law | formed by t = 35 s | median peak error in the turn (m) | settle by 100 s | median settle (s) "
          "| median final error (m) | median peak abs(tau2) (rad/s^2) | diverged |")
    print("|---|---|---|---|---|---|---|---|")
    for law in laws:
        mine = [r for r in rows if r["law"] == law]
        settled = [r["settle_s"] for r in mine if r["settle_s"] is not None]
        print(f"| {law} | {sum(r['formed_before_turn'] for r in mine)}/{len(mine)} "
              f"| {fmt(median(r['turn_peak_error_m'] for r in mine))} | {len(settled)}/{len(mine)} "
              f"| {fmt(median(settled))} | {fmt(median(r['final_error_m'] for r in mine))} "
              f"| {fmt(median(r['peak_abs_tau2'] for r in mine))} | {sum(r['diverged'] for r in mine)} |")


if __name__ == "__main__":
    main()
