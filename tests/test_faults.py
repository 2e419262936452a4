"""Faults for campaigns: ocean current, model mismatch, steps and gusts, network faults."""

import math

import numpy as np
import pytest

from formation_mj import simulation
from formation_mj.dynamics.disturbances import DisturbanceField, DisturbanceSpec
from formation_mj.plants.mujoco_plant import MujocoPlant
from formation_mj.config.specs import plant_spec
from helpers import paper_scene


def _drifting(d):
    """Every vessel at rest relative to a 0.1 m/s current from the south-west."""
    d["simulation"]["duration_s"] = 10.0
    d["current"] = {"velocity_m_s": [0.06, 0.08]}
    for vessel in d["vessels"]:
        h = math.radians(vessel["heading_deg"])
        vessel["velocity"] = [0.06 * math.cos(h) + 0.08 * math.sin(h), -0.06 * math.sin(h) + 0.08 * math.cos(h), 0.0]


@pytest.mark.parametrize("plant", ["model", "mujoco", "mujoco-fluid"])
def test_a_vessel_at_rest_in_the_water_drifts_with_the_current(plant):
    scene = paper_scene(_drifting)
    q0, _ = scene.initial_state()
    engine = simulation.make_plant(scene, plant)
    with engine:
        for _ in range(100):
            engine.advance(np.zeros((3, 2)), 0.1)
        q, v = engine.state()
    np.testing.assert_allclose(q[:, :2], q0[:, :2] + 10.0 * np.array([0.06, 0.08]), atol=1e-9)
    np.testing.assert_allclose(q[:, 2], q0[:, 2], atol=1e-12)


@pytest.mark.parametrize("plant", ["model", "mujoco"])
def test_a_vessel_at_rest_in_the_water_follows_a_sheared_oscillating_current(plant):
    """At rest relative to the water it stays so: p_dot = V0 + G p + A sin(2 pi t / T)."""
    from scipy.integrate import solve_ivp

    v0, g, a, period = np.array([0.05, 0.0]), np.array([[0.0, 0.02], [-0.01, 0.0]]), np.array([0.0, 0.04]), 7.0

    def edit(d):
        _drifting(d)
        d["current"] = {"velocity_m_s": v0.tolist(), "gradient_per_s": g.ravel().tolist(),
                        "amplitude_m_s": a.tolist(), "period_s": period}
        for vessel in d["vessels"]:
            h = math.radians(vessel["heading_deg"])
            world = v0 + g @ np.array(vessel["position_m"])
            vessel["velocity"] = [world[0] * math.cos(h) + world[1] * math.sin(h),
                                  -world[0] * math.sin(h) + world[1] * math.cos(h), 0.0]
    scene = paper_scene(edit)
    q0, _ = scene.initial_state()
    with simulation.make_plant(scene, plant) as engine:
        for _ in range(100):
            engine.advance(np.zeros((3, 2)), 0.1)
        q, _ = engine.state()
    for i in range(3):
        exact = solve_ivp(lambda t, p: v0 + g @ p + a * math.sin(2 * math.pi * t / period), (0, 10), q0[i, :2],
                          rtol=1e-12, atol=1e-12).y[:, -1]
        np.testing.assert_allclose(q[i, :2], exact, atol=1e-8)
    np.testing.assert_allclose(q[:, 2], q0[:, 2], atol=1e-9)


def test_mujoco_fluid_refuses_a_sheared_current():
    from formation_mj.errors import PlantError

    scene = paper_scene(lambda d: d.update(current={"gradient_per_s": [0.0, 0.01, 0.0, 0.0]}))
    with pytest.raises(PlantError, match="current.gradient_per_s"):
        simulation.make_plant(scene, "mujoco-fluid")


@pytest.mark.slow
def test_current_is_the_same_in_the_model_and_mujoco_plants():
    def edit(d):
        d["simulation"]["duration_s"] = 10.0
        d["current"] = {"velocity_m_s": [0.05, -0.03]}
    scene = paper_scene(edit)
    a, b = simulation.run(scene, "model").trajectory, simulation.run(scene, "mujoco").trajectory
    np.testing.assert_allclose(a.poses, b.poses, atol=1e-9)
    still = simulation.run(paper_scene(lambda d: d["simulation"].update(duration_s=10.0)), "model").trajectory
    assert np.max(np.abs(a.poses - still.poses)) > 0.05


