"""Wave and wind loads (issue 23) against independent forms: brute-force strip sums, the
long-wave limit, Maruo's total-reflection drift, Newman's two-wave identity, Blendermann's
symmetries and hand values."""

import dataclasses
import math

import numpy as np
import pytest

from formation_mj.environment.spectra import GRAVITY, WaveSpectrum
from formation_mj.environment.wave_loads import HullWaveModel, WaveLoads, barrier_reflection
from formation_mj.environment.waves import Sea, WaveComponents
from formation_mj.environment.wind import (AIR_DENSITY, BLENDERMANN_TYPES, HullWindModel, Wind, WindGusts,
                                           blendermann_loads, norsok_spectrum)

HULL = HullWaveModel(length=2.0, beam=0.5, draft=0.2, surge_mass=85.5, sway_mass=162.5, surge_damping=77.6,
                     sway_damping=162.5)


def _regular(amplitude, omega, direction, phase=0.0):
    one = lambda x: np.array([x], dtype=float)  # noqa: E731
    return WaveComponents(one(amplitude), one(omega), one(omega**2 / GRAVITY), one(direction), one(phase), 0.0)


def _strip_sum(components, hull, t, pose, strips=4000):
    """The first-order load by explicit strips: each strip's own fluid velocity and acceleration
    (deep-water Airy kinematics averaged over the draft, the acceleration by a central time
    difference of the velocity) times its mass and damping per length."""
    x = (np.arange(strips) + 0.5) / strips * hull.length - hull.length / 2
    dx = hull.length / strips
    heading = pose[2]
    points = pose[:2] + np.outer(x, [math.cos(heading), math.sin(heading)])
    k = components.wavenumber
    depth = (1 - np.exp(-k * hull.draft)) / (k * hull.draft)

    def velocity(time):  # world-frame horizontal fluid velocity at the strips, (strips, 2)
        theta = components.phases(time, points)
        speed = np.cos(theta) * components.frequency * components.amplitude * depth
        return np.stack([speed @ np.cos(components.direction), speed @ np.sin(components.direction)], axis=1)

    h = 1e-5
    v, a = velocity(t), (velocity(t + h) - velocity(t - h)) / (2 * h)
    c, s = math.cos(heading), math.sin(heading)
    to_body = lambda w: np.stack([c * w[:, 0] + s * w[:, 1], -s * w[:, 0] + c * w[:, 1]], axis=1)  # noqa: E731
    vb, ab = to_body(v), to_body(a)
    fx = (hull.surge_mass / hull.length * ab[:, 0] + hull.surge_damping / hull.length * vb[:, 0]) * dx
    fy = (hull.sway_mass / hull.length * ab[:, 1] + hull.sway_damping / hull.length * vb[:, 1]) * dx
    return np.array([fx.sum(), fy.sum(), (x * fy).sum()])


@pytest.mark.parametrize("wavelength_over_length", [0.8, 1.7, 5.0, 40.0])
def test_first_order_closed_forms_match_explicit_strips(wavelength_over_length):
    rng = np.random.default_rng(int(wavelength_over_length * 10))
    k = 2 * math.pi / (wavelength_over_length * HULL.length)
    omega = math.sqrt(GRAVITY * k)
    for _ in range(3):
        c = _regular(0.3, omega, rng.uniform(-math.pi, math.pi), rng.uniform(0, 2 * math.pi))
        pose = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-math.pi, math.pi)])
        t = rng.uniform(0, 10)
        ours = WaveLoads(c, (HULL,)).first_order(t, pose[None])[0]
        assert np.allclose(ours, _strip_sum(c, HULL, t, pose), rtol=1e-5, atol=1e-6 * np.abs(ours).max())


def test_first_order_sway_force_in_long_waves_is_taylors():
    """A hull much shorter than the wave: sway force = (m + A22) a_y + d22 v_y at its centre."""
    omega = math.sqrt(GRAVITY * 2 * math.pi / 2000.0)  # a 2 km wave on a 2 m hull
    c = _regular(1.0, omega, math.pi / 2)  # travelling to the hull's port side
    hull = dataclasses.replace(HULL, draft=1e-6)
    for t in (0.0, 3.0, 11.0):
        force = WaveLoads(c, (hull,)).first_order(t, np.zeros((1, 3)))[0]
        velocity = omega * math.cos(omega * t)  # the wave's surface velocity at the origin
        acceleration = -omega**2 * math.sin(omega * t)
        assert force[1] == pytest.approx(hull.sway_mass * acceleration + hull.sway_damping * velocity, rel=1e-6)
        assert abs(force[0]) < 1e-9 and abs(force[2]) < 1e-4 * abs(hull.sway_mass * omega**2)


