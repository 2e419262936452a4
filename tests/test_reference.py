"""Broadcast derivatives, the feasible reference (12)-(13) and its low-speed treatment."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from formation_mj.control.broadcast import make_broadcast
from formation_mj.control.reference import ReferenceOptions, ReferenceSingularity, feasible_motion
from formation_mj.dynamics.vessel import derivative
from test_vessel import LINEAR, POWER


@pytest.mark.parametrize("model", [LINEAR, POWER], ids=["linear", "power"])
def test_broadcast_acceleration_and_jerk_match_the_held_input_trajectory(model):
    """Derivatives of the world position of a vessel whose input is held, by finite differences."""
    x0 = np.array([0.5, -1.0, 0.7, 0.4, -0.05, 0.3])
    tau = np.array([0.8, -0.6])
    sol = solve_ivp(lambda t, x: derivative(t, x, tau, model), (0, 0.2), x0, method="DOP853",
                    rtol=1e-13, atol=1e-13, dense_output=True)
    msg = make_broadcast(model, x0[2], x0[3:], tau)
    h = 1e-3  # one-sided (the input is only held from t = 0): 4th-order forward differences
    p = np.array([sol.sol(k * h)[:2] for k in range(6)])
    accel = (45 * p[0] - 154 * p[1] + 214 * p[2] - 156 * p[3] + 61 * p[4] - 10 * p[5]) / (12 * h**2)
    jerk = (-17 * p[0] + 71 * p[1] - 118 * p[2] + 98 * p[3] - 41 * p[4] + 7 * p[5]) / (4 * h**3)
    c, s = math.cos(x0[2]), math.sin(x0[2])
    np.testing.assert_allclose(msg.velocity, [c * 0.4 + s * 0.05, s * 0.4 - c * 0.05], rtol=1e-14)
    np.testing.assert_allclose(msg.acceleration, accel, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(msg.jerk, jerk, rtol=1e-3, atol=1e-4)
    assert msg.heading == x0[2]


def _curve(t):
    """A smooth reference position p_bar(t) with its first three derivatives (a loop at ~0.4 m/s)."""
    w = 0.15
    p = np.array([3 * math.sin(w * t) + 0.2 * t, 2 * (1 - math.cos(w * t)) + 0.1 * t])
    d1 = np.array([3 * w * math.cos(w * t) + 0.2, 2 * w * math.sin(w * t) + 0.1])
    d2 = np.array([-3 * w**2 * math.sin(w * t), 2 * w**2 * math.cos(w * t)])
    d3 = np.array([-3 * w**3 * math.cos(w * t), -2 * w**3 * math.sin(w * t)])
    return p, d1, d2, d3


@pytest.mark.parametrize("model", [LINEAR, POWER], ids=["linear", "power"])
def test_reference_heading_makes_the_virtual_vessel_obey_12(model):
    """Integrate theta_bar; then vy_bar from (13) must satisfy vy_bar_dot = f_y(v_bar) (12),
    and omega_bar_dot must be the derivative of omega_bar (both by finite differences)."""
    opts = ReferenceOptions(low_speed="literal")
    sol = solve_ivp(lambda t, th: [feasible_motion(model, opts, th[0], *_curve(t)[1:])[1]], (0, 30), [0.4],
                    method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)

    def motion(t):
        return feasible_motion(model, opts, sol.sol(t)[0], *_curve(t)[1:])

    m = model.inertia
    for t in np.linspace(1, 29, 8):
        h = 1e-4
        v_bar, omega, v_dot, omega_dot, active = motion(t)
        vy_fd = (motion(t + h)[0][1] - motion(t - h)[0][1]) / (2 * h)
        vx_fd = (motion(t + h)[0][0] - motion(t - h)[0][0]) / (2 * h)
        omega_fd = (motion(t + h)[1] - motion(t - h)[1]) / (2 * h)
        f_y = -m.m11 / m.m22 * v_bar[0] * omega + model.sway_damping(v_bar[1])
        assert vy_fd == pytest.approx(f_y, abs=1e-7)
        assert v_dot[1] == pytest.approx(vy_fd, abs=1e-7)
        assert v_dot[0] == pytest.approx(vx_fd, abs=1e-7)
        assert omega_dot == pytest.approx(omega_fd, rel=1e-5, abs=1e-8)
        assert not active


@pytest.mark.parametrize("low_speed", ["regularized", "bounded"])
def test_low_speed_rate_is_the_exact_derivative_at_low_speed(low_speed):
    opts = ReferenceOptions(low_speed=low_speed, speed_scale=0.05, max_yaw_rate=0.7)
    heading = 0.3

    def at(t):  # reference crawling at ~1 cm/s, accelerating sideways
        vel = np.array([0.01 * math.cos(t), 0.02 * t])
        acc = np.array([-0.01 * math.sin(t), 0.02])
        jerk = np.array([-0.01 * math.cos(t), 0.0])
        return vel, acc, jerk

    sol = solve_ivp(lambda t, th: [feasible_motion(POWER, opts, th[0], *at(t))[1]], (0, 1), [heading],
                    method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    motion = lambda t: feasible_motion(POWER, opts, sol.sol(t)[0], *at(t))  # noqa: E731
    h = 1e-5
    _, omega, _, omega_dot, active = motion(0.5)
    assert active
    assert omega_dot == pytest.approx((motion(0.5 + h)[1] - motion(0.5 - h)[1]) / (2 * h), rel=1e-6)


def test_literal_reference_reports_zero_surge_speed():
    with pytest.raises(ReferenceSingularity, match="vx_bar is exactly zero"):
        feasible_motion(LINEAR, ReferenceOptions(low_speed="literal"), 0.0, np.zeros(2), np.array([0.0, 1.0]), np.zeros(2))


def test_regularized_reference_is_finite_at_rest():
    out = feasible_motion(LINEAR, ReferenceOptions(), 0.0, np.zeros(2), np.array([0.0, 1.0]), np.zeros(2))
    assert all(np.all(np.isfinite(x)) for x in out[:4])
    assert out[1] == 0.0 and out[4]


@pytest.mark.parametrize("model", [LINEAR, POWER], ids=["linear", "power"])
def test_bounded_reference_yaw_rate_never_exceeds_half_its_bound(model):
    """|omega_bar| <= W / 2 whatever the neighbours broadcast (AM-GM on its denominator)."""
    rng = np.random.default_rng(7)
    opts = ReferenceOptions(low_speed="bounded", speed_scale=0.05, max_yaw_rate=0.8)
    worst = 0.0
    for _ in range(2000):
        vel, acc, jerk = rng.normal(scale=[0.3, 5.0, 50.0])[:, None] * rng.normal(size=(3, 2))
        _, omega, v_dot, omega_dot, _ = feasible_motion(model, opts, rng.uniform(-4, 4), vel, acc, jerk)
        assert np.all(np.isfinite(v_dot)) and math.isfinite(omega_dot)
        worst = max(worst, abs(omega))
    assert 0.3 < worst <= 0.4 + 1e-12


def test_bounded_reference_is_the_feasible_one_under_way():
    """Above a few sigma and well under W, the bounded treatment is (12) itself."""
    opts = ReferenceOptions(low_speed="bounded", speed_scale=0.05, max_yaw_rate=1.0)
    literal = ReferenceOptions(low_speed="literal")
    args = (0.2, np.array([0.3, 0.1]), np.array([0.01, -0.02]), np.array([0.001, 0.002]))
    ours, exact = feasible_motion(POWER, opts, *args), feasible_motion(POWER, literal, *args)
    assert abs(exact[1]) < 0.1
    assert ours[1] == pytest.approx(exact[1], rel=2 * exact[1] ** 2)  # (omega_bar / W)^2
    assert not ours[4]
    at_rest = feasible_motion(LINEAR, opts, 0.0, np.zeros(2), np.array([0.0, 1.0]), np.zeros(2))
    assert at_rest[1] == 0.0 and at_rest[4] and abs(at_rest[3]) < math.inf
