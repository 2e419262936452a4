"""Plant bugs in the native engine one at a time and check that the tests kill each.

    python scripts/mutation_check.py [--list] [--only NAME] [--tests PATH ...]

Each mutant is one textual edit of ``formation_mj/native/fleet.c`` or of its Python side
(``native/loop.py``, which packs the C loop): swapped gains, dropped terms, flipped signs, an off-by-one in the
substeps or in which instant's message a follower hears, a mirror field filled from the
wrong option. For each, the repository's ``formation_mj``, ``tests``, ``scenes`` and
``models`` are copied to a temporary folder, the edit is applied there (the working tree
is never touched), and the native tests run on the copy with a fresh build cache. A
mutant is *killed* when a test fails. Prints one line per mutant and the count; exits 1
if any survives. About 10 s per mutant.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TESTS = ("tests/test_native.py", "tests/test_native_header.py", "tests/test_native_properties.py",
         "tests/test_formations.py", "tests/test_craft_plants.py::test_the_native_engine_computes_the_same_craft_forces",
         "tests/test_sea_plants.py::test_fleet_c_applies_each_load_as_python_does",
         "tests/test_sea_plants.py::test_threads_split_a_large_fleets_sea_without_changing_a_bit",
         "tests/test_rl_vector.py", "tests/test_sea_paper_hulls.py")
C = "formation_mj/native/fleet.c"
MIRROR = "formation_mj/native/loop.py"  # the C loop's struct packed from the specs


@dataclasses.dataclass(frozen=True)
class Mutant:
    name: str
    file: str
    old: str  # must occur exactly once in the file
    new: str


MUTANTS = (
    # crafts (issue 22): Fossen's 3-DOF model and the thrusters in fleet.c
    Mutant("craft-m23-sign", C, "out[1] = (M[3] * Fy - M[2] * Fn) / det;", "out[1] = (M[3] * Fy + M[2] * Fn) / det;"),
    Mutant("craft-reverse-thrust-coefficient", C, "(n >= 0.0 ? f->tcoef[2 * j] : f->tcoef[2 * j + 1])",
           "f->tcoef[2 * j]"),
    Mutant("craft-cross-flow-moment-dropped", C, "      Ns += drag * x;", "      Ns += 0.0 * x;"),
    Mutant("craft-munk-moment-dropped", C, "(M[0] - M[1]) * u * v - M[2] * u * r", "-M[2] * u * r"),
    Mutant("craft-modulus-N_rv-on-abs-v", C, "Q[7] * ar * v", "Q[7] * av * v"),
    # the vector learning environment (issue 24) in fleet.c
    Mutant("rl-agent-inputs-swapped", C, "out->tau[2 * st->i] = c->agent_tau[2 * f], out->tau[2 * st->i + 1] = "
           "c->agent_tau[2 * f + 1];", "out->tau[2 * st->i] = c->agent_tau[2 * f + 1], out->tau[2 * st->i + 1] = "
           "c->agent_tau[2 * f];"),
    Mutant("rl-observed-jerk-for-acceleration", C, "row[6] = msg[3], row[7] = msg[4];", "row[6] = msg[5], row[7] = msg[6];"),
    Mutant("rl-slot-in-the-relayed-frame", C, "if (c->leader_frame) leader_frame(c, t, frame);\n  for (int l",
           "if (0) leader_frame(c, t, frame);\n  for (int l"),
    Mutant("rl-thread-ranges-overlap", C, "(int)((long)count * (k + 1) / threads)",
           "(int)((long)count * (k + 1) / threads + (k + 1 < threads))"),
    # the sea and wind (issue 23) in fleet.c
    Mutant("sea-yaw-sinc-slope-sign", C, "sd_large = (c_half[j] - sv) * inverse;", "sd_large = (sv - c_half[j]) * inverse;"),
    Mutant("sea-wave-damping-dropped", C, "term[SWAY][j] = sway_unit * i0 * (dyl * ct[j] - my * w * st[j]);",
           "term[SWAY][j] = sway_unit * i0 * (0.0 * ct[j] - my * w * st[j]);"),
    Mutant("sea-drift-astern-added", C, "            (T[ASTERN_Y_RE] * T[ASTERN_Y_RE] + T[ASTERN_Y_IM] * T[ASTERN_Y_IM]);",
           "            -(T[ASTERN_Y_RE] * T[ASTERN_Y_RE] + T[ASTERN_Y_IM] * T[ASTERN_Y_IM]);"),
    Mutant("wind-gust-delay-sign", C, "angle[j] = (t - delay) * omega[first + j] + phase[first + j];",
           "angle[j] = (t + delay) * omega[first + j] + phase[first + j];"),
    Mutant("sea-sincos-quadrant", C, "c[k] = ((quadrant + 1) & 2) ? -b : b;", "c[k] = (quadrant & 2) ? -b : b;"),
    Mutant("sea-sincos-reduction-part-dropped", C, "double r = ((x[k] - q * p1) - q * p2) - q * p3, z = r * r;",
           "double r = (x[k] - q * p1) - q * p3, z = r * r;"),
    Mutant("sea-sum-lane-skipped", C, "  for (int l = 0; j < n; j++, l++) lane[l] += a[j];", "  (void)0;"),
    Mutant("sea-chunk-offset", C, "const double *amplitude = f->wave + first, *omega = amplitude + nw;",
           "const double *amplitude = f->wave, *omega = amplitude + nw;"),
    Mutant("sea-paper-hull-sway-mass", C, "delta[j] += ext_all[j] / (f->fluid ? f->mass[j] : f->plant.m[j]);",
           "delta[j] += ext_all[j] / f->mass[j];"),
    Mutant("wind-moment-bracket-gamma", C, "(a[3] / a[2] - 0.18 * (fabs(gamma) - 0.5 * M_PI))",
           "(a[3] / a[2] - 0.18 * (gamma - 0.5 * M_PI))"),
    Mutant("sea-thread-slice-overlap", C, "environment_range(f, d, 0, (int)((long)f->n / threads), ext);",
           "environment_range(f, d, 0, (int)((long)f->n / threads) - 1, ext);"),
    # time-varying formations (Remark 2)
    Mutant("formation-rotation-cubic-dropped", C, "- 3 * w * a * b[k]\n                - w * w * w * s0[k];",
           "- 3 * w * a * b[k];"),
    Mutant("formation-blend-jerk-wrong", C, "(1.0 - 5.0 * x + 5.0 * x2);", "(1.0 - 4.0 * x + 5.0 * x2);"),
    Mutant("formation-offset-velocity-dropped", C, "vel[k] += w * d[2 + k], acc[k]", "acc[k]"),
    Mutant("formation-frame-not-relayed", C, "if (framed) now[FM_MSG * i + 7] = 1", "if (0) now[FM_MSG * i + 7] = 1"),
    Mutant("leader-frame-curvature-dropped", C, "out[3] = yaw_rate_curvature(c, t);", "out[3] = 0.0;"),
    # gains swapped or confused
    Mutant("backstepping-k2-k3-swapped", C, "u2 = rate - c->k3 * (z[2] - target) - c->k2 * slope_b * z[1];",
           "u2 = rate - c->k2 * (z[2] - target) - c->k3 * slope_b * z[1];"),
    Mutant("lambda1-lambda2-swapped", C, "double lam[2] = {c->lambda1, c->lambda2};",
           "double lam[2] = {c->lambda2, c->lambda1};"),
    Mutant("k3-for-k2-in-the-G-term", C, "den += c->k2 * fabs(cross) / c->yaw_gain_bound;",
           "den += c->k3 * fabs(cross) / c->yaw_gain_bound;"),
    Mutant("lambda1-for-lambda3-in-z3", C, "w - wb + c->lambda3 * e_theta}", "w - wb + c->lambda1 * e_theta}"),
    Mutant("k3-for-k1-in-tau1", C, "tau[0] = -c->k1 * z[0] + drift[0];", "tau[0] = -c->k3 * z[0] + drift[0];"),
    Mutant("literal-k2-k3-swapped", C, "u2 = -c->k3 * z[2] - c->k2 * cross * z[2] / den;",
           "u2 = -c->k2 * z[2] - c->k3 * cross * z[2] / den;"),
    # terms dropped
    Mutant("M-term-dropped-when-epsilon", C, "if (c->psi_ratio_bound) den +=",
           "if (c->psi_ratio_bound && !c->epsilon) den +="),
    Mutant("target-rate-dropped", C, "u2 = rate - c->k3 * (z[2] - target)", "u2 = 0.0 * rate - c->k3 * (z[2] - target)"),
    Mutant("sway-gain-dropped", C, "(psi0 + c->sway_gain * z[1])", "(psi0 + z[1])"),
    Mutant("slope-scale-squared-wrong", C, "c->slope_scale * c->slope_scale) * A)", "c->slope_scale) * A)"),
    Mutant("reference-h2-term-dropped", C, "c->theta_bar[f] += h * wb + 0.5 * h * h * wbd;",
           "c->theta_bar[f] += h * wb;"),
    Mutant("bounded-reference-fade-derivative", C, "2.0 * vx * vx_dot * (1.0 - fade * low / sigma2)", "2.0 * vx * vx_dot"),
    Mutant("bounded-reference-W-not-squared", C, "w2 = c->max_yaw_rate * c->max_yaw_rate;", "w2 = c->max_yaw_rate;"),
    # signs flipped
    Mutant("literal-coupling-sign", C, "- c->k2 * cross * z[2] / den;", "+ c->k2 * cross * z[2] / den;"),
    Mutant("sway-coriolis-sign", C, "out[1] = -m[0] / m[1] * v[0] * v[2] - damp[1] / m[1];",
           "out[1] = m[0] / m[1] * v[0] * v[2] - damp[1] / m[1];"),
    Mutant("regularized-slope-sign", C, "gain_slope = (sigma2 - vx * vx) / (den * den);",
           "gain_slope = (vx * vx - sigma2) / (den * den);"),
    Mutant("broadcast-jerk-sign", C, "double jb[2] = {abd[0] + w * -ab[1],", "double jb[2] = {abd[0] + w * ab[1],"),
    Mutant("target-filter-start", C, "c->target[f] = alpha, c->target_set[f] = 1;",
           "c->target[f] = 0.0, c->target_set[f] = 1;"),
    Mutant("autopilot-heading-gain", C, "- k * k * heading_error", "- k * heading_error"),
    Mutant("disturbance-phase", C, "sin(f->tomega[k] * t + f->tphase[k])", "sin(f->tomega[k] * t - f->tphase[k])"),
    Mutant("current-gradient-transposed", C, "vc[k] = f->cv0[k] + (p[0] * f->cg[2 * k] + p[1] * f->cg[2 * k + 1]);",
           "vc[k] = f->cv0[k] + (p[0] * f->cg[k] + p[1] * f->cg[k + 2]);"),
    # off by one
    Mutant("one-substep-too-many", C, "for (int s = 0; s < c->substeps; s++) {", "for (int s = 0; s <= c->substeps; s++) {"),
    Mutant("last-instant-message-for-upstream", C,
           "if (has_now[j]) memcpy(msg, now + FM_MSG * j, sizeof(double) * FM_MSG);",
           "if (0) memcpy(msg, now + FM_MSG * j, sizeof(double) * FM_MSG);"),
    Mutant("gust-ends-one-length-late", C, "else if (t < p[3] + p[4])", "else if (t < p[3] + 2 * p[4])"),
    # the network faults' draws, delay ring and held messages
    Mutant("delay-ring-one-short", C, "if (c->sent_count < c->delay_steps) slot",
           "if (c->sent_count < c->delay_steps - 1) slot"),
    Mutant("loss-draw-inverted", C, "fm_uniform(seed, k, l, 0) < c->loss_probability",
           "fm_uniform(seed, k, l, 0) > c->loss_probability"),
    Mutant("position-noise-on-velocity-draws", C, "fm_normal(seed, k, l, 2 + a)", "fm_normal(seed, k, l, a)"),
    Mutant("draw-counter-not-advanced", C, "  c->instant++;\n", "\n"),
    Mutant("held-message-not-stored", C,
           "memcpy(c->held + FM_MSG * l, msg, sizeof(double) * FM_MSG), c->has_held[l] = 1;", "c->has_held[l] = 1;"),
    Mutant("splitmix-constant", C, "0xBF58476D1CE4E5B9ull", "0xBF58476D1CE4E5B8ull"),
    # the surge motor applied by the callback
    Mutant("thrust-rotation-sign", C, "thrust[3] = {c * t[0] - s * t[1], s * t[0] + c * t[1], t[2]}",
           "thrust[3] = {c * t[0] - s * t[1], -s * t[0] + c * t[1], t[2]}"),
    Mutant("surge-limit-ignored", C, "c->thrust[i] = fmin(fmax(c->gear[2 * i] * tau[2 * i], -limit), limit);",
           "c->thrust[i] = c->gear[2 * i] * tau[2 * i];"),
    # the Python side of the mirror
    Mutant("mirror-fault-seed", MIRROR, "faults.loss_probability, faults.delay_steps, faults.seed",
           "faults.loss_probability, faults.delay_steps, faults.seed + 1"),
    Mutant("mirror-sigma-and-W-swapped", MIRROR,
           "c.sigma, c.max_yaw_rate, c.initial_heading = r.speed_scale, r.max_yaw_rate, HEADINGS[r.initial_heading]",
           "c.sigma, c.max_yaw_rate, c.initial_heading = r.max_yaw_rate, r.speed_scale, HEADINGS[r.initial_heading]"),
    Mutant("mirror-ignores-the-law", MIRROR, "c.yaw_law = YAW_LAW_CODES[g.yaw_law]",
           "c.yaw_law = YAW_LAW_CODES['backstepping']"),
    Mutant("mirror-gear-m22-for-m33", MIRROR, "c.gear = keep(plant.force_per_input)",
           "c.gear = keep([[m.inertia.m11, m.inertia.m22] for m in control.models])"),
)


def _copy(tree: Path) -> None:
    for part in ("formation_mj", "tests", "scenes", "models"):
        shutil.copytree(ROOT / part, tree / part, ignore=shutil.ignore_patterns("__pycache__", "*.so"))
    shutil.copy(ROOT / "pyproject.toml", tree / "pyproject.toml")


CONTROL = Mutant("control (no edit)", C, "", "")


def run(mutant: Mutant, tests: tuple[str, ...]) -> tuple[bool, str, float]:
    """``(killed, evidence, seconds)`` for one mutant (CONTROL: the copy unchanged)."""
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="fm-mutant-") as folder:
        tree = Path(folder)
        _copy(tree)
        path = tree / mutant.file
        text = path.read_text()
        if mutant is not CONTROL and text.count(mutant.old) != 1:
            raise SystemExit(f"mutation_check: mutant {mutant.name}: its text occurs {text.count(mutant.old)} times "
                             f"in {mutant.file} (the source changed: update the mutant)")
        if mutant is not CONTROL:
            path.write_text(text.replace(mutant.old, mutant.new))
        env = {**os.environ, "PYTHONPATH": str(tree), "FORMATION_MJ_CACHE": str(tree / "cache"),
               "FORMATION_MJ_NATIVE": "1"}
        done = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
                               "-m", "slow or not slow", *tests],  # every test, the slow ones too
                              cwd=tree, env=env, capture_output=True, text=True, timeout=900)
        lines = [line for line in done.stdout.splitlines() if line.startswith(("FAILED", "ERROR"))]
        evidence = lines[0] if lines else (done.stdout.strip().splitlines() or ["(no output)"])[-1]
        return done.returncode != 0, evidence, time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--list", action="store_true", help="list the mutants and exit")
    parser.add_argument("--only", action="append", default=[], help="run only this mutant (repeatable)")
    parser.add_argument("--tests", nargs="+", default=list(TESTS), help="test files to run on each mutant")
    args = parser.parse_args(argv)
    names = {m.name for m in MUTANTS}
    unknown = [n for n in args.only if n not in names]
    if unknown:
        parser.error(f"unknown mutant {unknown[0]!r} (see --list)")
    chosen = [m for m in MUTANTS if not args.only or m.name in args.only]
    if args.list:
        for m in chosen:
            print(f"{m.name}  ({m.file})")
        return 0
    failed, evidence, _ = run(CONTROL, tuple(args.tests))
    if failed:  # the tests must pass on the copy before a failure can mean anything
        print(f"mutation_check: the tests fail on an unmutated copy: {evidence}", file=sys.stderr)
        return 2
    survivors = []
    for m in chosen:
        killed, evidence, seconds = run(m, tuple(args.tests))
        print(f"{'killed  ' if killed else 'SURVIVED'} {m.name:40s} {seconds:5.1f} s  {evidence[:110]}", flush=True)
        if not killed:
            survivors.append(m.name)
    print(f"\n{len(chosen) - len(survivors)} of {len(chosen)} mutants killed"
          + (f"; survived: {', '.join(survivors)}" if survivors else ""))
    return 1 if survivors else 0


if __name__ == "__main__":
    sys.exit(main())
