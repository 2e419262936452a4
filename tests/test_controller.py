"""Controller properties that hold whatever the plant: translation invariance, guards, ε."""

import math

import numpy as np
import pytest

from formation_mj import simulation
from formation_mj.control.controller import ControllerSingularity, FollowerController, Gains, yaw_target
from formation_mj.control.reference import ReferenceOptions
from formation_mj.control.topology import Link
from formation_mj.dynamics.vessel import ParameterError
from helpers import paper_scene
from test_vessel import LINEAR, POWER


def _state(scene, shift=(0.0, 0.0)):
    q0, v0 = scene.initial_state()
    rng = np.random.default_rng(3)
    q = q0 + rng.normal(scale=0.3, size=q0.shape)
    q[:, :2] += shift
    v = rng.normal(scale=0.2, size=v0.shape)
    return q, v


def test_translating_every_vessel_leaves_every_input_unchanged():
    scene = paper_scene()
    inputs = []
    for shift in [(0.0, 0.0), (1234.5, -987.25)]:
        controller = simulation.network_controller(scene)
        q, v = _state(scene, shift)
        inputs.append([controller.step(0.0, q, v) for _ in range(3)])
    # relative positions differ only by the round-off of the shift (~1e-13 m)
    np.testing.assert_allclose(inputs[0], inputs[1], rtol=0, atol=1e-9)


def test_translated_scene_gives_the_same_closed_loop_inputs():
    def shifted(data):
        data["simulation"]["duration_s"] = 3.0
        for vessel in data["vessels"]:
            vessel["position_m"] = [vessel["position_m"][0] + 50.0, vessel["position_m"][1] - 20.0]
    base = simulation.run(paper_scene(lambda d: d["simulation"].update(duration_s=3.0)), "model").trajectory
    moved = simulation.run(paper_scene(shifted), "model").trajectory
    np.testing.assert_allclose(moved.inputs, base.inputs, rtol=0, atol=1e-8)
    np.testing.assert_allclose(moved.poses[..., :2] - [50.0, -20.0], base.poses[..., :2], atol=1e-9)


def test_controller_cannot_read_global_position():
    """The step signature takes own heading and velocity, relative positions, messages and
    the offsets of its own formation schedule only."""
    import inspect

    params = list(inspect.signature(FollowerController.step).parameters)
    assert params == ["self", "heading", "v", "relative_positions", "messages", "offsets"]


def _single(epsilon, ratio_bound=0.0, gain_bound=0.0, law="bounded"):
    link = (Link("f", "l", 1.0, (0.0, 0.0)),)
    gains = Gains(yaw_law=law, epsilon=epsilon, psi_ratio_bound=ratio_bound, yaw_gain_bound=gain_bound)
    return FollowerController(LINEAR, link, gains, ReferenceOptions(), 0.01)


@pytest.mark.parametrize("law", ["literal", "bounded"])
def test_literal_law_reports_division_by_zero_z3(law):
    """The literal law, and the bounded form with every regulariser 0, divide by z3."""
    ctrl = _single(0.0, law=law)
    with pytest.raises(ControllerSingularity, match="z3 = 0"):
        ctrl.yaw_feedback(np.array([0.1, 0.5, 0.0]), psi=0.2)
    assert ctrl.yaw_feedback(np.array([0.1, 0.0, 0.0]), psi=0.2) == 0.0


@pytest.mark.parametrize("epsilon", [1e-3, 0.1])
def test_regularised_yaw_feedback_is_bounded_and_literal_far_from_zero(epsilon):
    ctrl, literal = _single(epsilon), _single(0.0)
    z2, psi = 0.5, 0.2
    bound = ctrl.gains.k2 * abs(psi * z2) / (2 * epsilon)
    for z3 in np.linspace(-1, 1, 401):
        u2 = ctrl.yaw_feedback(np.array([0.0, z2, z3]), psi)
        assert abs(u2 + ctrl.gains.k3 * z3) <= bound * (1 + 1e-12)
    far = 100 * epsilon
    assert ctrl.yaw_feedback(np.array([0, z2, far]), psi) == pytest.approx(
        literal.yaw_feedback(np.array([0, z2, far]), psi), rel=1e-3)


@pytest.mark.parametrize("bound", [0.5, 5.0])
def test_ratio_bounded_yaw_feedback_keeps_the_coupling_at_every_scale(bound):
    """|Psi/z3| << M: literal law however small z3 is; z3 -> 0 with Psi != 0: bounded by M/2."""
    ctrl, literal = _single(0.0, bound), _single(0.0)
    z2, ratio = 0.4, 0.01 * bound
    for z3 in [1e-12, 1e-6, 1e-2, -0.3]:
        z = np.array([0.0, z2, z3])
        assert ctrl.yaw_feedback(z, ratio * z3) == pytest.approx(literal.yaw_feedback(z, ratio * z3), rel=2e-4)
    for z3 in np.linspace(-1e-3, 1e-3, 201):
        u2 = ctrl.yaw_feedback(np.array([0.0, z2, z3]), psi=0.3)
        assert abs(u2 + ctrl.gains.k3 * z3) <= ctrl.gains.k2 * z2 * bound / 2 * (1 + 1e-12)
    assert ctrl.yaw_feedback(np.array([0.0, z2, 0.0]), psi=0.3) == 0.0


