"""Figures (formats, titles, the inputs and error-norm figures) and progress reporting."""

from __future__ import annotations

import io

import matplotlib.pyplot as plt
import pytest

from formation_mj.cli import main
from formation_mj.outputs.plots import FigureOptions
from formation_mj.outputs.progress import Progress
from helpers import PAPER_SCENE

MAGIC = {"png": b"\x89PNG", "pdf": b"%PDF", "svg": b"<?xml"}


@pytest.mark.parametrize("fmt", ["png", "pdf", "svg"])
def test_every_figure_in_the_chosen_format(tmp_path, fmt):
    out = tmp_path / "run"
    assert main(["run", str(PAPER_SCENE), "--plant", "model", "--out", str(out), "--quiet", "--format", fmt,
                 "--set", "simulation.duration_s=0.5"]) == 0
    for stem in ("paths", "errors", "error_norm", "inputs"):
        assert (out / f"{stem}.{fmt}").read_bytes()[:len(MAGIC[fmt])] == MAGIC[fmt], stem
    assert not [p for p in out.iterdir() if p.suffix in {".png", ".pdf", ".svg"} - {f".{fmt}"}]


def test_no_title_leaves_every_figure_untitled(tmp_path, monkeypatch):
    titles = []
    real_close = plt.close

    def close(fig=None):
        if fig is not None and hasattr(fig, "axes"):
            titles.extend(ax.get_title() for ax in fig.axes)
        real_close(fig)

    monkeypatch.setattr(plt, "close", close)
    assert main(["run", str(PAPER_SCENE), "--plant", "model", "--out", str(tmp_path / "a"), "--quiet", "--no-title",
                 "--set", "simulation.duration_s=0.3"]) == 0
    assert titles and set(titles) == {""}
    titles.clear()
    assert main(["run", str(PAPER_SCENE), "--plant", "model", "--out", str(tmp_path / "b"), "--quiet",
                 "--set", "simulation.duration_s=0.3"]) == 0
    assert sum(bool(t) for t in titles) == 4  # one title per figure


def test_inputs_figure_draws_the_actuator_limits(tmp_path, monkeypatch):
    dashed = []
    real_close = plt.close

    def close(fig=None):
        if fig is not None and hasattr(fig, "axes") and len(fig.axes) == 4:
            dashed.extend(sum(line.get_linestyle() == "--" for line in ax.get_lines()) for ax in fig.axes)
        real_close(fig)

    monkeypatch.setattr(plt, "close", close)
    assert main(["run", str(PAPER_SCENE), "--plant", "model", "--out", str(tmp_path / "r"), "--quiet",
                 "--set", "simulation.duration_s=0.3", "--set", "vessel_types.nonlinear.surge_force_limit_n=5.0",
                 "--set", "vessel_types.nonlinear.yaw_moment_limit_nm=0.5"]) == 0
    assert dashed[:4] == [3, 2, 2, 2]  # +-limit in each panel, and the legend's sample in the first


def test_figure_options_refuse_bad_values():
    with pytest.raises(ValueError, match="format"):
        FigureOptions(format="jpg")
    with pytest.raises(ValueError, match="dpi"):
        FigureOptions(dpi=5)


def test_progress_in_a_log_is_one_line_per_tenth_never_repeated_never_nan():
    stream = io.StringIO()
    progress = Progress("run", 100.0, "s", stream=stream)
    for t in [0.0, 0.0, 5.0, 10.0, 10.0, 10.5, 33.0, 99.0, 100.0, 100.0]:
        progress(t)
    lines = stream.getvalue().splitlines()
    assert [line.split("%")[0].split()[-1] for line in lines] == ["10", "30", "90", "100"]
    assert "nan" not in stream.getvalue() and len(set(lines)) == len(lines)


def test_progress_resumes_from_what_is_done_and_quiet_writes_nothing():
    stream = io.StringIO()
    progress = Progress("campaign", 10, "runs", stream=stream, initial=6)
    progress(7)
    progress(10)
    assert [line.split("%")[0].split()[-1] for line in stream.getvalue().splitlines()] == ["70", "100"]
    silent = io.StringIO()
    quiet = Progress("run", 10, "s", stream=silent, enabled=False)
    quiet(5)
    quiet(10)
    assert silent.getvalue() == ""


def test_quiet_prints_only_the_final_line(tmp_path, capsys):
    assert main(["run", str(PAPER_SCENE), "--plant", "model", "--out", str(tmp_path / "r"), "--quiet",
                 "--set", "simulation.duration_s=0.3"]) == 0
    captured = capsys.readouterr()
    assert captured.err == "" and len(captured.out.strip().splitlines()) == 1
    assert main(["run", str(PAPER_SCENE), "--plant", "model", "--out", str(tmp_path / "s"),
                 "--set", "simulation.duration_s=0.3"]) == 0
    err = capsys.readouterr().err
    assert "run: 100 %" in err and "nan" not in err
