"""The follower-law interface: the paper's law is one law among others, any law runs in
the same loop, scenes and campaigns name laws, and the baselines' equations hold."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import formation_mj as fm
from formation_mj import simulation
from formation_mj.baselines.cascade import error_rates
from formation_mj.baselines.guidance import course_rate
from formation_mj.cli import main
from formation_mj.config.scene import SceneError
from formation_mj.outputs import metrics
from helpers import HAS_COMPILER, PAPER_SCENE, paper_scene

native = pytest.mark.skipif(not HAS_COMPILER, reason="no C compiler: the native engine cannot build")


def short(seconds=3.0, law=None, parameters=None, network=None):
    def edit(d):
        d["simulation"]["duration_s"] = seconds
        if law is not None:
            d["controller"]["law"] = law
        if parameters is not None:
            d["controller"]["parameters"] = parameters
        if network is not None:
            d["network"] = network
    return edit


class PythonPaper(fm.PaperLaw):
    """The paper's law under another name: the loop cannot tell, so it runs in Python."""


@native
@pytest.mark.parametrize("network", [None, {"position_noise_m": 0.01, "velocity_noise_m_s": 0.01,
                                            "delay_steps": 3, "loss_probability": 0.3}])
def test_the_paper_law_in_the_python_loop_is_the_c_loop(network):
    scene = paper_scene(short(5.0, network=network))
    c_loop = simulation.run(scene, "mujoco", engine="native")
    py_loop = simulation.run(scene, "mujoco", engine="native", controller=PythonPaper)
    assert (c_loop.loop, py_loop.loop) == ("native", "python")
    assert py_loop.law.endswith("PythonPaper") and c_loop.law == "paper"
    np.testing.assert_allclose(py_loop.trajectory.poses, c_loop.trajectory.poses, rtol=0, atol=1e-12)
    np.testing.assert_allclose(py_loop.trajectory.extras["z"], c_loop.trajectory.extras["z"], rtol=0, atol=1e-10)
    assert py_loop.law_parameters == c_loop.law_parameters


class Spy(fm.FollowerLaw):
    """Records what it is given; holds zero inputs."""

    seen: list = []

    def step(self, obs):
        Spy.seen.append((self.setup, obs))
        return 0.0, 0.0


def test_a_law_sees_only_what_a_decentralised_follower_knows():
    Spy.seen = []
    scene = paper_scene(short(0.05))
    simulation.run(scene, "model", controller=Spy)
    setup, obs = Spy.seen[-1]
    assert set(fm.Observation._fields) == {"time", "heading", "velocity", "relative_positions", "messages"}
    assert {f for f in fm.FollowerSetup.__dataclass_fields__} == {"name", "model", "links", "period",
                                                                  "input_limits", "reference", "formation"}
    assert setup.name == "vessel2" and [link.neighbour for link in setup.links] == ["vessel0", "vessel1"]
    assert obs.relative_positions.shape == (2, 2) and len(obs.messages) == 2
    assert {f for f in fm.Broadcast.__dataclass_fields__} == {"heading", "velocity", "acceleration", "jerk", "frame"}


@pytest.mark.parametrize("law", ["paper", "cascade", "los"])
def test_every_law_is_invariant_to_translating_the_world(law):
    """No law can depend on a global position: shifting every vessel changes no input."""
    inputs = []
    for shift in ((0.0, 0.0), (4321.5, -876.25)):
        def edit(d):
            short(2.0, law=law)(d)
            for vessel in d["vessels"]:
                vessel["position_m"] = [vessel["position_m"][0] + shift[0], vessel["position_m"][1] + shift[1]]
        inputs.append(simulation.run(paper_scene(edit), "model").trajectory.inputs)
    np.testing.assert_allclose(inputs[0], inputs[1], rtol=0, atol=1e-7)


