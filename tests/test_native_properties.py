"""Each function of fleet.c against its Python reference on random inputs (hypothesis).

The whole-trajectory tests of test_native.py amplify round-off where a law is
ill-conditioned; here every C function gets the same inputs as its Python reference, once:
the model's accelerations and Jacobian, the disturbances, the leader's schedule, the
broadcast, the feasible reference under each low-speed treatment, the network's whole
control step (two instants, so that the controller state carries over) under every yaw
law with every gain drawn independently, and the counter-based draws of the faults.
"""

import ctypes
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from formation_mj import native
from formation_mj.config.scene import gains_scene_keys
from formation_mj.control import draws
from formation_mj.control.broadcast import make_broadcast
from formation_mj.control.controller import YAW_LAWS, ControllerSingularity, Gains
from formation_mj.control.reference import LOW_SPEED, ReferenceOptions, ReferenceSingularity, feasible_motion
from formation_mj.dynamics.disturbances import DisturbanceField
from formation_mj.dynamics.vessel import body_acceleration, body_acceleration_jacobian
from formation_mj.config.specs import run_spec
from formation_mj.native.loop import pack_loop
from formation_mj.native.structs import LOW_SPEED_CODES, pack_forces
from formation_mj.plants.mjcf import compile_scene
from formation_mj.simulation import NativeStatus, network_controller
from helpers import HAS_COMPILER, every_disturbance, paper_scene

pytestmark = pytest.mark.skipif(not HAS_COMPILER, reason="no C compiler: native engine unavailable")

SETTINGS = settings(max_examples=60, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow])
finite = st.floats(-2.0, 2.0, allow_nan=False)
vector3 = st.tuples(finite, finite, finite)


def _pack(scene):
    """The compiled loop's struct of a scene, as the closed loop packs it."""
    spec = run_spec(scene)
    return pack_loop(spec.control, spec.plant, compile_scene(scene), fluid=False)


def _ptr(array: np.ndarray) -> int:
    return array.ctypes.data


@pytest.fixture(scope="module")
def lib():
    return native.load()


def _scene(edit=None):
    def full(d):
        every_disturbance(d)
        if edit:
            edit(d)
    return paper_scene(full)


@pytest.fixture(scope="module")
def paper():
    scene = _scene()
    return scene, _pack(scene)


