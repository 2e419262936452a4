"""The paper's law against the baselines on the same random starts, phase by phase.

    python scripts/law_comparison.py [--starts N] [--workers W] [--laws paper,cascade,los] [--tuned FILE]

The starts are the first N of scenes/campaigns/law_comparison.toml (the 200 of
random_initial_conditions), run for the whole 100 s U of the paper scene: a straight leg
to t = 35 s, the turn to about 66 s, a straight leg to 100 s. Per law it prints how many
runs are formed (error < the scene's 0.05 m from then on) by the end of the first leg,
the median largest error during the turn among those, how many settle by the end and
when, the median ultimate error (the worst follower's largest over the last 20 s), the
median time to enter and stay within 0.1 m, and the median peak |tau2|. ``--tuned FILE``
(``scripts/tune_laws.py --json``) adds a row per law with its best tuned gains where they
differ from its defaults. The campaign's own table (by_law.md) measures 60 s runs, which
end inside the turn.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CAMPAIGN = ROOT / "scenes" / "campaigns" / "law_comparison.toml"
TURN = (35.0, 70.0)  # s: the turn and its transients


def one(args: tuple[int, str, str, dict]) -> dict:
    index, law, label, gains = args
    from formation_mj import simulation
    from formation_mj.campaigns.campaign import load_campaign
    from formation_mj.outputs.metrics import settle_time, summarize

    campaign = load_campaign(CAMPAIGN)
    spec = campaign.run(index)  # grid point 0 of the campaign: its starts are every law's
    data = campaign.scene_data(spec)
    data["simulation"]["duration_s"] = 100.0
    data["controller"]["law"] = law
    from formation_mj.config.scene import parse_scene, set_key

    for key, value in gains.items():
        set_key(data, key, value, str(CAMPAIGN))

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
    last = [f["max_error_last_window_m"] for f in summary["followers"].values()]
    return {"law": label, "formed_before_turn": formed,
            "turn_peak_error_m": float(np.max(err[turn])) if formed else None,
            "settle_s": summary["formation_settle_time_s"], "ultimate_m": None if None in last else max(last),
            "ball_0.1_s": summary["formation_ball_entry_times_s"]["0.1"], "diverged": result.diverged,
            "peak_abs_tau2": None if None in peaks else max(peaks)}


def median(values):
    values = [v for v in values if v is not None]
    return float(np.median(values)) if values else None


def shipped_defaults(law: str) -> dict[str, float]:
    """A built-in law's default gains: the paper's ``Gains``, a baseline's keyword defaults."""
    import importlib
    import inspect

    from formation_mj.control.controller import Gains
    from formation_mj.control.laws import LAWS

    if law == "paper":
        return {f.name: f.default for f in dataclasses.fields(Gains)}
    module, name = LAWS[law].split(":")
    signature = inspect.signature(getattr(importlib.import_module(module), name))
    return {k: p.default for k, p in signature.parameters.items() if p.default is not inspect.Parameter.empty}


def rows_to_run(laws: list[str], tuned: Path | None) -> list[tuple[str, str, dict]]:
    """(law, row label, scene overrides): each law with its defaults, and with the tuning
    file's best gains where they differ from its defaults by more than 0.5 %."""
    out = [(law, law, {}) for law in laws]
    if tuned is None:
        return out
    results = json.loads(tuned.read_text())
    for law in laws:
        if law not in results:
            continue
        best = min(results[law], key=lambda c: (c["score"], c["candidate"]))["gains"]
        defaults = shipped_defaults(law)
        if all(abs(v - defaults[k]) <= 0.005 * abs(defaults[k]) for k, v in best.items()):
            continue  # the shipped defaults are the tuned gains
        prefix = "controller." if law == "paper" else "controller.parameters."
        out.append((law, f"{law} (tuned)", {prefix + k: v for k, v in best.items()}))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=50)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--laws", default="paper,cascade,los")
    parser.add_argument("--tuned", type=Path, default=None, help="scripts/tune_laws.py --json output")
    args = parser.parse_args()
    variants = rows_to_run(args.laws.split(","), args.tuned)
    jobs = [(i, law, label, gains) for law, label, gains in variants for i in range(args.starts)]
    with concurrent.futures.ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(one, jobs))
    fmt = lambda v, f=".3g": "" if v is None else format(v, f)  # noqa: E731
    print(f"{args.starts} random starts of {CAMPAIGN.name}, 100 s paper U, mujoco plant")
    print("| law | formed by t = 35 s | median peak error in the turn (m) | settled by 100 s | median settle (s) "
          "| median ultimate error (m) | median time into 0.1 m (s) | median peak abs(tau2) (rad/s²) | diverged |")
    print("|---|---|---|---|---|---|---|---|---|")
    for _, label, _ in variants:
        mine = [r for r in rows if r["law"] == label]
        settled = [r["settle_s"] for r in mine if r["settle_s"] is not None]
        inside = [r["ball_0.1_s"] for r in mine if r["ball_0.1_s"] is not None]
        print(f"| {label} | {sum(r['formed_before_turn'] for r in mine)}/{len(mine)} "
              f"| {fmt(median(r['turn_peak_error_m'] for r in mine))} | {len(settled)}/{len(mine)} "
              f"| {fmt(median(settled))} | {fmt(median(r['ultimate_m'] for r in mine))} "
              f"| {fmt(median(inside))} ({len(inside)}/{len(mine)}) "
              f"| {fmt(median(r['peak_abs_tau2'] for r in mine))} | {sum(r['diverged'] for r in mine)} |")
    for _, label, gains in variants:
        if gains:
            print(f"\n{label}: " + ", ".join(f"{k.rsplit('.', 1)[1]} = {v:.3g}" for k, v in gains.items()))


if __name__ == "__main__":
    main()