@pytest.mark.parametrize("law", ["cascade", "los"])
def test_a_scene_names_its_law_and_the_summary_says_what_ran(tmp_path, law):
    scene = paper_scene(short(4.0, law=law))
    result = simulation.run(scene, "mujoco")
    summary = metrics.summarize(result)
    assert summary["controller"]["law"] == law and summary["loop"] == "python"
    assert summary["controller"]["parameters"] == result.law_parameters and result.law_parameters
    assert summary["yaw_law"] is None and summary["theorem_1_gain_condition"] is None
    for follower in summary["followers"].values():
        assert follower["final_heading_error_rad"] is None and follower["low_speed_active_s"] is None
    extra = {"cascade": "body_errors", "los": "guidance"}[law]
    assert result.trajectory.extras[extra].shape == (len(result.trajectory.time), 2, 3)
    assert result.trajectory.z is None and result.trajectory.errors is None


def _circling(compensated: bool):
    """LOS on the leader circling at -10 deg/s (radius 1.7 m) for 80 s, model plant."""
    def edit(d):
        d["simulation"]["duration_s"] = 80.0
        d["leader"]["segments"] = [{"duration_s": 80.0, "surge_speed_m_s": 0.3, "yaw_rate_deg_s": -10.0}]
        d["controller"].update(law="los", parameters={"sideslip_compensation": compensated})
    return simulation.run(paper_scene(edit), "model")


@pytest.mark.slow
def test_sideslip_compensation_removes_most_of_the_turn_lag():
    """Crab compensation (the heading command is the course to the aim less the hull's
    sideslip): in a steady turn the lag it leaves is a fraction of the uncompensated one."""
    with_crab, without = _circling(True), _circling(False)
    late = with_crab.trajectory.time >= 60.0
    lag_with = float(np.max(with_crab.trajectory.formation_error[late]))
    lag_without = float(np.max(without.trajectory.formation_error[late]))
    assert lag_without > 0.05 and lag_with < 0.5 * lag_without, (lag_with, lag_without)
    assert with_crab.law_parameters["sideslip_compensation"] is True


def test_scene_parameters_reach_the_law_and_bad_ones_are_one_line(tmp_path):
    result = simulation.run(paper_scene(short(0.5, law="los", parameters={"lookahead_m": 2.5})), "model")
    assert result.law_parameters["lookahead_m"] == 2.5
    for parameters, key, problem in [({"lookahead_m": -1.0}, "controller.parameters.lookahead_m", "positive"),
                                     ({"lookahead": 1.0}, "controller.parameters", "unexpected keyword"),
                                     ({"k_s": "fast"}, "controller.parameters.k_s", "finite"),
                                     ({"sideslip_compensation": 1}, "controller.parameters.sideslip_compensation",
                                      "true or false")]:
        with pytest.raises(SceneError) as info:
            paper_scene(short(law="los", parameters=parameters))
        message = str(info.value)
        assert f": {key}" in message and problem in message and "\n" not in message, message


@pytest.mark.parametrize("law, problem", [("nosuchlaw", "must be one of"), ("no_such_module_xyz:Law", "cannot import"),
                                          ("math:pi", "not a FollowerLaw"), ("missing.py:Law", "no such file"),
                                          ("formation_mj.control.interface:FollowerLaw", "does not implement")])
def test_a_bad_law_name_is_one_line(law, problem):
    with pytest.raises(SceneError) as info:
        paper_scene(short(law=law))
    message = str(info.value)
    assert ": controller.law: " in message and problem in message and "\n" not in message, message


