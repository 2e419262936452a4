"""The leader's schedule, and the bounded seeded disturbances."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from formation_mj.control.leader import LeaderSchedule, Segment
from formation_mj.dynamics.disturbances import DisturbanceField, DisturbanceSpec
from formation_mj.dynamics.vessel import ParameterError
from helpers import paper_scene


def test_turn_segment_turns_exactly_its_angle_and_targets_are_smooth():
    schedule = paper_scene().leader.schedule
    turned, _ = quad(lambda t: schedule.targets(t)[2], 0, 120, points=[35, 66.4], limit=200, epsabs=1e-12)
    assert turned == pytest.approx(-math.pi, abs=1e-9)
    assert schedule.targets(0.0) == (0.0, 0.0, 0.0, 0.0, 0.0)  # starts from rest
    assert schedule.targets(120.0)[4] == pytest.approx(-math.pi, abs=1e-12)  # analytic integral
    for t in (1.0, 2.5, 40.0, 50.0, 66.0):
        assert schedule.targets(t)[4] == pytest.approx(quad(lambda s: schedule.targets(s)[2], 0, t, limit=200)[0], abs=1e-7)
    u, _, r, _, _ = schedule.targets(20.0)
    assert (u, r) == (0.3, 0.0)
    ts = np.linspace(0, 110, 20001)
    values = np.array([schedule.targets(t) for t in ts])
    h = ts[1] - ts[0]
    np.testing.assert_allclose(np.gradient(values[:, 0], h), values[:, 1], atol=2e-4)
    np.testing.assert_allclose(np.gradient(values[:, 2], h), values[:, 3], atol=2e-4)


def test_schedule_ramps_from_the_leaders_initial_motion():
    """A leader under way at 0.2 m/s turning at 0.05 rad/s: targets start there, blend to the
    first segment, and ``turned`` is still the integral of the yaw-rate target."""
    schedule = LeaderSchedule((Segment(20.0, 0.3, -0.1), Segment(20.0, 0.3, 0.0)), transition=4.0,
                              start_speed=0.2, start_yaw_rate=0.05)
    assert schedule.targets(0.0) == (0.2, 0.0, 0.05, 0.0, 0.0)
    u, du, r, dr, _ = schedule.targets(10.0)
    assert (u, du, r, dr) == pytest.approx((0.3, 0.0, -0.1, 0.0), abs=1e-15)
    for t in (1.0, 3.0, 10.0, 25.0, 40.0):
        expected = quad(lambda s: schedule.targets(s)[2], 0, t, points=[4.0, 20.0], limit=200)[0]
        assert schedule.targets(t)[4] == pytest.approx(expected, abs=1e-9)


def test_a_scene_leader_velocity_sets_where_the_schedule_starts():
    def under_way(d):
        d["vessels"][0]["velocity"] = [0.25, 0.0, 0.01]
    schedule = paper_scene(under_way).leader.schedule
    assert (schedule.start_speed, schedule.start_yaw_rate) == (0.25, 0.01)
    assert schedule.targets(0.0)[0] == 0.25


def test_segments_shorter_than_the_transition_are_rejected():
    with pytest.raises(ParameterError, match="segment 1: duration_s"):
        LeaderSchedule((Segment(10, 0.3, 0), Segment(1, 0.3, 0.1)), transition=4.0)


def test_disturbances_respect_their_bound_and_are_deterministic():
    specs = (
        DisturbanceSpec("a", "x", "random", 0.2, frequency_hz=1.0),
        DisturbanceSpec("a", "yaw", "sinusoid", 0.1, frequency_hz=0.5),
        DisturbanceSpec("b", "y", "constant", -0.05),
        DisturbanceSpec("b", "y", "random", 0.05, frequency_hz=3.0),
    )
    field = DisturbanceField(("a", "b"), specs, seed=7)
    np.testing.assert_allclose(field.bounds, [[0.2, 0, 0.1], [0, 0.1, 0]])
    samples = np.array([field(t) for t in np.linspace(0, 200, 20001)])
    assert np.all(np.abs(samples) <= field.bounds + 1e-15)
    assert np.max(np.abs(samples[:, 0, 0])) > 0.1  # the random one uses its range
    again = DisturbanceField(("a", "b"), specs, seed=7)
    assert np.array_equal(again(12.34), field(12.34))
    other = DisturbanceField(("a", "b"), specs, seed=8)
    assert not np.array_equal(other(12.34), field(12.34))


def test_bad_disturbance_is_rejected():
    with pytest.raises(ParameterError, match="axis"):
        DisturbanceSpec("a", "z", "constant", 0.1)
    with pytest.raises(ParameterError, match="frequency_hz"):
        DisturbanceSpec("a", "x", "sinusoid", 0.1)
