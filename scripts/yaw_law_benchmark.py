"""The benchmark that picks the default yaw law (docs/yaw-law.md).

    python scripts/yaw_law_benchmark.py [--quick] [--starts N] [--seed S] [--workers W] [--json FILE]
    python scripts/yaw_law_benchmark.py --beyond [--starts 40] [--seed 99] [--workers W]

For every law (``controller.YAW_LAWS``, and the first version's default: the bounded law
on the old regularised reference, sigma = 0.02 m/s):

1. Random starts: the first N runs of ``scenes/campaigns/random_initial_conditions.toml``
   (random follower poses and headings, mujoco plant, 5 ms physics step), run for 120 s,
   without and with actuator limits of 30 N and 5 N m on every hull. Settled within 60 s
   means a formation settle time <= 60 s in the 120-s run (it stays within 0.05 m from
   then on to 120 s). Peaks are over both followers: commanded and applied (clipped).
   --seed draws other starts from the same ranges (default: the campaign's seed).
2. Generated 100-vessel fleets (wedge; star and tree; initial errors up to 1 m and
   30 degrees; seed 1), 120 s, mujoco plant: followers settled within 60 s and 120 s.
3. The paper scene: formation settle time on the mujoco plant, final errors on the
   mujoco-fluid plant (MuJoCo's own fluid model: physics the controller was not designed
   on), and the largest pose difference over the whole run between the native engine,
   the Python engine and the model plant (well-posedness).

--quick: 16 random starts, no fleets (about a minute on two cores).

--beyond: instead, the backstepping and literal laws on random starts of the shipped scene and
of scenes that leave it (``_variations()``: a slower and a faster leader, a tighter U-turn, every
inertia and damping coefficient tripled, a hull with more surge than sway inertia), 40
starts each from seed 99 by default, no limits.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenes" / "paper_triangle.toml"
CAMPAIGN = ROOT / "scenes" / "campaigns" / "random_initial_conditions.toml"
HORIZONS = (60.0, 120.0)  # s
LAWS = {
    "backstepping": {"controller.yaw_law": "backstepping"},
    "literal": {"controller.yaw_law": "literal"},
    "bounded": {"controller.yaw_law": "bounded"},
    "bounded, v1 reference": {"controller.yaw_law": "bounded", "reference.low_speed": "regularized",
                              "reference.speed_scale_m_s": 0.02},
}
_SEGMENTS = range(3)  # the paper scene's leader: north, the U-turn, south
_COEFFICIENTS = ("m11", "m22", "m33", "d11", "d22", "d33")


def _paper_types() -> dict:
    import tomllib

    return tomllib.loads(SCENE.read_text())["vessel_types"]


def _variations() -> dict[str, dict]:
    """Scene overrides beyond the shipped scene, by the table's row name."""
    types = _paper_types()
    return {
        "the shipped scene": {},
        "leader at 0.1 m/s": {f"leader.segments[{k}].surge_speed_m_s": 0.1 for k in _SEGMENTS},
        "leader at 1.0 m/s": {f"leader.segments[{k}].surge_speed_m_s": 1.0 for k in _SEGMENTS},
        "U-turn at 0.3 rad/s (radius 1 m)": {"leader.segments[1].yaw_rate_deg_s": -math.degrees(0.3),
                                             "leader.segments[1].duration_s": math.pi / 0.3},
        "every inertia and damping coefficient x3": {f"vessel_types.{hull}.{key}": 3.0 * types[hull][key]
                                                     for hull in types for key in _COEFFICIENTS},
        "η > 1 (the linear hull's m11 and m22 swapped)": {"vessel_types.linear.m11": types["linear"]["m22"],
                                                          "vessel_types.linear.m22": types["linear"]["m11"]},
    }


LIMITS = {f"vessel_types.{hull}.{key}": value for hull in ("linear", "nonlinear")
          for key, value in (("surge_force_limit_n", 30.0), ("yaw_moment_limit_nm", 5.0))}


