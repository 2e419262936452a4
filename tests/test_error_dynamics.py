"""The reduced error dynamics (20) and the Lyapunov derivative (26) along simulated trajectories."""

import numpy as np
import pytest

from formation_mj import simulation
from formation_mj.control.controller import yaw_target
from helpers import HeldInputNetwork, paper_scene


def _disturbed(data):
    data["simulation"]["duration_s"] = 4.0
    data["disturbances"] = [
        {"vessel": "vessel2", "axis": "x", "kind": "sinusoid", "bound": 0.05, "frequency_hz": 0.7},
        {"vessel": "vessel2", "axis": "y", "kind": "sinusoid", "bound": 0.04, "frequency_hz": 1.3, "phase_deg": 30.0},
        {"vessel": "vessel2", "axis": "yaw", "kind": "random", "bound": 0.1, "frequency_hz": 2.0},
    ]


def _derivative(f, t, h):
    """Fourth-order central difference of f at t."""
    return (-f(t + 2 * h) + 8 * f(t + h) - 8 * f(t - h) + f(t - 2 * h)) / (12 * h)


def _network_at(scene, traj, k):
    theta_bar = {name: traj.references[k, i, 2] for i, name in enumerate(traj.followers)}
    return HeldInputNetwork(scene, traj.time[k], traj.poses[k], traj.velocities[k], theta_bar, traj.inputs[k])


@pytest.fixture(scope="module")
def disturbed_run():
    scene = paper_scene(_disturbed)
    return scene, simulation.run(scene, "model").trajectory


@pytest.mark.parametrize("k", [0, 37, 150, 399])
@pytest.mark.parametrize("follower", ["vessel1", "vessel2"])
def test_reduced_error_dynamics_20_hold_by_finite_differences(disturbed_run, follower, k):
    """z_dot = [w z2, -w z1, 0] + [u1, Psi, u2] + delta, with u = tau - drift from (18)-(19).

    Fourth-order central differences of z with a 1e-4 s step: truncation ~1e-17 |z^(5)|,
    round-off ~1e-13/1e-4; the tolerance is 1e-6 relative to the size of z_dot.
    """
    scene, traj = disturbed_run
    net = _network_at(scene, traj, k)
    i = scene.names.index(follower)
    t = traj.time[k] + 0.5 * scene.simulation.control_period
    h = 1e-4
    z_dot_numeric = _derivative(lambda s: net.at(s, follower)[0], t, h)
    z, psi, drift, v, _ = net.at(t, follower)
    u = traj.inputs[k, i] - drift
    delta = net.field(t)[i]
    w = v[2]
    z_dot_formula = np.array([w * z[1] + u[0] + delta[0], -w * z[0] + psi + delta[1], u[1] + delta[2]])
    scale = max(1.0, np.max(np.abs(z_dot_formula)))
    np.testing.assert_allclose(z_dot_numeric, z_dot_formula, atol=1e-6 * scale)
    if follower == "vessel2":
        assert np.max(np.abs(delta)) > 0  # the disturbance term is exercised


def test_reduced_error_dynamics_hold_for_unequal_lambdas(disturbed_run):
    """lambda1 != lambda2: J Lambda != Lambda J, the general form (docs/math-notes.md) is needed."""
    def edit(data):
        _disturbed(data)
        data["simulation"]["duration_s"] = 1.0
        data["controller"]["lambda1"], data["controller"]["lambda2"] = 1.5, 3.0
    scene = paper_scene(edit)
    traj = simulation.run(scene, "model").trajectory
    for k in (5, 60):
        net = _network_at(scene, traj, k)
        t, h = traj.time[k] + 0.005, 1e-4
        z_dot = _derivative(lambda s: net.at(s, "vessel2")[0], t, h)
        z, psi, drift, v, _ = net.at(t, "vessel2")
        u = traj.inputs[k, 2] - drift
        d = net.field(t)[2]
        expected = [v[2] * z[1] + u[0] + d[0], -v[2] * z[0] + psi + d[1], u[1] + d[2]]
        np.testing.assert_allclose(z_dot, expected, atol=1e-6 * max(1.0, np.max(np.abs(expected))))


def test_lyapunov_derivative_26_under_the_literal_law():
    """V_dot = -k1 z1^2 - (k3/k2) z3^2 just after each control instant, wherever |z3| > 0.05.

    One-sided second-order differences over 1e-5 s: truncation ~1e-10 |V'''|, round-off
    ~1e-13/1e-5; the tolerance is 1e-5 relative to |V_dot|.
    """
    def edit(data):
        data["simulation"]["duration_s"] = 6.0
        data["controller"]["yaw_law"] = "literal"
    scene = paper_scene(edit)
    g = scene.gains
    traj = simulation.run(scene, "model").trajectory
    checked = 0
    for f, name in enumerate(traj.followers):
        for k in range(0, len(traj.time) - 1, 23):
            if abs(traj.z[k, f, 2]) < 0.05:
                continue
            net = _network_at(scene, traj, k)
            h = 1e-5
            V = [
                0.5 * (z[0] ** 2 + z[1] ** 2 + z[2] ** 2 / g.k2)
                for z in (net.at(traj.time[k] + m * h, name)[0] for m in range(3))
            ]
            v_dot = (-3 * V[0] + 4 * V[1] - V[2]) / (2 * h)
            z = traj.z[k, f]
            expected = -g.k1 * z[0] ** 2 - g.k3 / g.k2 * z[2] ** 2
            assert v_dot == pytest.approx(expected, rel=1e-5, abs=1e-9)
            checked += 1
    assert checked >= 10


