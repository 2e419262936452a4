"""Model (1a)-(1b) against hand-computed values, finite differences and Assumption 1."""

import math

import numpy as np
import pytest

from formation_mj.dynamics.vessel import (
    Inertia,
    LinearDamping,
    ParameterError,
    PowerDamping,
    VesselModel,
    body_acceleration,
    body_acceleration_jacobian,
    derivative,
)

LINEAR = VesselModel(Inertia(1.412, 1.982, 0.354), LinearDamping(3.436, 12.99, 0.864))
POWER = VesselModel(Inertia(1.317, 3.832, 0.926), PowerDamping(5.252, 14.138, 2.262, 1.510, 1.747, 1.592))
V = np.array([0.3, -0.1, 0.2])


def test_linear_model_matches_hand_computation():
    # f_x = 1.982/1.412*(-0.1)(0.2) - 3.436/1.412*0.3 = -0.028074 - 0.730028
    # f_y = -1.412/1.982*(0.3)(0.2) - 12.99/1.982*(-0.1) = -0.042745 + 0.655399
    # f_w = (1.412-1.982)/0.354*(0.3)(-0.1) - 0.864/0.354*0.2 = 0.048305 - 0.488136
    np.testing.assert_allclose(body_acceleration(LINEAR, V), [-0.758102, 0.612654, -0.439831], atol=2e-6)


def test_power_model_matches_hand_computation():
    # 0.3^1.51 = 0.162350, 0.1^1.747 = 0.017906, 0.2^1.592 = 0.077133
    # f_x = 3.832/1.317*(-0.02) - 5.252/1.317*0.162350 = -0.058193 - 0.647428
    # f_y = -1.317/3.832*0.06 + 14.138/3.832*0.017906 = -0.020621 + 0.066063
    # f_w = (1.317-3.832)/0.926*(-0.03) - 2.262/0.926*0.077133 = 0.081479 - 0.188417
    np.testing.assert_allclose(body_acceleration(POWER, V), [-0.705621, 0.045442, -0.106938], atol=2e-6)


def test_power_law_with_unit_exponents_is_exactly_linear():
    power = VesselModel(LINEAR.inertia, PowerDamping(3.436, 12.99, 0.864, 1.0, 1.0, 1.0))
    rng = np.random.default_rng(0)
    for v in rng.normal(size=(20, 3)):
        assert np.array_equal(body_acceleration(power, v), body_acceleration(LINEAR, v))


@pytest.mark.parametrize("model", [LINEAR, POWER], ids=["linear", "power"])
def test_jacobian_matches_central_differences(model):
    rng = np.random.default_rng(1)
    for v in rng.uniform(-1, 1, size=(10, 3)):
        h = 1e-6
        numeric = np.stack(
            [(body_acceleration(model, v + h * e) - body_acceleration(model, v - h * e)) / (2 * h) for e in np.eye(3)],
            axis=1,
        )
        np.testing.assert_allclose(body_acceleration_jacobian(model, v), numeric, rtol=1e-6, atol=1e-8)


def test_derivative_is_kinematics_plus_forces_plus_inputs():
    state = np.array([1.0, 2.0, math.pi / 6, *V])
    tau, delta = np.array([0.5, -0.25]), np.array([0.01, 0.02, 0.03])
    d = derivative(0.0, state, tau, LINEAR, delta)
    c, s = math.cos(math.pi / 6), math.sin(math.pi / 6)
    np.testing.assert_allclose(d[:3], [0.3 * c + 0.1 * s, 0.3 * s - 0.1 * c, 0.2], rtol=1e-14)
    np.testing.assert_allclose(d[3:], body_acceleration(LINEAR, V) + [0.51, 0.02, -0.22], rtol=1e-14)


@pytest.mark.parametrize("model", [LINEAR, POWER], ids=["linear", "power"])
def test_assumption_1_holds(model):
    """(3): d f_y / d vx = -eta*omega with eta > 0; (4): d f_y^D / d vy <= 0."""
    assert model.eta > 0
    rng = np.random.default_rng(2)
    for v in rng.uniform(-2, 2, size=(50, 3)):
        jac = body_acceleration_jacobian(model, v)
        assert jac[1, 0] == pytest.approx(-model.eta * v[2], rel=1e-12, abs=1e-15)
        assert model.sway_damping_slope(v[1]) <= 0
        h = 1e-7
        fd = (model.sway_damping(v[1] + h) - model.sway_damping(v[1] - h)) / (2 * h)
        assert fd == pytest.approx(model.sway_damping_slope(v[1]), rel=1e-5)


@pytest.mark.parametrize(
    "build, field",
    [
        (lambda: Inertia(0.0, 1.0, 1.0), "m11"),
        (lambda: Inertia(1.0, -2.0, 1.0), "m22"),
        (lambda: Inertia(1.0, 1.0, float("nan")), "m33"),
        (lambda: Inertia(1.0, float("inf"), 1.0), "m22"),
        (lambda: LinearDamping(-1.0, 1.0, 1.0), "d11"),
        (lambda: LinearDamping(1.0, 1.0, float("nan")), "d33"),
        (lambda: PowerDamping(1.0, -0.5, 1.0, 1.5, 1.5, 1.5), "d22"),
        (lambda: PowerDamping(1.0, 1.0, 1.0, 1.5, 0.5, 1.5), "alpha22"),
        (lambda: VesselModel(LINEAR.inertia, "linear"), "damping"),
    ],
    ids=["zero-mass", "negative-mass", "nan-inertia", "inf-mass", "negative-damping", "nan-damping",
         "negative-power-damping", "sub-lipschitz-exponent", "damping-type"],
)
def test_bad_parameters_are_rejected_naming_the_field(build, field):
    with pytest.raises(ParameterError, match=field):
        build()