def _peaks(summary: dict) -> dict[str, float]:
    followers = summary["followers"].values()
    return {key: max((f[key] for f in followers if f[key] is not None), default=math.nan)
            for key in ("peak_abs_tau1", "peak_abs_tau2", "peak_applied_abs_tau1", "peak_applied_abs_tau2")}


def _ultimate(summary: dict) -> float:
    """The worst follower's largest error over the last window (``ultimate_window_s``), m; nan if diverged."""
    values = [f["max_error_last_window_m"] for f in summary["followers"].values()]
    return math.nan if summary["diverged"] or None in values else max(values)


def random_start(job: tuple) -> dict:
    """One random start: settle time (None: not settled by 120 s), divergence, peaks; a job
    (law, limited, index, seed[, variation]) names a row of ``_variations()`` last."""
    from formation_mj import simulation
    from formation_mj.campaigns.campaign import load_campaign
    from formation_mj.outputs import metrics

    law, limited, index, seed, *variation = job
    campaign = load_campaign(CAMPAIGN)
    fixed = {**campaign.fixed, **LAWS[law], "simulation.duration_s": HORIZONS[-1], **(LIMITS if limited else {}),
             **(_variations()[variation[0]] if variation else {})}
    campaign = dataclasses.replace(campaign, fixed=fixed, seed=campaign.seed if seed is None else seed)
    summary = metrics.summarize(simulation.run(campaign.scene(campaign.run(index)), campaign.plant))
    settle = None if summary["diverged"] else summary["formation_settle_time_s"]
    return {"law": law, "limited": limited, "index": index, "settle": settle, "diverged": summary["diverged"],
            "ultimate": _ultimate(summary), "variation": variation[0] if variation else None, **_peaks(summary)}


def fleet(job: tuple[str, str]) -> dict:
    """One generated 100-vessel fleet: each follower's settle time."""
    from formation_mj import simulation
    from formation_mj.config.generate import FleetSpec, fleet_scene
    from formation_mj.config.scene import parse_scene
    from formation_mj.outputs import metrics

    law, topology = job
    spec = FleetSpec(vessels=100, topology=topology, duration=HORIZONS[-1], initial_error=1.0, heading_error=30.0,
                     seed=1)
    with tempfile.TemporaryDirectory() as folder:
        data = fleet_scene(spec, Path(folder))
        for key, value in LAWS[law].items():
            section, name = key.split(".")
            data[section][name] = value
        scene = parse_scene(data, str(Path(folder) / "fleet.toml"))
        summary = metrics.summarize(simulation.run(scene, "mujoco"))
    settles = [None if summary["diverged"] else f["settle_time_s"] for f in summary["followers"].values()]
    return {"law": law, "topology": topology, "settles": settles, "diverged": summary["diverged"], **_peaks(summary)}


def paper(law: str) -> dict:
    """The paper scene under one law: settle time, fluid-plant errors, engine agreement."""
    from formation_mj import simulation
    from formation_mj.config.scene import load_scene
    from formation_mj.outputs import metrics

    scene = load_scene(SCENE, tuple(f"{k}={json.dumps(v)}" for k, v in LAWS[law].items()))
    runs = {"native": simulation.run(scene, "mujoco", engine="native"),
            "python": simulation.run(scene, "mujoco", engine="python"),
            "model": simulation.run(scene, "model")}
    fluid = metrics.summarize(simulation.run(scene, "mujoco-fluid"))
    native = metrics.summarize(runs["native"])

    def deviation(a, b) -> float:
        pa, pb = runs[a].trajectory.poses, runs[b].trajectory.poses
        if pa.shape != pb.shape:
            return math.inf  # one stopped early
        return float(np.max(np.abs(pa[..., :2] - pb[..., :2])))

    return {"law": law, "settle": native["formation_settle_time_s"], "diverged": native["diverged"],
            "fluid_final": [f["final_position_error_m"] for f in fluid["followers"].values()],
            "fluid_last": [f["max_error_last_window_m"] for f in fluid["followers"].values()],
            "native_python": deviation("native", "python"), "native_model": deviation("native", "model"),
            "python_model": deviation("python", "model")}