def test_plant_scale_changes_the_plant_not_the_controller():
    def edit(d):
        d["vessels"][2]["plant_scale"] = {"m11": 2.0, "d11": 0.5}
    scene = paper_scene(edit)
    assert scene.models[2] == paper_scene().models[2]
    assert scene.plant_models[2].inertia.m11 == 2 * scene.models[2].inertia.m11
    assert scene.plant_models[2].damping.d11 == 0.5 * scene.models[2].damping.d11
    # the actuator delivers the nominal m11 * tau1: the heavier plant accelerates half as much
    q0, v0 = scene.initial_state()
    for plant in (simulation.make_plant(scene, "model"), MujocoPlant(plant_spec(scene))):
        with plant:
            plant.advance(np.array([[0, 0], [0, 0], [1.0, 0]]), 0.01)
            _, v = plant.state()
        assert v[2, 0] == pytest.approx(0.5 * 0.01, rel=2e-3)


def test_step_and_gust_disturbances_have_their_shape_and_bound():
    specs = (DisturbanceSpec("a", "x", "step", -0.2, start=3.0), DisturbanceSpec("a", "y", "gust", 0.3, start=1.0, duration=2.0))
    field = DisturbanceField(("a",), specs, seed=0)
    assert field(2.9)[0, 0] == 0.0 and field(3.0)[0, 0] == -0.2 and field(50.0)[0, 0] == -0.2
    assert field(0.99)[0, 1] == 0.0 and field(2.0)[0, 1] == pytest.approx(0.3) and field(3.01)[0, 1] == 0.0
    np.testing.assert_allclose(field.bounds, [[0.2, 0.3, 0.0]])


@pytest.mark.slow
@pytest.mark.parametrize("faults", [{"delay_steps": 10}, {"loss_probability": 0.5},
                                    {"position_noise_m": 0.01, "velocity_noise_m_s": 0.01}])
def test_network_faults_change_the_run_and_are_reproducible(faults):
    def edit(d):
        d["simulation"]["duration_s"] = 8.0
        d["network"] = faults
    clean = simulation.run(paper_scene(lambda d: d["simulation"].update(duration_s=8.0)), "model").trajectory
    runs = [simulation.run(paper_scene(edit), "model").trajectory for _ in range(2)]
    assert np.array_equal(runs[0].poses, runs[1].poses)
    assert np.max(np.abs(runs[0].poses - clean.poses)) > 1e-4


def test_broadcast_delay_uses_the_message_of_d_steps_ago():
    """With a delay the follower's reference velocity lags the leader's by exactly d periods."""
    def edit(d):
        d["simulation"]["duration_s"] = 12.0
        d["network"] = {"delay_steps": 25}
    scene = paper_scene(edit)
    controller = simulation.network_controller(scene)
    engine = simulation.make_plant(scene, "model")
    seen, sent = [], []
    with engine:
        for k in range(scene.simulation.control_steps):
            q, v = engine.state()
            tau = controller.step(k * 0.01, q, v)
            seen.append(controller.laws["vessel1"].last.reference.world_velocity)
            sent.append(controller.sent()["vessel0"].velocity)
            engine.advance(tau, 0.01)
    np.testing.assert_array_equal(np.array(seen)[25:], np.array(sent)[:-25])


def test_faults_are_reported_in_the_scene_errors():
    from formation_mj.config.scene import SceneError

    with pytest.raises(SceneError, match="network.loss_probability"):
        paper_scene(lambda d: d.update(network={"loss_probability": 1.0}))
    with pytest.raises(SceneError, match=r"vessels\[1\].plant_scale.m11"):
        paper_scene(lambda d: d["vessels"][1].update(plant_scale={"m11": -1.0}))
    with pytest.raises(SceneError, match="current.velocity_m_s"):
        paper_scene(lambda d: d.update(current={"velocity_m_s": [0.1]}))


def test_counter_based_draws_are_uniform_normal_and_independent_of_their_order():
    """draws.uniform over 20,000 keys: in [0, 1), mean 1/2, variance 1/12; draws.normal: mean
    0, variance 1, 4.5 % beyond 2 sigma; a key's draw does not depend on what was drawn before."""
    from formation_mj.control import draws

    u = np.array([draws.uniform(7, k, k % 13, 0) for k in range(20000)])
    n = np.array([draws.normal(7, k, 3, 1) for k in range(20000)])
    assert u.min() >= 0.0 and u.max() < 1.0
    assert abs(u.mean() - 0.5) < 0.01 and abs(u.var() - 1 / 12) < 0.003
    assert abs(n.mean()) < 0.03 and abs(n.var() - 1.0) < 0.04 and abs(np.mean(np.abs(n) > 2) - 0.0455) < 0.006
    assert abs(np.corrcoef(u[:-1], u[1:])[0, 1]) < 0.03  # neighbouring instants
    assert draws.uniform(7, 5, 2, 0) == draws.uniform(7, 5, 2, 0) != draws.uniform(8, 5, 2, 0)
    assert len({draws.uniform(7, 5, 2, c) for c in range(9)}) == 9  # components of one key differ
