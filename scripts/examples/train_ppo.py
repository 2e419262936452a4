"""Learn one follower's formation keeping with PPO, and score it against the laws.

    pip install 'formation-mj[train]'      # stable-baselines3 (and torch) on top of [rl]
    python scripts/examples/train_ppo.py --out ppo_run            # the documented budget
    python scripts/examples/train_ppo.py --steps 20000 --eval-starts 2 --out /tmp/ppo  # a smoke run

The agent commands ``vessel1`` of the paper's triangle (Section IV) from random starts
(each axis moved by up to ``--start-noise`` m), in episodes of ``--episode-s`` simulated
seconds, with ``FormationVectorEnv``'s copies stepped in C through stable-baselines3's
``VecEnv`` (``formation_mj.rl.sb3``). It writes to ``--out``: ``learning_curve.png`` (the
mean return of the episodes finished in each rollout against the steps taken),
``scores.csv`` (each policy on each held-out start) and ``summary.json`` (the table of
docs/rl.md, the settings, the wall times). The held-out starts are seeds no training copy
draws; every policy and law meets the same ones, with its inputs limited as the agent's.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np


# stable-baselines3's PPO with these settings (chosen once, before the documented run; the
# 100 Hz control period wants a long discount horizon, gamma 0.998 = 5 s, and little initial noise)
PPO_SETTINGS = {"n_steps": 1024, "batch_size": 1024, "n_epochs": 10, "gamma": 0.998, "gae_lambda": 0.95,
                "learning_rate": 3e-4}
POLICY = {"log_std_init": -1.0, "net_arch": [128, 128]}


def parse(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=5_000_000, help="environment steps to train (default 5,000,000)")
    parser.add_argument("--copies", type=int, default=16, help="copies stepped together (default 16)")
    parser.add_argument("--episode-s", type=float, default=30.0, help="episode length, simulated s (default 30)")
    parser.add_argument("--start-noise", type=float, default=1.5, help="start noise per axis, m (default 1.5)")
    parser.add_argument("--eval-starts", type=int, default=20, help="held-out starts (default 20)")
    parser.add_argument("--seed", type=int, default=0, help="training seed (default 0)")
    parser.add_argument("--out", type=Path, required=True, help="folder for the figure, table and summary")
    return parser.parse_args(argv)


def training_scene(episode_s: float):
    from formation_mj.config.catalog import scene_path
    from formation_mj.config.scene import load_scene

    scene = load_scene(scene_path("paper_triangle"))
    return dataclasses.replace(scene, simulation=dataclasses.replace(scene.simulation, duration=episode_s))


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)
    try:
        import torch
        from stable_baselines3 import PPO
        from stable_baselines3.common.callbacks import BaseCallback
        from stable_baselines3.common.vec_env import VecMonitor, VecNormalize
    except ImportError as exc:
        print(f"train_ppo.py: needs the [train] extra (pip install 'formation-mj[train]'): {exc}", file=sys.stderr)
        return 2
    from formation_mj.rl import FormationEnv
    from formation_mj.rl.evaluate import episode_scores, law_scores
    from formation_mj.rl.sb3 import FormationVecEnv

    for label, value in (("--steps", args.steps), ("--copies", args.copies), ("--eval-starts", args.eval_starts)):
        if value < 1:
            print(f"train_ppo.py: {label}: must be at least 1, got {value}", file=sys.stderr)
            return 2
    torch.set_num_threads(2)
    args.out.mkdir(parents=True, exist_ok=True)
    scene = training_scene(args.episode_s)
    options = dict(scene=scene, followers="vessel1", start_noise_m=args.start_noise)
    venv = VecNormalize(VecMonitor(FormationVecEnv(args.copies, **options)), gamma=PPO_SETTINGS["gamma"])
    venv.seed(args.seed)

    curve: list[tuple[int, float]] = []

    class Curve(BaseCallback):
        def _on_rollout_end(self) -> None:
            returns = [info["r"] for info in self.model.ep_info_buffer]
            if returns:
                curve.append((self.num_timesteps, float(np.mean(returns[-args.copies:]))))

        def _on_step(self) -> bool:
            return True

    model = PPO("MlpPolicy", venv, **PPO_SETTINGS, policy_kwargs=POLICY, seed=args.seed, verbose=0, device="cpu")
    start = time.perf_counter()
    model.learn(total_timesteps=args.steps, callback=Curve())
    train_s = time.perf_counter() - start
    venv.training = False

    def learned(obs: np.ndarray) -> np.ndarray:
        action, _ = model.predict(venv.normalize_obs(obs[None]), deterministic=True)
        return action[0]

    seeds = list(range(10_000, 10_000 + args.eval_starts))  # training copies draw from seeds 0 .. copies - 1
    env = FormationEnv(**options)
    start = time.perf_counter()
    scores = {"zero input": episode_scores(env, lambda obs: np.zeros(2), seeds),
              "PPO (this run)": episode_scores(env, learned, seeds)}
    env.close()
    design = env.design
    for label, law in (("paper's law", "paper"), ("LOS", "los"), ("cascade", "cascade")):
        scores[label] = law_scores(design, law, seeds)
    eval_s = time.perf_counter() - start
    write_outputs(args, curve, scores, train_s, eval_s)
    return 0


def write_outputs(args, curve, scores, train_s: float, eval_s: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(args.out / "scores.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["policy", "seed", "return", "final_error_m", "last_10s_error_m", "duration_s", "terminated",
                         "saturated_share"])
        for label, rows in scores.items():
            for s in rows:
                writer.writerow([label, s.seed, s.episode_return, s.final_error_m, s.last_window_error_m,
                                 s.duration_s, s.terminated, s.saturated_share])
    table = {label: {"median_return": float(np.median([s.episode_return for s in rows])),
                     "median_final_error_m": float(np.median([s.final_error_m for s in rows])),
                     "median_last_10s_error_m": float(np.median([s.last_window_error_m for s in rows])),
                     "within_0.1_m_at_end": int(sum(s.final_error_m < 0.1 for s in rows)),
                     "terminated": int(sum(s.terminated for s in rows)), "starts": len(rows)}
             for label, rows in scores.items()}
    summary = {"settings": {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()},
               "ppo": PPO_SETTINGS, "policy": POLICY,
               "train_wall_s": train_s, "evaluation_wall_s": eval_s, "table": table, "curve": curve}
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    fig, ax = plt.subplots(figsize=(5.0, 3.2), layout="constrained")
    if curve:
        steps, returns = zip(*curve)
        ax.plot(np.array(steps) / 1e6, -np.array(returns), color="C0", label="PPO: episodes of each rollout (mean)")
    for label, colour in (("zero input", "0.5"), ("LOS", "C2"), ("paper's law", "C3")):
        ax.axhline(-table[label]["median_return"], color=colour, linestyle="--",
                   label=f"{label} (median of the held-out starts)")
    ax.set_xlabel("environment steps (millions)")
    ax.set_ylabel(f"episode cost, -return ({args.episode_s:g} s episodes)")
    ax.set_yscale("log")
    ax.set_title("PPO learning vessel1 of the paper's triangle (lower is better)", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    fig.savefig(args.out / "learning_curve.png", dpi=150)
    plt.close(fig)
    print(f"trained {args.steps} steps in {train_s:.0f} s, evaluated in {eval_s:.0f} s")
    print(f"{'policy':<16} {'median return':>14} {'final error m':>14} {'last 10 s m':>12} {'< 0.1 m':>8}")
    for label, row in table.items():
        print(f"{label:<16} {row['median_return']:>14.1f} {row['median_final_error_m']:>14.3g} "
              f"{row['median_last_10s_error_m']:>12.3g} {row['within_0.1_m_at_end']:>5}/{row['starts']}")


if __name__ == "__main__":
    raise SystemExit(main())
