"""Learning environments' speed: environment steps per second, measured in one run.

    python scripts/bench_rl.py [--quick] [--json FILE]

On the paper scene (Section IV), one commanded follower (``vessel2``, two links), one
control period (10 ms, one RK4 step) per environment step, zero actions:

1. ``FormationEnv`` (the Python loop over the native plant), alone and vectorised by
   Gymnasium's ``SyncVectorEnv`` (16 copies);
2. ``FormationVectorEnv`` (``fleet.c``'s ``fm_step_copies``) for 1 to 128 copies on one
   and two threads;
3. MuJoCo's own step of the same compiled model (``mujoco.rollout``, no callback, no
   controller, profiling clock off), the floor under a copy's step.

Each figure is the best of three repeats; the ratios are within this run.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench import best, rollout_step  # noqa: E402

COPIES = (1, 8, 16, 32, 64, 128)


def env_rate(make, copies: int, steps: int) -> float:
    """Environment steps per second of ``make()`` (a vector env of ``copies``, or a single one)."""
    env = make()
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    seconds = best(lambda: [env.step(action) for _ in range(steps)], 3)
    env.close()
    return copies * steps / seconds


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer steps per figure (about 20 s)")
    parser.add_argument("--json", type=Path, help="write the figures to this file")
    args = parser.parse_args(argv)
    import gymnasium

    from formation_mj.config.catalog import scene_path
    from formation_mj.config.scene import load_scene
    from formation_mj.rl import FormationEnv, FormationVectorEnv

    scale = 0.2 if args.quick else 1.0
    single_steps = int(2000 * scale)
    figures: dict = {"machine": platform.processor() or platform.machine(), "python": platform.python_version()}
    single = env_rate(lambda: FormationEnv("paper_triangle", "vessel2"), 1, single_steps)
    synced = env_rate(lambda: gymnasium.vector.SyncVectorEnv([lambda: FormationEnv("paper_triangle", "vessel2")] * 16),
                      16, max(20, single_steps // 16))
    figures.update(single_env_steps_per_s=single, sync_vector_16_steps_per_s=synced)
    print(f"FormationEnv alone:            {single:9.0f} steps/s")
    print(f"SyncVectorEnv of 16:           {synced:9.0f} steps/s")
    rows = []
    for copies in COPIES:
        for threads in (1, 2):
            if threads > copies:
                continue
            steps = max(50, int(40_000 * scale) // copies)
            rate = env_rate(lambda: FormationVectorEnv(copies, "paper_triangle", "vessel2", threads=threads),
                            copies, steps)
            rows.append({"copies": copies, "threads": threads, "steps_per_s": rate,
                         "us_per_copy_step": 1e6 / rate})
            print(f"FormationVectorEnv {copies:3d} x {threads} threads: {rate:9.0f} steps/s "
                  f"({1e6 / rate:5.1f} us per copy and step; {rate / single:5.1f}x FormationEnv)")
    rollout_us = rollout_step(load_scene(scene_path("paper_triangle")), False, int(20_000 * scale)) * 1e6
    figures.update(vector=rows, rollout_step_us=rollout_us)
    fastest = max(rows, key=lambda row: row["steps_per_s"])
    print(f"mujoco.rollout of the same model: {rollout_us:.1f} us per step; the fastest vector row "
          f"({fastest['copies']} copies, {fastest['threads']} threads) spends "
          f"{fastest['us_per_copy_step'] / rollout_us:.2f}x that per copy and step")
    if args.json:
        args.json.write_text(json.dumps(figures, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
