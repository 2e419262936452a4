"""Section IV with the paper's literal yaw law (23), over reasonable settings (issue 19 item 5).

    python scripts/literal_spread.py

The literal law divides by z3; where z2 Psi > 0 its continuous solution reaches z3 = 0 in
finite time and a sampled one gets through by an impulse set by the step and round-off
(docs/yaw-law.md), so its settle time depends on settings that leave every other law's
unchanged to the digits shown. This script runs the paper scene under each SETTINGS row
and prints the table docs/findings.md includes (a slow test checks that it does), with the
spread; the paper's own figure settles at about 60 s.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenes" / "paper_triangle.toml"
LITERAL = ('controller.yaw_law="literal"',)
LIMITS = tuple(f"vessel_types.{hull}.{key}={value}" for hull in ("linear", "nonlinear")
               for key, value in (("surge_force_limit_n", 30.0), ("yaw_moment_limit_nm", 5.0)))

# (what changes, scene overrides, plant, engine)
SETTINGS: tuple[tuple[str, tuple[str, ...], str, str | None], ...] = (
    ("as shipped (native engine, mujoco plant, 10 ms)", (), "mujoco", "native"),
    ("Python engine", (), "mujoco", "python"),
    ("model plant (numpy/scipy)", (), "model", None),
    ("physics step 5 ms", ("simulation.physics_step_s=0.005",), "mujoco", "native"),
    ("physics step 2 ms", ("simulation.physics_step_s=0.002",), "mujoco", "native"),
    ("control period 5 ms", ("simulation.physics_step_s=0.005", "simulation.control_period_s=0.005"), "mujoco",
     "native"),
    ("sigma 0.02 m/s", ("reference.speed_scale_m_s=0.02",), "mujoco", "native"),
    ("sigma 0.1 m/s", ("reference.speed_scale_m_s=0.1",), "mujoco", "native"),
    ("W 0.5 rad/s", ("reference.max_yaw_rate_rad_s=0.5",), "mujoco", "native"),
    ("W 2 rad/s", ("reference.max_yaw_rate_rad_s=2.0",), "mujoco", "native"),
    ("regularized reference (sigma 0.05 m/s)", ('reference.low_speed="regularized"',), "mujoco", "native"),
    ("initial reference heading: neighbours'", ('reference.initial_heading="neighbours"',), "mujoco", "native"),
    ("limits 30 N / 5 N m", LIMITS, "mujoco", "native"),
)


def settle_times() -> list[tuple[str, float | None, bool]]:
    """(setting, formation settle time s or None, diverged) for each row of SETTINGS."""
    from formation_mj import simulation
    from formation_mj.config.scene import load_scene
    from formation_mj.outputs import metrics

    rows = []
    for label, overrides, plant, engine in SETTINGS:
        summary = metrics.summarize(simulation.run(load_scene(SCENE, LITERAL + overrides), plant, engine=engine))
        rows.append((label, summary["formation_settle_time_s"], summary["diverged"]))
    return rows


def report(rows: list[tuple[str, float | None, bool]]) -> str:
    """The table and its spread, as docs/findings.md includes them."""
    out = ["| setting | literal (23): paper scene settles (s) |", "|---|---|"]
    for label, settle, diverged in rows:
        out.append(f"| {label} | {'diverged' if diverged else 'never' if settle is None else f'{settle:.1f}'} |")
    settled = [s for _, s, d in rows if s is not None and not d]
    out.append("")
    out.append(f"Over these {len(rows)} settings the literal law settles the paper scene between "
               f"{min(settled):.1f} s and {max(settled):.1f} s ({len(settled)} of {len(rows)} settle).")
    return "\n".join(out)


def main() -> int:
    print(report(settle_times()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