def _time(values: list, horizon: float) -> tuple[str, str]:
    """Median and worst settle time over runs (an unsettled run counts as > horizon)."""
    x = np.array([math.inf if v is None else v for v in values], dtype=float)
    show = lambda v: f"> {horizon:g}" if not math.isfinite(v) else f"{v:.1f}"  # noqa: E731
    return show(float(np.median(x))), show(float(np.max(x)))


def _share(values: list, horizon: float) -> str:
    n = sum(1 for v in values if v is not None and v <= horizon)
    return f"{n}/{len(values)} ({100 * n / len(values):.1f} %)"


def _peak(rows: list[dict], key: str) -> str:
    x = np.array([r[key] for r in rows], dtype=float)
    x = x[np.isfinite(x)]
    return f"{np.median(x):.3g} / {np.max(x):.3g}" if x.size else "-"


def start_table(rows: list[dict]) -> str:
    out = ["| yaw law | limits | settled <= 60 s | settled <= 120 s | diverged | settle median / worst (s) "
           "| ultimate error median / worst (m) "
           "| peak abs(tau1) median / worst, commanded (applied) | peak abs(tau2) median / worst, commanded (applied) |",
           "|---|---|---|---|---|---|---|---|---|"]
    for law in LAWS:
        for limited in (False, True):
            group = [r for r in rows if r["law"] == law and r["limited"] == limited]
            if not group:
                continue
            settles = [r["settle"] for r in group]
            median, worst = _time(settles, HORIZONS[-1])
            tau1 = _peak(group, "peak_abs_tau1") + (f" ({_peak(group, 'peak_applied_abs_tau1')})" if limited else "")
            tau2 = _peak(group, "peak_abs_tau2") + (f" ({_peak(group, 'peak_applied_abs_tau2')})" if limited else "")
            out.append(f"| {law} | {'30 N / 5 N m' if limited else 'none'} | {_share(settles, 60)} | "
                       f"{_share(settles, 120)} | {sum(r['diverged'] for r in group)} | {median} / {worst} | "
                       f"{_peak(group, 'ultimate')} | {tau1} | {tau2} |")
    return "\n".join(out)


