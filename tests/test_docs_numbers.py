"""Numbers in the docs that come from runs, recomputed: a test fails when a doc disagrees
with what the code now produces (issue 19: numbers the docs cannot drift from).

Each entry names a document and a sentence template whose fields are filled from a fresh
run; the filled sentence must appear in the document word for word.
"""

from __future__ import annotations

import importlib.util

import pytest

from formation_mj import simulation
from formation_mj.config.scene import load_scene
from formation_mj.outputs import metrics
from helpers import PAPER_SCENE, ROOT


def _summary(overrides=(), plant="mujoco", engine=None) -> dict:
    return metrics.summarize(simulation.run(load_scene(PAPER_SCENE, overrides), plant, engine=engine))


def _doc(name: str) -> str:
    return " ".join((ROOT / name).read_text().split())  # line breaks in a paragraph do not matter


@pytest.fixture(scope="module")
def default():
    return _summary()


def _assert_in(document: str, sentence: str) -> None:
    text = _doc(document)
    assert " ".join(sentence.split()) in text, f"{document} should say: {sentence!r}"


def test_the_paper_scene_numbers_in_findings_and_the_yaw_law_table(default):
    v1, v2 = default["followers"]["vessel1"], default["followers"]["vessel2"]
    _assert_in("docs/findings.md",
               f"formation settle time **{default['formation_settle_time_s']:.2f} s** (vessel 1 "
               f"{v1['settle_time_s']:.2f} s, vessel 2 {v2['settle_time_s']:.2f} s)")
    _assert_in("docs/findings.md",
               f"|τ1| = {v1['peak_abs_tau1']:.1f} m/s², |τ2| = {v1['peak_abs_tau2']:.2f} rad/s² (vessel 1) and "
               f"|τ1| = {v2['peak_abs_tau1']:.1f} m/s², |τ2| = {v2['peak_abs_tau2']:.2f} rad/s² (vessel 2), i.e. at "
               f"most {max(v1['peak_surge_force_n'], v2['peak_surge_force_n']):.1f} N of surge force and "
               f"{max(v1['peak_yaw_moment_nm'], v2['peak_yaw_moment_nm']):.1f} N m of yaw moment")
    _assert_in("docs/yaw-law.md", f"| backstepping | {default['formation_settle_time_s']:.2f} |")
    r1, r2 = v1["reference_sway_residual_max_m_s2"], v2["reference_sway_residual_max_m_s2"]
    _assert_in("docs/findings.md",
               f"active only at the start from rest: {v1['low_speed_active_s']:.2f} s for vessel 1 and "
               f"{v2['low_speed_active_s']:.2f} s for vessel 2, largest residual "
               f"{'round-off' if r1 < 1e-12 else f'{r1:.2g} m/s²'} and {r2:.2g} m/s²")
    _assert_in("BENCHMARKS.md", f"identical settle time ({default['formation_settle_time_s']:.2f} s)")


def _script(name: str):
    """A module of scripts/ (not a package), imported by path."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_the_literal_laws_settle_times_over_reasonable_settings():
    """scripts/literal_spread.py's table is in findings.md as printed, and the sentences
    quoting its first three rows (engines and plants) agree with it."""
    spread = _script("literal_spread")
    rows = spread.settle_times()
    for line in spread.report(rows).splitlines():
        if line.strip():
            _assert_in("docs/findings.md", line)
    native, python, model = (settle for _, settle, _ in rows[:3])
    _assert_in("docs/findings.md", f"settles this scene in {native:.1f} s on the native engine, {python:.1f} s on the "
                                   f"Python engine and {model:.1f} s on the model plant")
    _assert_in("docs/yaw-law.md", f"| literal | {native:.2f} |")


def test_campaign_tables_averages_replicates_and_marks_a_diverged_cell(tmp_path, capsys):
    """scripts/campaign_tables.py, which writes the findings' campaign tables: hand-made
    results.csv, hand-computed cells; a bad file or axis is one line and exit code 2."""
    tables = _script("campaign_tables")
    csv_file = tmp_path / "results.csv"
    csv_file.write_text("index,status,a,b,formation_settle_time_s,v1.ultimate_bound_m,v2.ultimate_bound_m\n"
                        "0,ok,1,x,3.0,0.1,0.3\n1,ok,1,x,,0.2,0.1\n2,diverged,2,x,,,\n3,ok,2,y,4.0,0.0,0.5\n")
    assert tables.main([str(csv_file), "--rows", "a"]) == 0
    out = capsys.readouterr().out
    assert "| 1 | 0.150 [0.100, 0.200] | 0.200 [0.100, 0.300] | 1/2 |" in out
    assert tables.main([str(csv_file), "--rows", "a", "--columns", "b"]) == 0
    out = capsys.readouterr().out
    assert "| 1 | 0.250 | — |" in out and "| 2 | — | 0.500 |" in out  # mean of the worst (0.3, 0.2); a divergence
    for argv, problem in (([str(tmp_path / "none.csv"), "--rows", "a"], "cannot read"),
                          ([str(csv_file), "--rows", "c"], "no column 'c'")):
        assert tables.main(argv) == 2
        err = capsys.readouterr().err
        assert problem in err and err.count("\n") == 1