@SETTINGS
@given(v=vector3, vessel=st.integers(0, 2))
def test_body_acceleration_and_jacobian(lib, paper, v, vessel):
    scene, loop = paper
    v = np.array(v)
    out, jac = np.zeros(3), np.zeros(9)
    coeffs = ctypes.addressof(loop.struct.nominal)
    lib.fm_probe_body_acceleration(coeffs, vessel, _ptr(v), _ptr(out))
    lib.fm_probe_jacobian(coeffs, vessel, _ptr(v), _ptr(jac))
    model = scene.models[vessel]
    np.testing.assert_allclose(out, body_acceleration(model, v), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(jac.reshape(3, 3), body_acceleration_jacobian(model, v), rtol=1e-13, atol=1e-13)


@SETTINGS
@given(t=st.floats(0.0, 10.0))
def test_disturbances(lib, paper, t):
    scene, _ = paper
    field = DisturbanceField(scene.names, scene.disturbances, scene.simulation.seed)
    forces = pack_forces(np.zeros((3, 3), np.int32), np.zeros((3, 3), np.int32), np.ones((3, 3)), scene.plant_models,
                         field, scene.current, False, np.zeros((3, 3)), np.zeros(3))
    out = np.zeros((3, 3))
    lib.fm_probe_disturbance(forces.pointer, t, _ptr(out))
    np.testing.assert_allclose(out, field(t), rtol=1e-13, atol=1e-15)


def test_vectorised_sines_match_libm(lib):
    """fleet.c's sincos_many (the sea's and gusts' phases) against numpy's sine and cosine: within
    a few ulps of 1 over each decade of angles up to its reduction's limit, then libm's own (beyond
    1e6 rad, and NaN), for chunk lengths that are not multiples of the vector width."""
    rng = np.random.default_rng(11)
    for scale in (1e-9, 1e-3, 0.7, 3.0, 50.0, 1e3, 1e5, 9.9e5, 1e7):
        for count in (1, 3, 64, 257):
            x = rng.uniform(-scale, scale, count)
            x[0] = 0.0 if count > 2 else x[0]
            s, c = np.empty(count), np.empty(count)
            lib.fm_probe_sincos(_ptr(x), _ptr(s), _ptr(c), count)
            assert np.max(np.abs(s - np.sin(x))) <= 4.5e-16 and np.max(np.abs(c - np.cos(x))) <= 4.5e-16, (scale, count)
            assert np.all(s**2 + c**2 - 1.0 < 1e-15)
    x = np.array([0.0, np.pi / 2, np.pi, -np.pi / 4, np.nan, 3.0])
    s, c = np.empty(6), np.empty(6)
    lib.fm_probe_sincos(_ptr(x), _ptr(s), _ptr(c), 6)
    assert np.isnan(s[4]) and np.isnan(c[4])
    np.testing.assert_allclose(s[[0, 1, 2, 3, 5]], np.sin(x[[0, 1, 2, 3, 5]]), rtol=0, atol=2.3e-16)


@SETTINGS
@given(t=st.floats(0.0, 110.0))
def test_leader_schedule(lib, paper, t):
    scene, loop = paper
    out = np.zeros(5)
    lib.fm_probe_targets(loop.pointer, t, _ptr(out))
    np.testing.assert_allclose(out, scene.leader.schedule.targets(t), rtol=1e-12, atol=1e-12)


@SETTINGS
@given(heading=st.floats(-4.0, 4.0), v=vector3, tau=st.tuples(finite, finite), vessel=st.integers(0, 2))
def test_broadcast(lib, paper, heading, v, tau, vessel):
    scene, loop = paper
    v, tau, msg = np.array(v), np.array(tau), np.zeros(7)
    lib.fm_probe_broadcast(loop.pointer, vessel, heading, _ptr(v), _ptr(tau), _ptr(msg))
    ref = make_broadcast(scene.models[vessel], heading, v, tau)
    expected = np.concatenate([[ref.heading], ref.velocity, ref.acceleration, ref.jerk])
    np.testing.assert_allclose(msg, expected, rtol=1e-12, atol=1e-12)


@SETTINGS
@given(low_speed=st.sampled_from(LOW_SPEED), sigma=st.floats(0.005, 0.2), max_rate=st.floats(0.1, 5.0),
       heading=st.floats(-4.0, 4.0), motion=st.lists(finite, min_size=6, max_size=6), vessel=st.integers(1, 2),
       scale=st.sampled_from([1e-3, 1.0]))
def test_feasible_reference(lib, paper, low_speed, sigma, max_rate, heading, motion, vessel, scale):
    scene, loop = paper
    c = loop.struct
    c.low_speed, c.sigma, c.max_yaw_rate = LOW_SPEED_CODES[low_speed], sigma, max_rate
    vel, acc, jerk = (np.array(motion[k:k + 2]) * s for k, s in ((0, scale), (2, 1.0), (4, 1.0)))
    out = np.zeros(8)
    status = lib.fm_probe_feasible_motion(loop.pointer, vessel, heading, _ptr(vel), _ptr(acc),
                                          _ptr(jerk), _ptr(out))
    options = ReferenceOptions(low_speed=low_speed, speed_scale=sigma, max_yaw_rate=max_rate)
    try:
        v_bar, omega, v_dot, omega_dot, active, residual = feasible_motion(scene.models[vessel], options, heading,
                                                                            vel, acc, jerk)
    except ReferenceSingularity:
        assert status == NativeStatus.SPEED_SINGULAR
        return
    assert status == NativeStatus.OK
    expected = [*v_bar, omega, *v_dot, omega_dot]
    np.testing.assert_allclose(out[:6], expected, rtol=1e-10, atol=1e-12)
    assert bool(out[6]) == active
    np.testing.assert_allclose(out[7], residual, rtol=1e-10, atol=1e-12)


gain = st.floats(0.3, 4.0)
state = st.lists(st.floats(-3.0, 3.0), min_size=18, max_size=18)


@SETTINGS
@given(law=st.sampled_from(YAW_LAWS), gains=st.lists(gain, min_size=6, max_size=6),
       law_parameters=st.lists(st.floats(0.02, 2.0), min_size=7, max_size=7),
       states=st.lists(state, min_size=2, max_size=2), low_speed=st.sampled_from(("regularized", "bounded")))
def test_one_network_step_under_every_yaw_law(lib, law, gains, law_parameters, states, low_speed):
    """Two control instants from random states (the second carries theta_bar and the
    backstepping filter over): every input, z, error and Psi agree; so do the singularities."""
    names = ("lambda1", "lambda2", "lambda3", "k1", "k2", "k3")
    parameters = dict(zip(("epsilon", "psi_ratio_bound", "yaw_gain_bound", "sway_gain", "slope_scale",
                           "target_bound", "target_filter"), law_parameters))
    parameters["yaw_gain_bound"] *= 50.0
    drawn = Gains(**dict(zip(names, gains)), yaw_law=law, **parameters)

    def edit(d):
        d["controller"].update(gains_scene_keys(drawn))
        d["reference"].update(low_speed=low_speed)
    scene = _scene(edit)
    assert scene.gains == drawn
    loop = _pack(scene)
    python = network_controller(scene)
    for k, numbers in enumerate(states):
        x = np.array(numbers).reshape(3, 6)
        q = np.ascontiguousarray(x[:, :3])
        v = np.ascontiguousarray(x[:, 3:] * [0.3, 0.1, 0.3])
        t = k * scene.simulation.control_period
        tau, z, err, psi = np.zeros((3, 2)), np.zeros((2, 3)), np.zeros((2, 3)), np.zeros(2)
        low, residual, detail = np.zeros(2, np.uint8), np.zeros(2), ctypes.c_double(0.0)
        status = lib.fm_probe_network_step(loop.pointer, t, _ptr(q), _ptr(v), _ptr(tau), _ptr(z), _ptr(err),
                                           _ptr(psi), _ptr(low), _ptr(residual), ctypes.addressof(detail))
        try:
            out_tau = python.step(t, q, v)
        except ControllerSingularity:
            assert status == NativeStatus.YAW_SINGULAR
            return
        assert status == NativeStatus.OK
        last = {name: python.laws[name].last for name in scene.topology.order}
        z_python = np.array([last[name].z for name in scene.topology.order])
        if law == "literal":  # (23) divides by z3: its round-off grows like 1 / z3^2
            assume(np.min(np.abs(z_python[:, 2])) > 1e-3)
        scale = max(1.0, float(np.max(np.abs(out_tau))))
        np.testing.assert_allclose(tau, out_tau, rtol=0, atol=1e-11 * scale)
        np.testing.assert_allclose(z, z_python, rtol=0, atol=1e-11)
        np.testing.assert_allclose(psi, [last[name].psi for name in scene.topology.order], rtol=0, atol=1e-11)
        np.testing.assert_allclose(err, [last[name].error for name in scene.topology.order], rtol=0,
                                   atol=1e-11)
        assert math.isfinite(scale)


key = st.integers(0, 2**62)


@SETTINGS
@given(seed=key, instant=key, link=st.integers(0, 10**6), component=st.integers(0, 64))
def test_counter_based_draws_are_bit_for_bit_the_same(lib, seed, instant, link, component):
    assert lib.fm_uniform(seed, instant, link, component) == draws.uniform(seed, instant, link, component)
    assert lib.fm_normal(seed, instant, link, component) == draws.normal(seed, instant, link, component)
