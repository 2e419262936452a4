"""Time-varying and leader-frame formations (Remark 2), scheduled shape changes, and
separation: the offsets' derivatives, the scene keys, the relayed frame, the metrics."""

from __future__ import annotations

import math

import numpy as np
import pytest

import formation_mj as fm
from formation_mj import simulation
from formation_mj.config.scene import SceneError, load_scene
from formation_mj.control.formation import Formation, Shape, blend, link_offsets, received_frame, rotate_offsets
from formation_mj.control.topology import Link
from formation_mj.outputs import metrics
from helpers import ROOT, paper_scene

WEDGE = ROOT / "scenes" / "leader_frame_wedge.toml"


def _fd(f, t, h=1e-5):
    return (f(t + h) - f(t - h)) / (2 * h)


def test_the_blend_and_its_three_derivatives():
    for x in np.linspace(0.01, 0.99, 23):
        b = blend(x)
        for k in range(3):
            assert b[k + 1] == pytest.approx(_fd(lambda s: blend(s)[k], x), abs=1e-6)
    for edge in (0.0, 1.0):  # every derivative vanishes at both ends: C3 joins
        assert blend(edge)[1:] == (0.0, 0.0, 0.0)
    assert blend(-1.0)[0] == 0.0 and blend(2.0)[0] == 1.0


def test_rotated_offsets_are_the_derivatives_of_R_psi_b():
    """d = R(psi(t)) b(t) with psi and b smooth: each row of rotate_offsets is the time
    derivative of the row before (finite differences)."""
    def psi(t):
        return (0.3 + 0.2 * t + 0.05 * t**2 - 0.01 * t**3, 0.2 + 0.1 * t - 0.03 * t**2, 0.1 - 0.06 * t, -0.06)

    def body(t):
        b = np.array([1.0 + 0.3 * t**3, -0.5 + 0.2 * t**2])
        return np.array([b, [0.9 * t**2, 0.4 * t], [1.8 * t, 0.4], [1.8, 0.0]])

    for t in (0.0, 0.7, 1.9):
        d = rotate_offsets(body(t), psi(t))
        for k in range(3):
            np.testing.assert_allclose(d[k + 1], _fd(lambda s: rotate_offsets(body(s), psi(s))[k], t), atol=1e-7)


def test_shapes_blend_link_offsets_and_the_constant_case_is_the_links():
    link = Link("a", "b", 1.0, (9.0, 9.0))
    shapes = (Shape(0.0, {"a": (1.0, 0.0), "b": (0.0, 0.0)}), Shape(5.0, {"a": (3.0, 2.0), "b": (1.0, 0.0)}))
    formation = Formation("world", shapes, transition=2.0)
    np.testing.assert_array_equal(formation.body_offset(link, 1.0)[0], [1.0, 0.0])
    np.testing.assert_array_equal(formation.body_offset(link, 7.5)[0], [2.0, 2.0])
    middle = formation.body_offset(link, 6.0)
    np.testing.assert_allclose(middle[0], [1.5, 1.0])
    for k in range(3):
        np.testing.assert_allclose(middle[k + 1], _fd(lambda t: formation.body_offset(link, t)[k], 6.0), atol=1e-6)
    np.testing.assert_array_equal(link_offsets(Formation(), (link,), 3.0, None)[0, 0], [9.0, 9.0])
    assert Formation().constant and not formation.constant and not Formation("leader").constant


def test_the_received_frame_is_the_weighted_frame_of_the_messages_that_carry_one():
    def msg(frame):
        return fm.Broadcast(0.0, np.zeros(2), np.zeros(2), np.zeros(2), frame)
    assert received_frame(np.array([1.0]), [msg(None)]) is None
    frame = received_frame(np.array([0.25, 0.75]), [msg((math.pi - 0.1, 1.0, 0.0, 0.0)),
                                                    msg((-math.pi + 0.1, 3.0, 2.0, 1.0))])
    assert frame[0] == pytest.approx(math.pi + 0.05) and frame[1:] == pytest.approx((2.5, 1.5, 0.75))


@pytest.mark.slow
def test_the_shipped_wedge_stays_behind_the_leader_through_the_turn():
    """Mid-turn (t = 50 s, the leader has turned about 80 degrees) every follower is at its
    wedge slot in the leader's frame, within the settle threshold."""
    scene = load_scene(WEDGE, ("simulation.duration_s=50",))
    result = simulation.run(scene, "mujoco")
    traj = result.trajectory
    leader = traj.names.index("vessel0")
    heading = traj.poses[-1, leader, 2]
    assert math.degrees(math.pi / 2 - heading) > 60  # turned right by then
    autopilot = fm.control.leader.LeaderAutopilot(scene.models[leader], scene.leader.schedule,
                                                  scene.leader.autopilot_gain)
    psi = autopilot.frame(50.0, traj.poses[0, leader, 2])[0]
    c, s = math.cos(psi), math.sin(psi)
    for name, slot in scene.formation.shapes[0].slots.items():
        if name == "vessel0":
            continue
        rel = traj.poses[-1, traj.names.index(name), :2] - traj.poses[-1, leader, :2]
        body = np.array([c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1]])
        assert np.linalg.norm(body - slot) < 0.05, name
    summary = metrics.summarize(result)
    assert summary["shapes"][0]["name"] == "wedge" and summary["shapes"][0]["settle_time_s"] < 20
    assert summary["separation"]["close_approaches"] == 0 and summary["separation"]["min_distance_m"] > 0.4