def test_reflection_coefficient_limits():
    """Ursell's barrier: no reflection of long waves (pi (kd)^2 / 2 to leading order), total of short ones."""
    for x in (1e-3, 1e-2):
        assert barrier_reflection(x) == pytest.approx(math.pi * x**2 / 2, rel=1e-3)
    assert barrier_reflection(20.0) == pytest.approx(1.0, abs=1e-12)
    values = barrier_reflection(np.geomspace(1e-3, 30, 200))
    assert np.all(np.diff(values) >= 0) and np.all(np.diff(values[values < 0.99]) > 0) and np.all(np.isfinite(values))


def test_mean_drift_is_maruos_total_reflection_for_short_waves():
    """Short waves on a deep hull: half rho g a^2 per metre of waterline facing them."""
    deep = dataclasses.replace(HULL, draft=50.0)
    a, omega = 0.2, 2 * math.pi / 1.2
    rho_g = 1025.0 * GRAVITY
    beam_sea = _regular(a, omega, math.pi / 2)  # toward port
    head_sea = _regular(a, omega, math.pi)  # toward the stern
    assert WaveLoads(beam_sea, (deep,)).mean_drift(np.zeros(1))[0] == pytest.approx(
        [0.0, 0.5 * rho_g * a**2 * deep.length, 0.0], abs=1e-9)
    assert WaveLoads(head_sea, (deep,)).mean_drift(np.zeros(1))[0] == pytest.approx(
        [-0.5 * rho_g * a**2 * deep.beam, 0.0, 0.0], abs=1e-9)
    oblique = WaveLoads(_regular(a, omega, math.radians(30.0)), (deep,)).mean_drift(np.zeros(1))[0]
    assert oblique[:2] == pytest.approx(0.5 * rho_g * a**2 * np.array([deep.beam * 0.75, deep.length * 0.25]))


def test_slow_drift_of_one_wave_is_its_mean_and_of_two_is_newmans_beat():
    one = _regular(0.4, 3.0, math.pi / 2, 0.7)
    loads = WaveLoads(one, (HULL,))
    for t in (0.0, 2.2):
        assert np.allclose(loads.drift(t, np.zeros((1, 3))), loads.mean_drift(np.zeros(1)))
    two = WaveComponents(np.array([0.4, 0.3]), np.array([3.0, 3.2]), np.array([3.0, 3.2]) ** 2 / GRAVITY,
                         np.full(2, math.pi / 2), np.array([0.7, 2.0]), 0.0)
    loads = WaveLoads(two, (HULL,))
    c = 0.5 * 1025.0 * GRAVITY * barrier_reflection(two.wavenumber * HULL.draft) ** 2 * HULL.length
    for t in (0.0, 5.0, 17.0):
        beat = 2 * 0.4 * 0.3 * math.sqrt(c[0] * c[1]) * math.cos((3.0 - 3.2) * t + 0.7 - 2.0)
        assert loads.drift(t, np.zeros((1, 3)))[0, 1] == pytest.approx(0.16 * c[0] + 0.09 * c[1] + beat, rel=1e-12)


def test_slow_drift_averages_to_the_mean_drift_in_a_random_sea():
    sea = Sea(WaveSpectrum("jonswap", hs=0.05, tp=0.9), from_direction=math.radians(200.0), components=80)
    loads = WaveLoads(sea.draw(2), (dataclasses.replace(HULL, length=1.2, beam=0.3, draft=0.08),))
    times = np.arange(0.0, 1500.0, 0.05)
    pose = np.array([[0.0, 0.0, 0.4]])
    record = np.array([loads.drift(t, pose)[0] for t in times[::4]])
    mean = loads.mean_drift(pose[:, 2])[0]
    assert record[:, :2].mean(axis=0) == pytest.approx(mean[:2], rel=0.1)