@pytest.mark.parametrize("scale", [1e-9, 1e-3, 1.0])
def test_gain_bound_limits_the_local_gain_at_every_scale(scale):
    """|d(u2 + k3 z3)/d z3| <= G at z3 = 0 however small Psi is, for any common scale of
    (z2, z3, Psi); without G the gain k2 M^2 z2/Psi is unbounded as Psi -> 0."""
    bound, gain_bound = 0.5, 50.0
    bounded, unbounded = _single(0.0, bound, gain_bound), _single(0.0, bound)
    z2 = 0.03 * scale
    h = 1e-6 * scale
    for psi in np.array([1e-1, 1e-3, 1e-5, 1e-7]) * scale:
        def slope(ctrl):
            term = [ctrl.yaw_feedback(np.array([0.0, z2, s]), psi) + ctrl.gains.k3 * s for s in (-h, h)]
            return abs(term[1] - term[0]) / (2 * h)
        assert slope(bounded) <= gain_bound * (1 + 1e-6)
    assert slope(unbounded) > 1e3


def test_literal_law_ignores_the_regularisers():
    literal = _single(0.1, 0.5, 50.0, law="literal")
    z = np.array([0.0, 0.5, 0.02])
    assert literal.yaw_feedback(z, 0.2) == pytest.approx(-1.0 * 0.02 - 1.0 * 0.2 * 0.5 / 0.02, rel=1e-15)


@pytest.mark.parametrize("model", [LINEAR, POWER], ids=["linear", "power"])
def test_backstepping_target_is_bounded_and_steers_z2(model):
    """|alpha| <= A everywhere (no division can reach zero: b = 0, z3 = 0, Psi = 0 included);
    where |b| >> beta and the bound is far, Psi0 + b alpha = -c z2 (the design equation)."""
    gains = Gains(sway_gain=0.7, slope_scale=0.03, target_bound=1.3)
    rng = np.random.default_rng(11)
    for vx, z2, z3, psi in rng.normal(scale=[1.0, 3.0, 3.0, 5.0], size=(500, 4)):
        alpha, b = yaw_target(model, gains, vx, np.array([0.0, z2, z3]), psi)
        assert abs(alpha) <= gains.target_bound and b == pytest.approx((1 - model.eta) * vx, rel=1e-15)
        psi0 = psi - b * z3
        assert alpha * b * (psi0 + gains.sway_gain * z2) <= 0  # always turns the right way
    assert yaw_target(model, gains, 0.0, np.array([0.0, 1.0, 0.0]), 0.0) == (0.0, 0.0)
    vx, z2, z3 = 2.0, 1e-3, 0.4
    b = (1 - model.eta) * vx
    psi = b * z3 + 2e-4  # Psi0 = 2e-4
    alpha, _ = yaw_target(model, gains, vx, np.array([0.0, z2, z3]), psi)
    rho = b * b / (b * b + gains.slope_scale**2)  # 1 - rho = beta^2 / (b^2 + beta^2) ~ 3e-3
    expected = -rho * gains.sway_gain * z2 + (1 - rho) * 2e-4
    assert 2e-4 + b * alpha == pytest.approx(expected, rel=1e-5)  # tanh(x) = x (1 - x^2/3 ...)
    assert expected == pytest.approx(-gains.sway_gain * z2, rel=5e-3)


def test_backstepping_filter_starts_on_the_target_and_moves_towards_it():
    """alpha_f(0) = alpha(0) (no derivative kick), then alpha_f += h (alpha - alpha_f) / T."""
    scene = paper_scene()
    controller = simulation.network_controller(scene)
    q, v = _state(scene)
    follower = controller.laws["vessel1"].controller
    controller.step(0.0, q, v)
    first = controller.laws["vessel1"].last
    alpha0, _ = yaw_target(follower.model, follower.gains, v[1, 0], first.z, first.psi)
    assert first.target == alpha0
    controller.step(0.01, q, v)
    second = controller.laws["vessel1"].last
    alpha1, _ = yaw_target(follower.model, follower.gains, v[1, 0], second.z, second.psi)
    assert second.target == pytest.approx(alpha0, abs=1e-15)  # alpha(0) - alpha_f(0) = 0
    controller.step(0.02, q, v)
    third = controller.laws["vessel1"].last
    T, h = follower.gains.target_filter, 0.01
    assert third.target == pytest.approx(alpha0 + h * (alpha1 - alpha0) / T, rel=1e-12)


@pytest.mark.parametrize("field, value", [("k1", 0.0), ("lambda2", -1.0), ("epsilon", -1e-3), ("k3", math.nan),
                                          ("yaw_law", "regularized"), ("target_filter", 0.0),
                                          ("slope_scale", -0.1), ("sway_gain", True)])
def test_bad_gains_are_rejected(field, value):
    with pytest.raises(ParameterError, match=field):
        Gains(**{field: value})


def test_theorem_1_gain_condition():
    assert Gains().satisfies_theorem_1
    assert not Gains(k1=0.5, k2=1.0, k3=1.0).satisfies_theorem_1
