"""The tuning procedure applied to every law alike (issue 19 item 3; docs/baselines.md).

    python scripts/tune_laws.py [--budget B] [--starts S] [--workers W] [--json FILE]

Every law gets the same budget: B gain sets (its starting gains, then B - 1 drawn with a
fixed seed, each gain log-uniform within a factor of 3 of its starting value; the LOS
lookahead within 0.25-4 m), each run on the same S tuning starts, the whole 100 s paper U with actuator
limits of 30 N and 5 N m on every hull (so that effort is not free). The tuning starts are
drawn from the ranges of ``scenes/campaigns/random_initial_conditions.toml`` with seed
TUNING_SEED, not the campaign's: the starts the comparison reports are never tuned on.

Score (lower is better): the worst follower's formation error averaged over the run (m)
and over the starts; a run that diverges scores infinity. It rewards fast convergence and
small lag alike and has no threshold to game. Prints, per law, every gain set with its
score, how many starts settled (0.05 m) by 100 s, and the median ultimate error (largest
over the last 20 s); the best set is marked.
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
TUNING_SEED = 1919  # the starts tuned on; the campaign's seed (2026) draws the reported ones
DRAW_SEED = 7  # the gain sets drawn
HORIZON = 100.0  # s: the paper's U
LIMITS = {f"vessel_types.{hull}.{key}": value for hull in ("linear", "nonlinear")
          for key, value in (("surge_force_limit_n", 30.0), ("yaw_moment_limit_nm", 5.0))}

# Each law's tuned parameters: scene key -> (starting value, low, high); drawn log-uniform in
# [low, high]. The starting values are the paper's Section IV gains and the baselines'
# textbook ones (a critically damped heading loop at 2 rad/s, a surge loop at 2 /s, a
# one-hull-length lookahead): fixed here, so the procedure reproduces whatever the shipped
# defaults (the baselines' are its result) are.
SPACES: dict[str, dict[str, tuple[float, float, float]]] = {
    "paper": {f"controller.{k}": (d, d / 3, 3 * d) for k, d in
              (("lambda1", 2.0), ("lambda2", 2.0), ("lambda3", 2.0), ("k1", 3.0), ("k2", 1.0), ("k3", 1.0),
               ("sway_gain", 1.0), ("target_bound", 1.0))},
    "cascade": {f"controller.parameters.{k}": (d, d / 3, 3 * d) for k, d in
                (("k_psi", 4.0), ("k_r", 4.0), ("k_x", 1.0), ("k_y", 1.0), ("k_u", 2.0))},
    "los": {"controller.parameters.lookahead_m": (1.0, 0.25, 4.0),
            **{f"controller.parameters.{k}": (d, d / 3, 3 * d) for k, d in
               (("k_s", 0.5), ("k_u", 2.0), ("k_psi", 4.0), ("k_r", 4.0))}},
}


def gain_sets(law: str, budget: int) -> list[dict[str, float]]:
    """The law's starting gains, then ``budget - 1`` sets drawn log-uniform in its box."""
    space = SPACES[law]
    rng = np.random.default_rng([DRAW_SEED, list(SPACES).index(law)])
    sets = [{key: default for key, (default, _, _) in space.items()}]
    for _ in range(budget - 1):
        sets.append({key: float(np.exp(rng.uniform(math.log(lo), math.log(hi))))
                     for key, (_, lo, hi) in space.items()})
    return sets


def trial(job: tuple[str, int, dict[str, float], int, int]) -> dict:
    """One gain set on one start: score, settle time, ultimate error, divergence."""
    from formation_mj import simulation
    from formation_mj.campaigns.campaign import load_campaign
    from formation_mj.outputs import metrics

    law, candidate, gains, index, seed = job
    campaign = load_campaign(CAMPAIGN)
    fixed = {**campaign.fixed, "controller.law": law, "simulation.duration_s": HORIZON, **LIMITS, **gains}
    campaign = dataclasses.replace(campaign, fixed=fixed, seed=seed)
    result = simulation.run(campaign.scene(campaign.run(index)), campaign.plant)
    summary = metrics.summarize(result)
    worst = np.max(result.trajectory.formation_error, axis=1)
    score = math.inf if result.diverged or not np.all(np.isfinite(worst)) else float(np.mean(worst))
    ultimate = [f["max_error_last_window_m"] for f in summary["followers"].values()]
    return {"law": law, "candidate": candidate, "start": index, "score": score,
            "settle": None if result.diverged else summary["formation_settle_time_s"],
            "ultimate": math.nan if result.diverged or None in ultimate else max(ultimate)}