def test_the_frame_is_relayed_down_a_chain_with_delay():
    """vessel2 hears only vessel1 (a chain): the leader's frame reaches vessel1 delayed by
    the broadcast delay, and vessel1 relays what it received."""
    def edit(d):
        d["simulation"]["duration_s"] = 1.0
        d["leader"]["segments"][0]["yaw_rate_deg_s"] = -10.0  # the frame turns: its instants differ
        d["network"] = {"delay_steps": 5}
        d["links"] = [{"follower": "vessel1", "neighbour": "vessel0", "weight": 1.0},
                      {"follower": "vessel2", "neighbour": "vessel1", "weight": 1.0}]
        d["formation"] = {"frame": "leader", "shapes": [
            {"start_s": 0.0, "slots_m": {"vessel1": [-1.0, 1.0], "vessel2": [-2.0, 2.0]}}]}
    scene = paper_scene(edit)
    network = simulation.network_controller(scene)
    q = np.array([[v.position[0], v.position[1], v.heading] for v in scene.vessels])
    v = np.zeros((3, 3))
    for k in range(12):
        network.step(k * 0.01, q, v)
    sent = network.sent()  # what each sent at instant 11
    autopilot = fm.control.leader.LeaderAutopilot(scene.models[0], scene.leader.schedule, scene.leader.autopilot_gain)
    np.testing.assert_allclose(sent["vessel0"].frame, autopilot.frame(0.11, q[0, 2]), rtol=0, atol=1e-15)
    # vessel1 heard, at instant 11, the leader's message of instant 11 - 5 = 6, and relays its frame
    np.testing.assert_allclose(sent["vessel1"].frame, autopilot.frame(0.06, q[0, 2]), rtol=0, atol=1e-15)
    assert sent["vessel1"].frame[1] != pytest.approx(sent["vessel0"].frame[1], abs=1e-9)


@pytest.mark.parametrize("edit, key, problem", [
    (lambda f: f.update(frame="body"), "formation.frame", "must be one of"),
    (lambda f: f.update(transition_s=-1.0), "formation.transition_s", "positive"),
    (lambda f: f["shapes"][0]["slots_m"].pop("vessel2"), "formation.shapes[0].slots_m", "missing vessel2"),
    (lambda f: f["shapes"][0]["slots_m"].update(vessel7=[0.0, 0.0]), "formation.shapes[0].slots_m.vessel7",
     "unknown vessel"),
    (lambda f: f["shapes"][0]["slots_m"].update(vessel0=[0.0, 0.0]), "formation.shapes[0].slots_m.vessel0",
     "by definition"),
    (lambda f: f["shapes"].append({"start_s": 0.0, "slots_m": {"vessel1": [0, 1], "vessel2": [0, 2]}}),
     "formation.shapes", "increasing"),
])
def test_bad_formation_keys_are_one_line(edit, key, problem):
    def scene_edit(d):
        for link in d["links"]:
            del link["offset_m"]
        d["formation"] = {"frame": "leader", "shapes": [
            {"start_s": 0.0, "slots_m": {"vessel1": [-1.0, 1.0], "vessel2": [-1.0, -1.0]}}]}
        edit(d["formation"])
    with pytest.raises(SceneError) as info:
        paper_scene(scene_edit)
    message = str(info.value)
    assert f": {key}: " in message and problem in message and "\n" not in message, message


def test_offsets_and_shapes_together_are_refused():
    def edit(d):
        d["formation"] = {"shapes": [{"start_s": 0.0, "slots_m": {"vessel1": [-1.0, 1.0], "vessel2": [-1.0, -1.0]}}]}
    with pytest.raises(SceneError, match=r"links\[0\]\.offset_m: the offsets come from \[formation\] shapes"):
        paper_scene(edit)