def fleet_table(rows: list[dict]) -> str:
    out = ["| yaw law | topology | followers settled <= 60 s | <= 120 s | diverged | settle median / worst (s) "
           "| peak abs(tau2) (rad/s^2) |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        median, worst = _time(r["settles"], HORIZONS[-1])
        out.append(f"| {r['law']} | {r['topology']} | {_share(r['settles'], 60)} | {_share(r['settles'], 120)} | "
                   f"{'yes' if r['diverged'] else 'no'} | {median} / {worst} | {r['peak_abs_tau2']:.3g} |")
    return "\n".join(out)


def paper_table(rows: list[dict]) -> str:
    out = ["| yaw law | paper scene settles (s) | mujoco-fluid final / largest over the last 20 s, v1; v2 (m) "
           "| max position difference native-python / native-model / python-model (m) |", "|---|---|---|---|"]
    for r in rows:
        settle = "diverged" if r["diverged"] else ("never" if r["settle"] is None else f"{r['settle']:.2f}")
        show = lambda e: "-" if e is None else f"{e:.3f}"  # noqa: E731
        fluid = "; ".join(f"{show(a)} / {show(b)}" for a, b in zip(r["fluid_final"], r["fluid_last"]))
        dev = " / ".join(f"{r[k]:.1e}" for k in ("native_python", "native_model", "python_model"))
        out.append(f"| {r['law']} | {settle} | {fluid} | {dev} |")
    return "\n".join(out)


def beyond_table(rows: list[dict]) -> str:
    """Per variation and law: settled within 60 s (diverged), median settle time, median peak abs(tau2)."""
    out = ["| variation | backstepping | literal |", "|---|---|---|"]
    for name in _variations():
        cells = []
        for law in ("backstepping", "literal"):
            group = [r for r in rows if r["variation"] == name and r["law"] == law]
            settles = [r["settle"] for r in group]
            n = sum(1 for v in settles if v is not None and v <= 60)
            diverged = sum(r["diverged"] for r in group)
            median, _ = _time(settles, HORIZONS[-1])
            tau2 = np.array([r["peak_abs_tau2"] for r in group], dtype=float)
            tau2 = tau2[np.isfinite(tau2)]
            cells.append(f"{n}/{len(group)}{f' ({diverged} diverged)' if diverged else ''}, {median} s, "
                         f"{np.median(tau2):.3g} rad/s²" if tau2.size else f"{n}/{len(group)}")
        out.append(f"| {name} | {cells[0]} | {cells[1]} |")
    return "\n".join(out)


def beyond(starts: int, seed: int, workers: int) -> int:
    began = time.perf_counter()
    jobs = [(law, False, i, seed, name) for name in _variations() for law in ("backstepping", "literal")
            for i in range(starts)]
    with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
        rows = list(pool.map(random_start, jobs, chunksize=4))
    print(f"Beyond the shipped scene ({starts} random starts each, seed {seed}, 120 s, mujoco plant; "
          "settled within 60 s / median settle time / median peak abs(tau2)):\n")
    print(beyond_table(rows))
    print(f"\n({time.perf_counter() - began:.0f} s on {workers} workers)")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="16 random starts, no fleets")
    parser.add_argument("--starts", type=int, default=None, help="random starts per law (default 200, quick 16)")
    parser.add_argument("--seed", type=int, default=None, help="seed of the random starts (default: the campaign's)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--json", type=Path, default=None, help="also write every run's numbers here")
    parser.add_argument("--beyond", action="store_true", help="only the variations beyond the shipped scene")
    args = parser.parse_args(argv)
    if args.beyond:
        starts = 40 if args.starts is None else args.starts
        if not 1 <= starts <= 200 or args.workers < 1:
            parser.error("--starts must be between 1 and 200 and --workers >= 1")
        return beyond(starts, 99 if args.seed is None else args.seed, args.workers)
    starts = args.starts if args.starts is not None else (16 if args.quick else 200)
    if not 1 <= starts <= 200:
        parser.error(f"--starts must be between 1 and 200 (the campaign's samples), got {starts}")
    if args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")
    began = time.perf_counter()
    jobs = [(law, limited, i, args.seed) for law in LAWS for limited in (False, True) for i in range(starts)]
    with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) as pool:
        papers = [pool.submit(paper, law) for law in LAWS]
        fleets = [] if args.quick else [pool.submit(fleet, (law, t)) for law in LAWS for t in ("star", "tree")]
        starts_rows = list(pool.map(random_start, jobs, chunksize=4))
        fleet_rows = [f.result() for f in fleets]
        paper_rows = [p.result() for p in papers]
    seed = "the campaign's seed" if args.seed is None else f"seed {args.seed}"
    print(f"Random starts ({starts} per row, {seed}, 120 s, mujoco plant, 5 ms step; tau in m/s^2 and rad/s^2):\n")
    print(start_table(starts_rows))
    if fleet_rows:
        print("\nGenerated 100-vessel wedges (initial errors up to 1 m and 30 degrees, seed 1, 120 s):\n")
        print(fleet_table(fleet_rows))
    print("\nThe paper scene (100 s, 10 ms step):\n")
    print(paper_table(paper_rows))
    print(f"\n({time.perf_counter() - began:.0f} s on {args.workers} workers)")
    if args.json:
        args.json.write_text(json.dumps({"starts": starts_rows, "fleets": fleet_rows, "paper": paper_rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
