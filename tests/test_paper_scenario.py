"""Section IV end to end on the model plant, through the command line."""

import json

import numpy as np
import pytest

from formation_mj import simulation
from formation_mj.cli import main
from formation_mj.outputs import metrics
from helpers import PAPER_SCENE, paper_scene


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    assert main(["run", str(PAPER_SCENE), "--plant", "model", "--out", str(out), "--quiet"]) == 0
    return out, json.loads((out / "summary.json").read_text()), np.load(out / "trajectory.npz")


@pytest.mark.slow
def test_paper_scenario_forms_the_triangle(paper_run):
    _, summary, traj = paper_run
    assert not summary["diverged"]
    assert summary["formation_settle_time_s"] is not None and summary["formation_settle_time_s"] <= 70
    for name, follower in summary["followers"].items():
        assert follower["final_position_error_m"] < 0.01, name
    # Independently of the controller's own error signal: the final poses form the triangle.
    p = traj["poses"][-1, :, :2]
    np.testing.assert_allclose(p[1] - p[0], [-1.0, -1.0], atol=0.01)
    np.testing.assert_allclose(p[2] - p[0], [1.0, -1.0], atol=0.01)


@pytest.mark.slow
def test_summary_and_trajectory_have_the_documented_fields(paper_run):
    out, summary, traj = paper_run
    for key in ("plant", "duration_s", "wall_time_s", "real_time_factor", "diverged", "formation_settle_time_s"):
        assert key in summary
    assert set(summary["followers"]) == {"vessel1", "vessel2"}
    for follower in summary["followers"].values():
        assert {"settle_time_s", "final_position_error_m", "peak_abs_tau1", "peak_abs_tau2",
                "peak_applied_abs_tau1", "peak_applied_abs_tau2", "saturated_s"} <= set(follower)
    assert summary["yaw_law"] == "backstepping" and set(summary["yaw_law_parameters"]) == {
        "sway_gain", "slope_scale", "target_bound", "target_filter"}
    k = len(traj["time"])
    assert k == 10001 and traj["time"][-1] == pytest.approx(100.0)
    assert traj["poses"].shape == (k, 3, 3) and traj["velocities"].shape == (k, 3, 3)
    assert traj["inputs"].shape == (k, 3, 2) and traj["extra_z"].shape == (k, 2, 3)
    assert traj["extra_errors"].shape == (k, 2, 3) and traj["formation_error"].shape == (k, 2)
    assert traj["slots"].shape == (k, 2, 2)
    assert summary["controller"]["law"] == "paper" and summary["controller"]["parameters"]["k1"] == 3.0
    assert summary["loop"] in ("native", "python")
    assert list(traj["names"]) == ["vessel0", "vessel1", "vessel2"]
    # formation error recomputed from the poses with the scene's weights and offsets
    p = traj["poses"][..., :2]
    slot2 = 0.8 * (p[:, 0] + [1, -1]) + 0.2 * (p[:, 1] + [2, 0])
    np.testing.assert_allclose(traj["formation_error"][:, 1], np.linalg.norm(p[:, 2] - slot2, axis=1), atol=1e-12)
    np.testing.assert_allclose(traj["slots"][:, 1], slot2, atol=1e-12)
    # the paper's own error (q - q_bar from its reference generator) is the same slot
    np.testing.assert_allclose(traj["extra_errors"][:, 1, :2], p[:, 2] - slot2, atol=1e-12)
    for png in ("paths.png", "errors.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_summary_reports_applied_peaks_beside_commanded_ones_under_limits():
    """With actuator limits the commanded peak exceeds the limit; the applied one is the limit."""
    def edit(d):
        d["simulation"]["duration_s"] = 4.0
        d["vessel_types"]["nonlinear"].update(surge_force_limit_n=5.0, yaw_moment_limit_nm=0.5)
    summary = metrics.summarize(simulation.run(paper_scene(edit), "mujoco"))
    v2, v1 = summary["followers"]["vessel2"], summary["followers"]["vessel1"]
    m11, m33 = 1.317, 0.926
    assert v2["peak_abs_tau1"] > 5.0 / m11 and v2["peak_applied_abs_tau1"] == pytest.approx(5.0 / m11)
    assert v2["peak_abs_tau2"] > 0.5 / m33 and v2["peak_applied_abs_tau2"] == pytest.approx(0.5 / m33)
    assert v2["peak_yaw_moment_nm"] == pytest.approx(0.5) and 0 < v2["saturated_s"] < 4.0
    assert v1["peak_applied_abs_tau2"] == v1["peak_abs_tau2"] and v1["saturated_s"] == 0.0  # no limits


@pytest.mark.slow
@pytest.mark.parametrize("low_speed, key, values, ratio", [
    ("regularized", "speed_scale_m_s", (0.02, 0.005), 16.0),  # omega_bar scaled by 1 - sigma^2/(vx^2 + sigma^2)
    ("bounded", "max_yaw_rate_rad_s", (1.0, 2.0), 1.0),  # W changes nothing: (12) exact under way (issue 19)
])
def test_follower_1_reference_heading_is_the_leaders(low_speed, key, values, ratio):
    """Vessel 1 is identical to the leader and only offset: theta_0 solves its (12).

    The one departure is the low-speed treatment: the deviation must shrink as the
    treatment's own term does; the bounded treatment's W leaves it unchanged.
    """
    deviation = {}
    for value in values:
        def edit(d):
            d["simulation"]["duration_s"] = 60.0
            d["reference"].update({"low_speed": low_speed, "speed_scale_m_s": 0.05, "max_yaw_rate_rad_s": 1.0,
                                   key: value})
        traj = simulation.run(paper_scene(edit), "model").trajectory
        deviation[value] = np.max(np.abs(traj.references[:, 0, 2] - traj.poses[:, 0, 2]))
    assert deviation[values[0]] < 1e-4
    assert deviation[values[0]] / deviation[values[1]] == pytest.approx(ratio, rel=0.1)


@pytest.mark.slow
def test_same_scene_same_output_bit_for_bit(tmp_path):
    outs = [tmp_path / "a", tmp_path / "b"]
    for out in outs:
        assert main(["run", str(PAPER_SCENE), "--out", str(out), "--quiet", "--set", "simulation.duration_s=8.0"]) == 0
    assert (outs[0] / "trajectory.npz").read_bytes() == (outs[1] / "trajectory.npz").read_bytes()
    a, b = (json.loads((o / "summary.json").read_text()) for o in outs)
    for volatile in ("wall_time_s", "setup_time_s", "real_time_factor"):
        a.pop(volatile), b.pop(volatile)
    for volatile in ("created_utc", "command"):  # the time, and the --out folder each names
        a["provenance"].pop(volatile), b["provenance"].pop(volatile)
    assert a == b
    assert (outs[0] / "scene.toml").read_bytes() == (outs[1] / "scene.toml").read_bytes()


@pytest.mark.slow
def test_rk4_converges_to_the_adaptive_solution():
    """Fixed-step RK4 against DOP853 at rtol 1e-10 over the first 5 s of the closed loop.

    Both see the same sampled controller, so they differ only by integration error:
    a few micrometres at the default 10 ms step, and less than a quarter of that at 5 ms
    (the |v|^alpha damping with alpha < 2 is not C2 at v = 0, so the order is below four
    while vessels start from rest).
    """
    def run(integrator, step):
        def edit(d):
            d["simulation"].update(duration_s=5.0, integrator=integrator, physics_step_s=step)
        return simulation.run(paper_scene(edit), "model").trajectory.poses

    reference = run("adaptive", 0.01)
    coarse = np.max(np.abs(run("rk4", 0.01) - reference))
    fine = np.max(np.abs(run("rk4", 0.005) - reference))
    assert coarse < 5e-6
    assert fine < coarse / 4


def test_settle_time_definition():
    t = np.arange(6.0)
    assert metrics.settle_time(t, np.array([1, 0.01, 1, 0.01, 0.01, 0.01]), 0.05) == 3.0
    assert metrics.settle_time(t, np.full(6, 0.01), 0.05) == 0.0
    assert metrics.settle_time(t, np.array([0.01] * 5 + [1.0]), 0.05) is None


def test_diverging_run_is_reported_not_raised(tmp_path):
    """The literal law on the paper scene: a division by zero is reported, with results kept."""
    scene = paper_scene(lambda d: d["reference"].update(low_speed="literal"))
    result = simulation.run(scene, "model")
    assert result.diverged and "vx_bar is exactly zero" in result.reason
    assert metrics.summarize(result)["formation_settle_time_s"] is None


def test_default_step_is_as_accurate_as_a_ten_times_finer_one():
    """One RK4 step per control period (the paper scene's default, chosen for speed) gives the
    settle time and final errors of a 1 ms step to well within 0.1 s and 1 mm."""
    default = paper_scene()
    finer = paper_scene(lambda d: d["simulation"].update(physics_step_s=default.simulation.physics_step / 10))
    a, b = (metrics.summarize(simulation.run(scene, "mujoco")) for scene in (default, finer))
    assert abs(a["formation_settle_time_s"] - b["formation_settle_time_s"]) <= 0.01
    for name in a["followers"]:
        assert abs(a["followers"][name]["final_position_error_m"] - b["followers"][name]["final_position_error_m"]) < 1e-6


def test_an_output_folder_that_cannot_be_made_is_refused_before_the_run(tmp_path, capsys, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    ran = []
    monkeypatch.setattr(simulation, "run", lambda *a, **k: ran.append(1))
    assert main(["run", str(PAPER_SCENE), "--out", str(blocker / "out"), "--quiet"]) == 4
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "output folder is not writable" in err[0] and not ran


def test_a_write_that_fails_mid_way_is_one_line_exit_4_and_leaves_no_temp_file(tmp_path, capsys, monkeypatch):
    import errno
    import os

    real = os.fsync

    def full_disk(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    out = tmp_path / "out"
    monkeypatch.setattr(os, "fsync", full_disk)
    assert main(["run", str(PAPER_SCENE), "--out", str(out), "--quiet", "--set", "simulation.duration_s=1.0"]) == 4
    monkeypatch.setattr(os, "fsync", real)
    errors = [line for line in capsys.readouterr().err.splitlines() if line.startswith("formation-mj: error:")]
    assert len(errors) == 1 and "No space left on device" in errors[0] and "summary.json" in errors[0]
    assert [p.name for p in out.iterdir()] == []  # no temporary file left behind


@pytest.mark.slow
def test_results_that_cannot_be_written_go_to_the_fallback_folder(tmp_path, capsys):
    out, spare = tmp_path / "out", tmp_path / "spare"
    (out / "summary.json").mkdir(parents=True)  # writing the summary there fails after the run
    assert main(["run", str(PAPER_SCENE), "--out", str(out), "--fallback-out", str(spare), "--quiet",
                 "--set", "simulation.duration_s=1.0"]) == 4
    assert "written to" in capsys.readouterr().err
    assert json.loads((spare / "summary.json").read_text())["simulated_s"] == 1.0
    assert (spare / "trajectory.npz").exists()
