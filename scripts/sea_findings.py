"""Formations in a real sea (issue 23): the sea_states campaign's table, and the sea as Theorem 1's delta.

    python scripts/sea_findings.py RUN_FOLDER [--delta]

RUN_FOLDER is the output of ``formation-mj campaign scenes/campaigns/sea_states.toml`` (or
of ``sea_states_cybership2.toml``). Prints one row per sea state, encounter and law: runs
whose every follower stayed within the scene's settle threshold (1.5 m for the Otters, 0.3 m
for CyberShip II) over the run's second half, and over runs the median of the worst
follower's largest, RMS and 95th-percentile formation error over that half, its busiest
thruster's saturated time and activity (mean rate of change of its shaft command). (In waves
the error never settles for good, so "settled" as the calm-water tables count it would only
say where the last sample fell.)

``--delta`` also runs the paper's law in head and beam seas of every sea state (the
campaign's scene and settings) and prints the sea as the paper's disturbance: the largest
equivalent acceleration ``delta = tau_env / (m11, m22, m33)`` (nominal model) over the
followers and the run's second half on each axis, beside the largest formation error over
that half (the measured ultimate bound).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
ORDER = ("head", "beam (starboard)", "following")  # the campaign's labels of from_deg


def _worst(summary: dict, metric: str) -> float | None:
    values = [f.get(metric) for f in summary["followers"].values()]
    return None if any(v is None for v in values) else max(values)


def campaign_table(folder: Path) -> str:
    records = [json.loads(p.read_text()) for p in sorted((folder / "records").glob("run_*.json"))]
    groups: dict[tuple, list[dict]] = {}
    for r in records:
        p = r["parameters"]
        groups.setdefault((p["sea_state"], p["from_deg"], p["law"]), []).append(r)
    thresholds = {r["summary"]["settle_threshold_m"] for r in records if r["status"] == "ok"}
    held_within = f"{thresholds.pop():g} m" if len(thresholds) == 1 else "the threshold"
    lines = [f"| sea state | encounter | law | held within {held_within} | largest error m | RMS error m | "
             "95th percentile m | saturated s | activity rad/s² |", "|---|---|---|---|---|---|---|---|---|"]

    def median(values):
        values = [v for v in values if v is not None]
        return f"{np.median(values):.3g}" if values else "-"

    laws = ("paper", "cascade", "los")
    for (state, direction, law), group in sorted(groups.items(), key=lambda g: (g[0][0], ORDER.index(g[0][1]),
                                                                                 laws.index(g[0][2]))):
        ok = [r["summary"] for r in group if r["status"] == "ok"]
        largest = [_worst(s, "ultimate_bound_m") for s in ok]
        held = sum(v is not None and v <= s["settle_threshold_m"] for v, s in zip(largest, ok))
        lines.append(f"| {state} | {direction} | {law} | {held}/{len(group)} | {median(largest)} | "
                     f"{median([_worst(s, 'rms_error_second_half_m') for s in ok])} | "
                     f"{median([_worst(s, 'p95_error_second_half_m') for s in ok])} | "
                     f"{median([_worst(s, 'thruster_saturated_s') for s in ok])} | "
                     f"{median([_worst(s, 'thruster_activity_rad_s2') for s in ok])} |")
    return "\n".join(lines)


def delta_table() -> str:
    from formation_mj import run
    from formation_mj.campaigns.campaign import load_campaign

    campaign = load_campaign(ROOT / "scenes" / "campaigns" / "sea_states.toml")
    lines = ["| sea state | encounter | Δx m/s² | Δy m/s² | Δω rad/s² | ultimate error m | error / Δy s² |",
             "|---|---|---|---|---|---|---|"]
    for index in range(len(campaign)):
        spec = campaign.run(index)
        p = spec.parameters
        if p["law"] != "paper" or p["from_deg"] == "following" or p.get("replicate", 0) != 0:
            continue
        scene = campaign.scene(spec)
        result = run(scene, campaign.plant)
        traj = result.trajectory
        late = traj.time >= 0.5 * traj.time[-1]
        rows = [traj.names.index(f) for f in traj.followers]
        force = sum(traj.extras[f"{k}_force"] for k in ("waves", "drift", "wind"))[late][:, rows]
        mass = np.array([[m.inertia.m11, m.inertia.m22, m.inertia.m33] for m in scene.models])[rows]
        delta = np.abs(force / mass).max(axis=(0, 1))
        bound = float(traj.formation_error[late].max())
        ratio = f"{bound / delta[1]:.3g}" if delta[1] > 1e-9 else "-"  # calm: a sway load of round-off
        lines.append(f"| {p['sea_state']} | {p['from_deg']} | {delta[0]:.3g} | {delta[1]:.3g} | "
                     f"{delta[2]:.3g} | {bound:.3g} | {ratio} |")
        print(lines[-1], file=sys.stderr, flush=True)
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, help="the sea_states campaign's output folder")
    parser.add_argument("--delta", action="store_true", help="also the sea as Theorem 1's delta (12 runs)")
    args = parser.parse_args()
    print(campaign_table(args.folder))
    if args.delta:
        print()
        print(delta_table())


if __name__ == "__main__":
    main()