def test_separation_by_hand():
    """Two vessels approach, pass 0.1 m apart at t = 2 s and part: one close approach."""
    t = np.arange(5.0)
    poses = np.zeros((5, 2, 3))
    poses[:, 1, 0] = [2.0, 1.0, 0.1, 1.0, 2.0]
    traj = fm.Trajectory(("a", "b"), ("b",), t, poses, np.zeros((5, 2, 3)), np.zeros((5, 2, 2)), np.zeros((5, 1, 2)),
                         np.zeros((5, 1)), np.zeros((5, 2), bool), simulation.nearest_distances(poses))
    out = metrics.separation(traj, 0.5, 1.0)
    assert out["min_distance_m"] == pytest.approx(0.1) and out["time_s"] == 2.0 and out["pair"] == ["a", "b"]
    assert out["close_approaches"] == 1 and out["time_below_safety_s"] == 1.0
    np.testing.assert_allclose(traj.nearest_distance[:, 0], [2.0, 1.0, 0.1, 1.0, 2.0])


def test_generate_writes_leader_frame_fleets(tmp_path):
    from formation_mj.cli import main

    out = tmp_path / "fleet.toml"
    assert main(["generate", "--vessels", "5", "--frame", "leader", "--out", str(out)]) == 0
    scene = load_scene(out)
    assert scene.formation.frame == "leader" and len(scene.formation.shapes) == 1
    # the generated slots are the world slots of a leader heading north, seen from the leader
    from formation_mj.config.generate import FleetSpec, slots
    world = slots(FleetSpec(vessels=5))
    for k in range(1, 5):
        x, y = world[k]
        assert scene.formation.shapes[0].slots[f"v{k}"] == pytest.approx((y, -x))


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["native", "python"])
def test_hull_contacts_are_counted_as_collisions_when_collisions_are_on(engine):
    """Two followers given the same slot: with [mujoco] collisions their hulls touch, and
    both loops (C and Python) count it; with collisions off there is no count to give."""
    from helpers import HAS_COMPILER

    if engine == "native" and not HAS_COMPILER:
        pytest.skip("no C compiler")

    def edit(d):
        d["simulation"]["duration_s"] = 15.0
        d["mujoco"] = {"collisions": True}
        d["links"] = [{"follower": "vessel1", "neighbour": "vessel0", "weight": 1.0, "offset_m": [-1.0, -1.0]},
                      {"follower": "vessel2", "neighbour": "vessel0", "weight": 1.0, "offset_m": [-1.0, -1.0]}]
    scene = paper_scene(edit)
    runs = [simulation.run(scene, "mujoco", engine=engine),
            simulation.run(scene, "mujoco", engine=engine, controller=_PythonPaper)]
    for result in runs:
        sep = metrics.summarize(result)["separation"]
        assert sep["collisions"] >= 1 and sep["contact_time_s"] > 0 and sep["min_distance_m"] < 0.3
    assert runs[0].loop == ("native" if engine == "native" else "python")
    off = paper_scene(lambda d: (edit(d), d.pop("mujoco")))
    assert metrics.summarize(simulation.run(off, "mujoco", engine=engine))["separation"]["collisions"] is None


class _PythonPaper(fm.PaperLaw):
    """The paper's law in the Python loop."""


@pytest.mark.slow
@pytest.mark.parametrize("frame", ["world", "leader"])
def test_the_compiled_loop_runs_changing_formations_as_the_python_loop_does(frame):
    """C against Python for a shape change in either frame, with noise, loss and delay on
    the radio (which carries the frame)."""
    from helpers import HAS_COMPILER

    if not HAS_COMPILER:
        pytest.skip("no C compiler")

    def edit(d):
        d["simulation"]["duration_s"] = 12.0
        d["leader"]["segments"][0]["yaw_rate_deg_s"] = -6.0
        d["network"] = {"position_noise_m": 0.005, "velocity_noise_m_s": 0.005, "delay_steps": 3,
                        "loss_probability": 0.2}
        d["links"] = [{"follower": "vessel1", "neighbour": "vessel0", "weight": 1.0},  # a chain: vessel2 gets
                      {"follower": "vessel2", "neighbour": "vessel1", "weight": 1.0}]  # the frame relayed
        d["formation"] = {"frame": frame, "transition_s": 3.0, "shapes": [
            {"name": "triangle", "start_s": 0.0, "slots_m": {"vessel1": [-1.0, 1.0], "vessel2": [-1.0, -1.0]}},
            {"name": "column", "start_s": 4.0, "slots_m": {"vessel1": [-1.2, 0.0], "vessel2": [-2.4, 0.0]}}]}
    scene = paper_scene(edit)
    c_loop = simulation.run(scene, "mujoco", engine="native")
    py_loop = simulation.run(scene, "mujoco", engine="native", controller=_PythonPaper)
    assert (c_loop.loop, py_loop.loop) == ("native", "python")
    np.testing.assert_allclose(c_loop.trajectory.poses, py_loop.trajectory.poses, rtol=0, atol=1e-10)
    np.testing.assert_allclose(c_loop.trajectory.extras["z"], py_loop.trajectory.extras["z"], rtol=0, atol=1e-9)
    assert metrics.summarize(c_loop)["shapes"][1]["name"] == "column"