def _distinct_gains(data):
    """Every gain different, so that a swapped pair cannot cancel out."""
    data["simulation"]["duration_s"] = 4.0
    data["controller"].update(lambda1=1.7, lambda2=2.3, lambda3=2.9, k1=3.1, k2=0.8, k3=1.3, yaw_law="backstepping",
                              sway_gain=0.9, slope_scale=0.07, target_bound=1.2, target_filter_s=0.25)
    data["vessels"][1]["position_m"] = [-3.0, 1.5]  # a start far enough off to keep the target busy
    data["vessels"][1]["heading_deg"] = -120.0


def _backstepping_identity_holds(scene, first: int, stride: int) -> int:
    """Check V' = -k1 z1^2 - (k3/k2) z3~^2 + z2 (Psi0 + b alpha_f), z3~ = z3 - alpha_f, just
    after control instants ``first, first + stride, ...`` of a 2 s closed loop on the model
    plant; returns how many (follower, instant) pairs were checked.

    The loop is run here to read alpha_f; alpha_f moves linearly over the period at the
    held rate (alpha - alpha_f)/T, as u2 assumes. Differences as for (26).
    """
    g, period = scene.gains, scene.simulation.control_period
    controller = simulation.network_controller(scene)
    records = []
    with simulation.make_plant(scene, "model") as plant:
        for k in range(int(round(2.0 / period))):
            q, v = plant.state()
            tau = controller.step(k * period, q, v)
            records.append((k * period, q, v, tau, {name: law.last for name, law in controller.laws.items()}))
            plant.advance(tau, period)
    checked = 0
    for k in range(first, len(records), stride):
        t, q, v, tau, outputs = records[k]
        net = HeldInputNetwork(scene, t, q, v, {n: o.reference.heading for n, o in outputs.items()}, tau)
        for name, o in outputs.items():
            i = scene.names.index(name)
            alpha, b = yaw_target(scene.models[i], g, v[i, 0], o.z, o.psi)
            rate = (alpha - o.target) / g.target_filter
            h = 1e-5

            def V(m):
                z = net.at(t + m * h, name)[0]
                return 0.5 * (z[0] ** 2 + z[1] ** 2 + (z[2] - (o.target + m * h * rate)) ** 2 / g.k2)

            v_dot = (-3 * V(0) + 4 * V(1) - V(2)) / (2 * h)
            z = o.z
            psi0 = o.psi - b * z[2]
            expected = -g.k1 * z[0] ** 2 - g.k3 / g.k2 * (z[2] - o.target) ** 2 + z[1] * (psi0 + b * o.target)
            assert v_dot == pytest.approx(expected, rel=1e-5, abs=1e-8)
            checked += 1
    return checked


def test_lyapunov_derivative_under_the_backstepping_law():
    """The backstepping law's identity (controller docstring) with every gain distinct."""
    assert _backstepping_identity_holds(paper_scene(_distinct_gains), 0, 13) >= 20


def _changing_formation(frame):
    """Distinct gains, disturbed, and a shape change in ``frame`` under way during the
    checked instants, so every offset derivative d', d'', d''' is non-zero."""
    def edit(data):
        _distinct_gains(data)
        _disturbed(data)
        data["simulation"]["duration_s"] = 3.0
        data["leader"]["segments"][0]["yaw_rate_deg_s"] = -8.0  # the leader turns: the frame rotates
        for link in data["links"]:
            del link["offset_m"]
        data["formation"] = {"frame": frame, "transition_s": 2.0, "shapes": [
            {"name": "triangle", "start_s": 0.0, "slots_m": {"vessel1": [-1.0, 1.0], "vessel2": [-1.0, -1.0]}},
            {"name": "column", "start_s": 0.5, "slots_m": {"vessel1": [-1.2, 0.0], "vessel2": [-2.4, 0.0]}}]}
    return edit


@pytest.mark.slow
@pytest.mark.parametrize("frame", ["world", "leader"])
@pytest.mark.parametrize("k", [80, 140, 230])
def test_reduced_error_dynamics_20_hold_with_time_varying_offsets(frame, k):
    """(20) along the closed loop while the offsets change (Remark 2): the reference's
    derivatives include d', d'' and d''' of the blended, rotating offsets."""
    scene = paper_scene(_changing_formation(frame))
    traj = simulation.run(scene, "model").trajectory
    net = _network_at(scene, traj, k)
    t, h = traj.time[k] + 0.5 * scene.simulation.control_period, 1e-4
    for name in traj.followers:
        i = scene.names.index(name)
        z_dot = _derivative(lambda s: net.at(s, name)[0], t, h)
        z, psi, drift, v, _ = net.at(t, name)
        u = traj.inputs[k, i] - drift
        d = net.field(t)[i]
        expected = [v[2] * z[1] + u[0] + d[0], -v[2] * z[0] + psi + d[1], u[1] + d[2]]
        np.testing.assert_allclose(z_dot, expected, atol=1e-6 * max(1.0, np.max(np.abs(expected))))


@pytest.mark.parametrize("frame", ["world", "leader"])
def test_lyapunov_identity_of_the_backstepping_law_with_time_varying_offsets(frame):
    """The same identity with a shape change under way, without disturbances (the identity
    is for the undisturbed (20))."""
    def edit(data):
        _changing_formation(frame)(data)
        data.pop("disturbances")
    assert _backstepping_identity_holds(paper_scene(edit), 60, 29) >= 6