LAW_FILE = '''
import formation_mj as fm

class Hold(fm.FollowerLaw):
    def __init__(self, setup, surge=0.1):
        super().__init__(setup)
        if surge > 1:
            raise fm.ParameterError("too fast", field="surge")
        self.surge = surge
    def step(self, obs):
        return self.surge, 0.0
    def parameters(self):
        return {"surge": self.surge}

class Broken(fm.FollowerLaw):
    def __init__(self, setup):
        raise ZeroDivisionError("oops")
    def step(self, obs):
        return 0.0, 0.0

class NotANumber(fm.FollowerLaw):
    def step(self, obs):
        return float("nan"), 0.0

class Diagnosed(fm.FollowerLaw):
    EXTRAS = {"e": (2,)}
    def __init__(self, setup, give="missing"):
        super().__init__(setup)
        self.give = give
    def step(self, obs):
        return 0.0, 0.0
    def extras(self):
        return {"missing": {}, "long": {"e": [1.0, 2.0, 3.0]}, "none": None}[self.give]
'''


def _scene_with_law_file(tmp_path, law, parameters=None, extra=""):
    (tmp_path / "laws").mkdir(exist_ok=True)
    (tmp_path / "laws" / "mine.py").write_text(LAW_FILE)
    text = PAPER_SCENE.read_text().replace("../models/", f"{PAPER_SCENE.parent.parent}/models/")
    text = text.replace("[controller]          # Section IV gains", f'[controller]\nlaw = "{law}"')
    if parameters:
        text += "\n[controller.parameters]\n" + "".join(f"{k} = {v}\n" for k, v in parameters.items())
    path = tmp_path / "scene.toml"
    path.write_text(text.replace('duration_s = 100.0', 'duration_s = 0.5') + extra)
    return path


@pytest.mark.slow
def test_a_law_from_a_file_beside_the_scene_runs_from_the_command_line(tmp_path, capsys):
    path = _scene_with_law_file(tmp_path, "laws/mine.py:Hold", {"surge": 0.2})
    assert main(["run", str(path), "--plant", "model", "--out", str(tmp_path / "out"), "--quiet"]) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert {k: summary["controller"][k] for k in ("law", "parameters")} == {"law": "laws/mine.py:Hold",
                                                                           "parameters": {"surge": 0.2}}
    assert summary["controller"]["source"].endswith("mine.py)") and "Hold" in summary["controller"]["source"]
    traj = np.load(tmp_path / "out" / "trajectory.npz")
    np.testing.assert_allclose(traj["inputs"][:-1, 1:, 0], 0.2)
    assert main(["render", str(tmp_path / "out"), "--width", "160", "--height", "96", "--quiet"]) == 0


