"""Controller properties that hold whatever the plant: translation invariance, guards, ε."""

import math

import numpy as np
import pytest

from formation_mj import simulation
from formation_mj.controller import ControllerSingularity, FollowerController, Gains
from formation_mj.reference import ReferenceOptions
from formation_mj.topology import Link
from formation_mj.vessel import ParameterError
from helpers import paper_scene
from test_vessel import LINEAR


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
        inputs.append([controller.step(0.0, q, v).tau for _ in range(3)])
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
    """The step signature takes own heading and velocity, relative positions and messages only."""
    import inspect

    params = list(inspect.signature(FollowerController.step).parameters)
    assert params == ["self", "heading", "v", "relative_positions", "messages"]


def _single(epsilon, ratio_bound=0.0, gain_bound=0.0):
    link = (Link("f", "l", 1.0, (0.0, 0.0)),)
    gains = Gains(epsilon=epsilon, psi_ratio_bound=ratio_bound, yaw_gain_bound=gain_bound)
    return FollowerController(LINEAR, link, gains, ReferenceOptions(), 0.01)


def test_literal_law_reports_division_by_zero_z3():
    ctrl = _single(0.0)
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


@pytest.mark.parametrize("field, value", [("k1", 0.0), ("lambda2", -1.0), ("epsilon", -1e-3), ("k3", math.nan)])
def test_bad_gains_are_rejected(field, value):
    with pytest.raises(ParameterError, match=field):
        Gains(**{field: value})


def test_theorem_1_gain_condition():
    assert Gains().satisfies_theorem_1
    assert not Gains(k1=0.5, k2=1.0, k3=1.0).satisfies_theorem_1
