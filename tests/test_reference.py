"""Broadcast derivatives, the feasible reference (12)-(13) and its low-speed treatment."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from formation_mj.control.broadcast import make_broadcast
from formation_mj.control.reference import ReferenceOptions, ReferenceSingularity, feasible_motion, turning_limit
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
        v_bar, omega, v_dot, omega_dot, active, residual = motion(t)
        vy_fd = (motion(t + h)[0][1] - motion(t - h)[0][1]) / (2 * h)
        vx_fd = (motion(t + h)[0][0] - motion(t - h)[0][0]) / (2 * h)
        omega_fd = (motion(t + h)[1] - motion(t - h)[1]) / (2 * h)
        f_y = -m.m11 / m.m22 * v_bar[0] * omega + model.sway_damping(v_bar[1])
        assert vy_fd == pytest.approx(f_y, abs=1e-7)
        assert v_dot[1] == pytest.approx(vy_fd, abs=1e-7)
        assert v_dot[0] == pytest.approx(vx_fd, abs=1e-7)
        assert omega_dot == pytest.approx(omega_fd, rel=1e-5, abs=1e-8)
        assert not active and abs(residual) < 1e-12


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
    v_bar, omega, _, omega_dot, active, residual = motion(0.5)
    assert active
    assert omega_dot == pytest.approx((motion(0.5 + h)[1] - motion(0.5 - h)[1]) / (2 * h), rel=1e-6)
    # the residual is what the reference's sway acceleration asks beyond the hull's sway dynamics (12)
    vy_fd = (motion(0.5 + h)[0][1] - motion(0.5 - h)[0][1]) / (2 * h)
    hull = -POWER.eta * v_bar[0] * omega + POWER.sway_damping(v_bar[1])
    assert abs(residual) > 1e-4
    assert residual == pytest.approx(vy_fd - hull, rel=1e-6)


def test_literal_reference_reports_zero_surge_speed():
    with pytest.raises(ReferenceSingularity, match="vx_bar is exactly zero"):
        feasible_motion(LINEAR, ReferenceOptions(low_speed="literal"), 0.0, np.zeros(2), np.array([0.0, 1.0]), np.zeros(2))


def test_regularized_reference_is_finite_at_rest():
    out = feasible_motion(LINEAR, ReferenceOptions(), 0.0, np.zeros(2), np.array([0.0, 1.0]), np.zeros(2))
    assert all(np.all(np.isfinite(x)) for x in out[:4])
    assert out[1] == 0.0 and out[4]


@pytest.mark.parametrize("model", [LINEAR, POWER], ids=["linear", "power"])
def test_bounded_reference_yaw_rate_is_bounded_at_low_speed(model):
    """At low speed |omega_bar| <= (W/2) sqrt(u e^u / (u + e^-u)), u = (vx_bar/sigma)^2, whatever
    the neighbours broadcast (AM-GM on its denominator): W/2 at rest, 0.71 W up to sigma."""
    rng = np.random.default_rng(7)
    sigma, w = 0.05, 0.8
    opts = ReferenceOptions(low_speed="bounded", speed_scale=sigma, max_yaw_rate=w)
    worst_slow = 0.0
    for _ in range(4000):
        vel, acc, jerk = rng.normal(scale=[0.05, 5.0, 50.0])[:, None] * rng.normal(size=(3, 2))
        v_bar, omega, v_dot, omega_dot, _, _ = feasible_motion(model, opts, rng.uniform(-4, 4), vel, acc, jerk)
        assert np.all(np.isfinite(v_dot)) and math.isfinite(omega_dot)
        u = (v_bar[0] / sigma) ** 2
        assert abs(omega) <= 0.5 * w * math.sqrt(u * math.exp(u) / (u + math.exp(-u))) * (1 + 1e-12) + 1e-15
        if u <= 1.0:
            worst_slow = max(worst_slow, abs(omega))
    assert 0.3 < worst_slow <= 0.71 * w
    at_rest = feasible_motion(model, opts, 0.3, np.zeros(2), np.array([0.0, 3.0 * w]), np.zeros(2))
    assert abs(at_rest[1]) == 0.0 and at_rest[4]


@pytest.mark.parametrize("model", [LINEAR, POWER], ids=["linear", "power"])
@pytest.mark.parametrize("max_yaw_rate", [1.0, 3.0])
def test_bounded_reference_obeys_12_exactly_on_a_3_m_turn_at_1_5_m_s(model, max_yaw_rate):
    """Issue 19: above the low-speed region the treatment leaves (12) exact wherever the
    hull can turn as asked: here 0.5 rad/s once the reference heading's transient from
    the bow's heading (up to 1.7 rad/s) has passed, within 0.75 W."""
    radius, speed = 3.0, 1.5
    w = speed / radius

    def circle(t):
        c, s = math.cos(w * t), math.sin(w * t)
        return (speed * np.array([-s, c]), speed * w * np.array([-c, -s]), speed * w * w * np.array([s, -c]))

    bounded = ReferenceOptions(low_speed="bounded", speed_scale=0.05, max_yaw_rate=max_yaw_rate)
    literal = ReferenceOptions(low_speed="literal")
    sol = solve_ivp(lambda t, th: [feasible_motion(model, bounded, th[0], *circle(t))[1]], (0, 20),
                    [math.pi / 2], method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    for t in np.linspace(10 if max_yaw_rate < 2.0 else 0, 20, 41):
        ours = feasible_motion(model, bounded, sol.sol(t)[0], *circle(t))
        exact = feasible_motion(model, literal, sol.sol(t)[0], *circle(t))
        assert ours[0][0] > 1.0 and not ours[4]
        assert abs(ours[5]) <= 1e-14 * max(1.0, abs(exact[1]))
        assert ours[1] == pytest.approx(exact[1], rel=1e-14, abs=1e-15)
        assert ours[3] == pytest.approx(exact[3], rel=1e-12, abs=1e-14)


def test_turning_limit_keeps_rates_below_its_knee_and_is_smooth_and_bounded_beyond():
    limit = 0.8
    for rate in (-0.6, -0.1, 0.0, 0.25, 0.6):
        assert turning_limit(rate, limit) == (rate, 1.0)
    rates = np.linspace(-20.0, 20.0, 40001)
    values = np.array([turning_limit(r, limit)[0] for r in rates])
    slopes = np.array([turning_limit(r, limit)[1] for r in rates])
    assert np.all(np.abs(values) <= limit) and np.all(np.abs(values) <= np.abs(rates) + 1e-15)
    assert np.all(np.diff(values) >= 0) and np.all(np.diff(values)[np.abs(rates[1:]) < 2.0] > 0)  # monotone
    np.testing.assert_allclose(np.gradient(values, rates), slopes, atol=5e-5)  # central differences, h = 1 mrad/s
    second = np.gradient(slopes, rates)  # C^2: the slope's derivative is continuous at the knee, 0.75 limit
    edge = np.argmin(np.abs(rates - 0.6))
    assert abs(second[edge + 3]) < 0.5 and abs(second[edge - 3]) < 1e-12  # a jump would be ~ 1 / (0.25 limit) = 5


def test_bounded_reference_is_bounded_by_the_turning_limit_at_any_speed():
    opts = ReferenceOptions(low_speed="bounded", speed_scale=0.05, max_yaw_rate=0.2)
    literal = ReferenceOptions(low_speed="literal")
    for speed in (0.5, 1.5, 5.0):  # a 3 m turn at each speed: 0.17 to 1.7 rad/s asked
        w = speed / 3.0
        args = (0.0, np.array([speed, 0.0]), np.array([0.0, speed * w]), np.array([-speed * w * w, 0.0]))
        ours, exact = feasible_motion(POWER, opts, *args), feasible_motion(POWER, literal, *args)
        assert abs(ours[1]) <= 0.2 and abs(ours[1]) <= abs(exact[1])
        assert ours[4] and abs(exact[1]) > 0.15  # active: the limit bends what (12) asks
        assert (abs(ours[5]) > 1e-6) == ours[4]


def test_bounded_reference_is_the_feasible_one_under_way():
    """Above a few sigma the bounded treatment is (12) itself, to a relative
    exp(-(vx/sigma)^2) (sigma^2/vx^2 + (omega/W)^2); below it changes omega_bar."""
    opts = ReferenceOptions(low_speed="bounded", speed_scale=0.05, max_yaw_rate=1.0)
    literal = ReferenceOptions(low_speed="literal")
    for speed in (0.1, 0.15, 0.2, 0.3):
        args = (0.0, np.array([speed, 0.01]), np.array([0.01, -0.005]), np.array([0.001, 0.002]))
        ours, exact = feasible_motion(POWER, opts, *args), feasible_motion(POWER, literal, *args)
        u = (ours[0][0] / 0.05) ** 2
        bound = math.exp(-u) * (1 / u + exact[1] ** 2)
        assert abs(ours[1] - exact[1]) <= 1.01 * bound * abs(exact[1]) + 1e-15
        assert ours[4] == (bound > 0.01)
    at_rest = feasible_motion(LINEAR, opts, 0.0, np.zeros(2), np.array([0.0, 1.0]), np.zeros(2))
    assert at_rest[1] == 0.0 and at_rest[4] and abs(at_rest[3]) < math.inf