def test_norsok_spectrum_hand_values():
    """S(f) = 320 (U/10)^2 / (1 + (172 f (U/10)^-0.75)^0.468)^(5 / (3 x 0.468)) at 10 m."""
    assert norsok_spectrum(0.01, 10.0) == pytest.approx(320.0 / (1 + 1.72**0.468) ** (5 / 1.404), rel=1e-12)
    assert norsok_spectrum(0.1, 20.0) == pytest.approx(
        320.0 * 4 / (1 + (17.2 * 2**-0.75) ** 0.468) ** (5 / 1.404), rel=1e-12)
    assert norsok_spectrum(0.1, 0.0) == 0.0


def test_gusts_carry_the_spectrum_and_travel_with_the_mean_wind():
    wind = Wind(12.0, from_direction=math.radians(90.0), components=200)  # from east: blows toward -x
    gusts = WindGusts.draw(wind, 4)
    edges = np.geomspace(1 / 3600, 0.5, 201)
    f = np.geomspace(1 / 3600, 0.5, 100001)
    assert np.sum(gusts.amplitude**2) / 2 == pytest.approx(np.trapezoid(norsok_spectrum(f, 12.0), f), rel=0.05)
    assert len(edges) - 1 == len(gusts.amplitude)
    here = np.array([[5.0, 1.0]])
    downwind = here + 12.0 * 3.0 * np.array([[-1.0, 0.0]])
    assert gusts.speed(10.0 + 3.0, downwind)[0] == pytest.approx(gusts.speed(10.0, here)[0])
    scaled = WindGusts.draw(dataclasses.replace(wind, froude_scale=49.0), 4)
    assert scaled.mean_speed == pytest.approx(12.0 / 7) and np.allclose(scaled.amplitude, gusts.amplitude / 7)


WIND_HULL = HullWindModel(frontal_area=160.7, lateral_area=434.8, length=55.0, lateral_centroid=1.48,
                          **dict(zip(("cd_transverse", "cd_longitudinal_head", "cd_longitudinal_stern", "cross_force"),
                                     BLENDERMANN_TYPES["research-vessel"])))


def test_blendermann_head_stern_and_beam_winds():
    q = 0.5 * AIR_DENSITY * 10.0**2
    head, stern, from_port, from_starboard = blendermann_loads((WIND_HULL,) * 4, np.array([10.0, -10.0, 0.0, 0.0]),
                                                               np.array([0.0, 0.0, 10.0, -10.0]))
    assert head == pytest.approx([-q * 160.7 * 0.55, 0.0, 0.0], abs=1e-9)
    assert stern == pytest.approx([q * 160.7 * 0.65, 0.0, 0.0], abs=1e-6)
    # From port the wind pushes to starboard (-y here) and, the area's centroid 1.48 m ahead, turns the bow to
    # starboard (clockwise: a negative moment): Fossen's CN(90 deg) = (1.48 / 55) CD_t.
    assert from_port == pytest.approx([0.0, -q * 434.8 * 0.85, -q * 434.8 * 55.0 * 1.48 / 55.0 * 0.85], abs=1e-6)
    assert from_starboard == pytest.approx(-from_port * np.array([-1.0, 1.0, 1.0]), abs=1e-6)


def test_blendermann_is_mirror_symmetric_and_quadratic():
    rng = np.random.default_rng(3)
    u, v = rng.normal(size=50) * 8, rng.normal(size=50) * 8
    hulls = (WIND_HULL,) * 50
    f = blendermann_loads(hulls, u, v)
    mirrored = blendermann_loads(hulls, u, -v)
    assert np.allclose(mirrored, f * np.array([1.0, -1.0, -1.0]))
    assert np.allclose(blendermann_loads(hulls, 2 * u, 2 * v), 4 * f)


def test_wind_parameters_are_checked():
    from formation_mj.errors import ParameterError

    with pytest.raises(ParameterError, match="speed"):
        Wind(-1.0)
    with pytest.raises(ParameterError, match="gusts"):
        Wind(5.0, gusts="harris")
    with pytest.raises(ParameterError, match="lateral_centroid"):
        dataclasses.replace(WIND_HULL, lateral_centroid=40.0)