def evaluate(budget: int, starts: int, workers: int, seed: int = TUNING_SEED,
             laws: tuple[str, ...] = tuple(SPACES)) -> dict[str, list[dict]]:
    """Every law's gain sets, each on the same starts: per law a list of candidates with
    their gains, mean score, settled count and median ultimate error."""
    candidates = {law: gain_sets(law, budget) for law in laws}
    jobs = [(law, c, gains, i, seed) for law in laws for c, gains in enumerate(candidates[law]) for i in range(starts)]
    with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
        rows = list(pool.map(trial, jobs, chunksize=2))
    out: dict[str, list[dict]] = {}
    for law in laws:
        out[law] = []
        for c, gains in enumerate(candidates[law]):
            mine = [r for r in rows if r["law"] == law and r["candidate"] == c]
            scores = np.array([r["score"] for r in mine])
            ultimate = np.array([r["ultimate"] for r in mine])
            out[law].append({"candidate": c, "gains": {k.rsplit(".", 1)[1]: v for k, v in gains.items()},
                             "score": float(np.mean(scores)),
                             "settled": sum(r["settle"] is not None for r in mine), "runs": len(mine),
                             "ultimate_median": float(np.nanmedian(ultimate)) if np.isfinite(ultimate).any()
                             else math.nan})
    return out


def best(candidates: list[dict]) -> dict:
    """The lowest score; ties go to the earlier candidate (the starting gains first)."""
    return min(candidates, key=lambda c: (c["score"], c["candidate"]))


def table(law: str, candidates: list[dict]) -> str:
    chosen = best(candidates)["candidate"]
    names = list(candidates[0]["gains"])
    out = [f"| {law} | " + " | ".join(names) + " | score (m) | settled | median ultimate error (m) |",
           "|---" * (len(names) + 4) + "|"]
    for c in candidates:
        mark = " (best)" if c["candidate"] == chosen else (" (start)" if c["candidate"] == 0 else "")
        gains = " | ".join(f"{c['gains'][n]:.3g}" for n in names)
        out.append(f"| {c['candidate']}{mark} | {gains} | {c['score']:.4g} | {c['settled']}/{c['runs']} "
                   f"| {c['ultimate_median']:.3g} |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=12, help="gain sets per law, the defaults included (12)")
    parser.add_argument("--starts", type=int, default=6, help="tuning starts per gain set (6)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--laws", default=",".join(SPACES), help="comma-separated, of " + ", ".join(SPACES))
    parser.add_argument("--json", type=Path, default=None, help="also write every candidate here")
    args = parser.parse_args(argv)
    laws = tuple(args.laws.split(","))
    for law in laws:
        if law not in SPACES:
            parser.error(f"--laws: unknown law {law!r} (one of {', '.join(SPACES)})")
    if args.budget < 1 or args.starts < 1 or args.workers < 1:
        parser.error("--budget, --starts and --workers must be at least 1")
    began = time.perf_counter()
    result = evaluate(args.budget, args.starts, args.workers, laws=laws)
    print(f"Tuning: {args.budget} gain sets per law, {args.starts} starts (seed {TUNING_SEED}), "
          f"{HORIZON:g} s paper U, 30 N / 5 N m limits, mujoco plant\n")
    for law in laws:
        print(table(law, result[law]) + "\n")
        print(f"{law}: best {json.dumps(best(result[law])['gains'])}\n")
    print(f"({time.perf_counter() - began:.0f} s on {args.workers} workers)")
    if args.json:
        args.json.write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
