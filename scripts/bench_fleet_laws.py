"""Python laws on fleets, and where ``formation_mj.run`` spends its time (issue 18), as ratios of one run.

    python scripts/bench_fleet_laws.py [--quick] [--repeats N] [--baseline DIR] [--json FILE]

On ``scenes/fleet_wedge_100.toml`` (100 vessels over a star, 100 s; 20 s with --quick),
mujoco plant, native forces, best of ``--repeats`` runs each:

- the compiled paper law: the loop's own wall time, and ``formation_mj.run`` end to end
  (set-up, loop, building the trajectory) split into its parts (target: run <= 1.5x the loop);
- the example PD law (``scripts/examples/custom_controller.py``) batched (``SlotPDBatch``,
  one call per instant) and scalar (``SlotPD``, one call per follower): loop wall time over
  the compiled law's (target for the batched one: <= 2x);
- a batched law that returns zeros: the Python loop's own cost beside the physics.

On the paper scene (100 s): the scalar PD law's real-time factor, and with ``--baseline``
(another checkout, e.g. a ``git worktree`` of an older commit) the same figure of that
checkout measured in the same run, alternating, so the two can be compared.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import formation_mj as fm

ROOT = Path(__file__).resolve().parents[1]
FLEET = ROOT / "scenes" / "fleet_wedge_100.toml"


def example_module(root: Path):
    spec = importlib.util.spec_from_file_location("custom_controller", root / "scripts" / "examples" / "custom_controller.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def paper_pd_factor(root: Path, repeats: int) -> float:
    """Real-time factor of the scalar SlotPD on the paper scene with the package at ``root``."""
    example = example_module(root)
    scene = fm.load_scene(fm.scene_path("paper_triangle"))
    wall = min(fm.run(scene, controller=example.SlotPD).wall_time for _ in range(repeats))
    return scene.simulation.duration / wall


def fleet_figures(duration: float, repeats: int) -> dict:
    import numpy as np

    from formation_mj import simulation
    from formation_mj.closed_loop import ClosedLoop
    from formation_mj.config.specs import run_spec

    example = example_module(ROOT)

    class Zero(fm.BatchLaw):
        def step(self, obs):
            return np.zeros((len(obs.rows), 2))

    scene = fm.load_scene(FLEET, (f"simulation.duration_s={duration}",))
    out: dict = {"scene": FLEET.name, "vessels": len(scene.names), "duration_s": duration}
    best: dict[str, dict] = {}
    for _ in range(repeats):
        for label, law in (("compiled paper law", None), ("batched PD", example.SlotPDBatch), ("zero batched law", Zero),
                           ("scalar PD", example.SlotPD)):
            start = time.perf_counter()
            result = fm.run(scene, controller=law)
            total = time.perf_counter() - start
            row = {"loop_s": result.wall_time, "run_s": total, "setup_s": result.setup_time, "loop": result.loop,
                   "diverged": result.diverged}
            if label not in best or row["loop_s"] < best[label]["loop_s"]:
                best[label] = row
        # the parts of run: the spec, the loop object (laws, network), the trajectory
        start = time.perf_counter()
        spec = run_spec(scene)
        parts = {"run_spec_s": time.perf_counter() - start}
        start = time.perf_counter()
        with ClosedLoop(spec, "mujoco") as loop:
            parts["network_and_plant_s"] = time.perf_counter() - start
            outcome = loop.run()
        start = time.perf_counter()
        simulation.trajectory(spec, scene, outcome.record)
        parts["trajectory_s"] = time.perf_counter() - start
        if "parts" not in out or parts["trajectory_s"] < out["parts"]["trajectory_s"]:
            out["parts"] = parts
    compiled = best["compiled paper law"]["loop_s"]
    for label, row in best.items():
        row["loop_over_compiled"] = row["loop_s"] / compiled
        row["real_time_factor"] = duration / row["loop_s"]
    out["laws"] = best
    out["run_over_loop_compiled"] = best["compiled paper law"]["run_s"] / compiled
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="20 s fleet runs")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--baseline", type=Path, help="another checkout whose paper-scene PD figure is measured too")
    parser.add_argument("--paper-pd-only", action="store_true", help=argparse.SUPPRESS)  # the baseline's subprocess
    parser.add_argument("--json")
    args = parser.parse_args()
    if args.paper_pd_only:
        print(paper_pd_factor(Path(fm.__file__).resolve().parents[1], args.repeats))  # that checkout's example
        return
    figures = fleet_figures(20.0 if args.quick else 100.0, args.repeats)
    print(f"{figures['scene']} ({figures['vessels']} vessels, {figures['duration_s']:g} s), mujoco plant, native forces:")
    for label, row in figures["laws"].items():
        print(f"  {label:20s} loop {row['loop_s']:7.3f} s ({row['real_time_factor']:6.1f}x real time, {row['loop']} "
              f"loop), {row['loop_over_compiled']:.2f}x the compiled law; run {row['run_s']:.3f} s")
    print(f"  batched PD over the compiled law: {figures['laws']['batched PD']['loop_over_compiled']:.2f}x (target <= 2)")
    print(f"  formation_mj.run of the compiled law over its loop: {figures['run_over_loop_compiled']:.2f}x "
          "(target <= 1.5); its parts: " + ", ".join(f"{k} {v:.3f}" for k, v in figures["parts"].items()))
    rounds = []
    for _ in range(2 if args.baseline else 1):  # alternate, so both see the same machine
        row = {"this": paper_pd_factor(ROOT, args.repeats)}
        if args.baseline:
            env = {**os.environ, "PYTHONPATH": str(args.baseline.resolve())}
            done = subprocess.run([sys.executable, __file__, "--paper-pd-only", "--repeats", str(args.repeats)],
                                  env=env, capture_output=True, text=True, check=True, cwd=args.baseline)
            row["baseline"] = float(done.stdout.strip().splitlines()[-1])
        rounds.append(row)
    figures["paper_pd"] = rounds
    for row in rounds:
        print(f"paper scene, scalar SlotPD: {row['this']:.0f}x real time"
              + (f"; baseline {args.baseline}: {row['baseline']:.0f}x (this / baseline {row['this'] / row['baseline']:.2f})"
                 if "baseline" in row else ""))
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2) + "\n")


if __name__ == "__main__":
    main()