@pytest.mark.parametrize("law, parameters, key, problem", [
    ("laws/mine.py:Hold", {"surge": 5.0}, "controller.parameters.surge", "too fast"),
    ("laws/mine.py:Broken", None, "controller.law", "ZeroDivisionError: oops"),
])
def test_a_law_file_that_refuses_or_fails_is_one_line(tmp_path, capsys, law, parameters, key, problem):
    path = _scene_with_law_file(tmp_path, law, parameters)
    assert main(["run", str(path), "--plant", "model", "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{path}: {key}: " in err[0] and problem in err[0], err


def test_a_law_module_that_calls_sys_exit_at_import_is_refused_in_one_line(tmp_path, capsys):
    path = _scene_with_law_file(tmp_path, "laws/quits.py:Law")
    (tmp_path / "laws" / "quits.py").write_text("import sys\nsys.exit(0)\n")
    assert main(["run", str(path), "--plant", "model", "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "controller.law: cannot import" in err[0] and "SystemExit" in err[0], err
    assert not (tmp_path / "out").exists()


@pytest.mark.filterwarnings("error::UserWarning")
@pytest.mark.parametrize("law, parameters, problem", [
    ("laws/mine.py:NotANumber", None, "NotANumber failed for vessel1: step returned non-finite inputs (nan, 0.0) for vessel1"),
    ("laws/mine.py:Diagnosed", {"give": '"missing"'}, "Diagnosed failed for vessel1: extras() has no 'e'"),
    ("laws/mine.py:Diagnosed", {"give": '"long"'}, "extras()['e'] does not fit shape (2,)"),
    ("laws/mine.py:Diagnosed", {"give": '"none"'}, "extras() returned NoneType, expected a mapping of e"),
])
def test_a_law_whose_output_is_unusable_is_a_diverged_run_named_in_one_line(tmp_path, capsys, law, parameters, problem):
    """The law, the vessel and the time in one line, exit 1, the results so far written,
    and no warning from the figures of a run that stopped at its first instant."""
    path = _scene_with_law_file(tmp_path, law, parameters)
    capsys.readouterr()
    assert main(["run", str(path), "--plant", "model", "--out", str(tmp_path / "out"), "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "run diverged: t = 0.000 s: " in err[0] and problem in err[0], err
    assert (tmp_path / "out" / "summary.json").is_file() and (tmp_path / "out" / "errors.png").is_file()


def test_run_takes_a_name_a_class_or_a_spec_and_parameters():
    scene = paper_scene(short(0.2))
    by_name = simulation.run(scene, "model", controller="los", parameters={"k_s": 0.7})
    assert by_name.law == "los" and by_name.law_parameters["k_s"] == 0.7
    from formation_mj.baselines.guidance import LineOfSightGuidance
    by_class = simulation.run(scene, "model", controller=LineOfSightGuidance, parameters={"k_s": 0.7})
    np.testing.assert_array_equal(by_class.trajectory.poses, by_name.trajectory.poses)
    with pytest.raises(TypeError):
        simulation.run(scene, "model", controller=3.0)
    by_top = fm.run("paper_triangle", "model", controller="los", parameters={"k_s": 0.7},
                    overrides=("simulation.duration_s=0.2",))
    np.testing.assert_array_equal(by_top.trajectory.poses, by_name.trajectory.poses)


def test_a_law_returning_the_wrong_shape_is_named():
    class Bad(fm.FollowerLaw):
        def step(self, obs):
            return (0.0, 0.0, 0.0)
    result = simulation.run(paper_scene(short(0.1)), "model", controller=Bad)
    assert result.diverged and len(result.trajectory.time) == 1
    assert result.reason == "t = 0.000 s: Bad failed for vessel1: step returned shape (3,) for vessel1, expected (2,)"


def test_the_trajectory_of_any_law_round_trips_and_old_files_still_load(tmp_path):
    result = simulation.run(paper_scene(short(0.3, law="cascade")), "model")
    arrays = result.trajectory.arrays()
    again = fm.Trajectory.from_arrays(arrays)
    np.testing.assert_array_equal(again.extras["body_errors"], result.trajectory.extras["body_errors"])
    paper = simulation.run(paper_scene(short(0.3)), "model").trajectory
    old = {k: v for k, v in paper.arrays().items() if not k.startswith("extra_") and k != "slots"}
    old.update(z=paper.z, errors=paper.errors, psi=paper.psi, low_speed=paper.low_speed, references=paper.references)
    loaded = fm.Trajectory.from_arrays(old)  # formation-mj 0.1's layout
    np.testing.assert_allclose(loaded.slots, paper.slots, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(loaded.z, paper.z)


def test_the_cascade_error_rates_are_the_derivatives_of_the_body_frame_errors():
    """x_e, y_e of J(theta)(p - p_bar), both poses moving with their own body velocities."""
    rng = np.random.default_rng(5)
    for _ in range(20):
        p, pb = rng.normal(size=2), rng.normal(size=2)
        th, thb = rng.normal(size=2) * 3
        u, v, w, ud, vd, wd = rng.normal(size=6)

        def errors(h):
            t = th + h * w
            # exact motion at constant body velocity is not needed: first order in h suffices
            pos = p + h * np.array([math.cos(th) * u - math.sin(th) * v, math.sin(th) * u + math.cos(th) * v])
            ref = pb + h * np.array([math.cos(thb) * ud - math.sin(thb) * vd, math.sin(thb) * ud + math.cos(thb) * vd])
            c, s = math.cos(t), math.sin(t)
            d = pos - ref
            return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
        h = 1e-6
        numeric = (errors(h) - errors(-h)) / (2 * h)
        x_e, y_e = errors(0.0)
        np.testing.assert_allclose(error_rates(u, v, w, ud, vd, th - thb, x_e, y_e), numeric, rtol=0, atol=1e-8)


def test_the_los_course_rate_is_the_derivative_of_the_course():
    rng = np.random.default_rng(6)
    for _ in range(20):
        v, a = rng.normal(size=2), rng.normal(size=2)
        h = 1e-6
        numeric = (math.atan2(*(v + h * a)[::-1]) - math.atan2(*(v - h * a)[::-1])) / (2 * h)
        assert course_rate(v, a) == pytest.approx(numeric, abs=1e-7)


def test_the_cascade_heading_loop_is_the_linear_one_it_promises():
    """tau2 = r_d' - f_w - k_psi psi_e - k_r (w - r_d): on the nominal model the yaw
    acceleration error is exactly -k_psi psi_e - k_r psi_e'."""
    scene = paper_scene(short(0.1, law="cascade", parameters={"k_psi": 3.0, "k_r": 5.0}))
    network = simulation.network_controller(scene)
    q = np.array([[0.0, 0.0, 1.5], [-1.2, -0.8, 0.4], [-2.5, -1.5, -0.3]])
    v = np.array([[0.3, 0.0, 0.0], [0.2, 0.05, 0.1], [0.25, -0.02, -0.2]])
    law = network.laws["vessel1"]
    reference = fm.ReferenceGenerator(law.setup.model, law.setup.links, law.setup.reference)
    tau = network.step(0.0, q, v)
    obs_rel = q[[0], :2] - q[1, :2]
    ref = reference.update(q[1, 2], obs_rel, [fm.make_broadcast(scene.models[0], q[0, 2], v[0], tau[0])])
    w_dot = fm.body_acceleration(scene.models[1], v[1])[2] + tau[1, 1]
    psi_e = math.remainder(q[1, 2] - ref.heading, 2 * math.pi)
    assert w_dot - ref.omega_rate == pytest.approx(-3.0 * psi_e - 5.0 * (v[1, 2] - ref.omega), abs=1e-12)


def test_a_campaign_compares_laws_on_the_same_starts(tmp_path):
    path = tmp_path / "laws.toml"
    path.write_text(f"""
name = "laws"
base = "{PAPER_SCENE}"
plant = "mujoco"
samples = 2
[set]
"simulation.duration_s" = 1.0
[[grid]]
name = "law"
keys = ["controller.law"]
values = ["paper", "cascade", "los"]
[[sample]]
name = "x2"
key = "vessels[2].position_m"
low = [-3.0, -3.0]
high = [0.0, 0.0]
""")
    assert main(["campaign", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    import csv

    with open(tmp_path / "out" / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["law"] for r in rows] == ["paper"] * 2 + ["cascade"] * 2 + ["los"] * 2
    for r in range(2):
        assert len({rows[point * 2 + r]["x2"] for point in range(3)}) == 1
    assert rows[0]["x2"] != rows[1]["x2"]


@pytest.mark.slow
def test_the_cascade_forms_on_a_persistent_turn_but_not_on_a_straight_leg():
    """The cascade's persistent-excitation condition on r_d (docs/baselines.md)."""
    circle = ("simulation.duration_s=90", "leader.segments=[{duration_s=90.0, surge_speed_m_s=0.3, yaw_rate_deg_s=-10.0}]")
    straight = ("simulation.duration_s=30",)
    on_circle = fm.run("paper_triangle", controller="cascade", overrides=circle).trajectory
    on_line = fm.run("paper_triangle", controller="cascade", overrides=straight).trajectory
    assert np.max(on_circle.formation_error[-1]) < 0.1
    last = on_line.time >= on_line.time[-1] - 10.0  # not formed: the worst error stays above twice the threshold
    assert np.min(np.max(on_line.formation_error[last], axis=1)) > 0.1
