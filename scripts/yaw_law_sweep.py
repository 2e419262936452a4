"""The first version's yaw-law table: the paper scene under each regularisation of (23).

    python scripts/yaw_law_sweep.py [--plant mujoco]

The "bounded" law (all three regularisers 0: the "literal" law) on the first version's
reference (low_speed = "regularized", its sigma in the table). Prints one Markdown row
per (epsilon, M, G, sigma): formation settle time, final errors and peak inputs of both
followers. The benchmark that compares the laws is scripts/yaw_law_benchmark.py.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from formation_mj import simulation
from formation_mj.config.scene import load_scene
from formation_mj.outputs import metrics

SCENE = Path(__file__).resolve().parents[1] / "scenes" / "paper_triangle.toml"
ROWS = [  # epsilon, M, G, sigma
    (0, 0, 0, 0.02), (1e-5, 0, 0, 0.02), (1e-4, 0, 0, 0.02), (1e-3, 0, 0, 0.02),
    (0, 0.5, 0, 0.02), (0, 0.5, 50, 0.02), (0, 0.3, 50, 0.02), (0, 1, 50, 0.02), (0, 0, 50, 0.02),
    (1e-4, 0.5, 50, 0.02), (0, 0.5, 50, 0.01), (0, 0.5, 50, 0.05),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plant", default="mujoco", choices=simulation.PLANTS)
    args = parser.parse_args()
    print("| ε | M | G | σ (m/s) | formation settle (s) | final error v1 / v2 (m) | peak τ1 / τ2, v1 | peak τ1 / τ2, v2 |")
    print("|---|---|---|---|---|---|---|---|")
    for eps, m, g, sigma in ROWS:
        law = "literal" if eps == m == g == 0 else "bounded"
        scene = load_scene(SCENE, (f"controller.yaw_law='{law}'", f"controller.epsilon={eps}",
                                   f"controller.psi_ratio_bound={m}", f"controller.yaw_gain_bound={g}",
                                   "reference.low_speed='regularized'", f"reference.speed_scale_m_s={sigma}"))
        s = metrics.summarize(simulation.run(scene, args.plant))
        f1, f2 = s["followers"]["vessel1"], s["followers"]["vessel2"]
        settle = "never" if s["formation_settle_time_s"] is None else f"{s['formation_settle_time_s']:.2f}"
        if s["diverged"]:
            settle = "diverged"
        print(f"| {eps:g} | {m:g} | {g:g} | {sigma:g} | {settle} | {f1['final_position_error_m']:.1e} / "
              f"{f2['final_position_error_m']:.1e} | {f1['peak_abs_tau1']:.1f} / {f1['peak_abs_tau2']:.1f} | "
              f"{f2['peak_abs_tau1']:.1f} / {f2['peak_abs_tau2']:.1f} |")


if __name__ == "__main__":
    main()
