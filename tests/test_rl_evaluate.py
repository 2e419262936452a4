"""Scores of laws and policies: the same episodes and the same reward, counted two ways."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from helpers import paper_scene  # noqa: E402

from formation_mj.control.interface import FollowerLaw  # noqa: E402
from formation_mj.rl import FormationEnv  # noqa: E402
from formation_mj.rl.evaluate import episode_scores, law_scores  # noqa: E402


class ConstantLaw(FollowerLaw):
    """Holds tau = (0.5, -0.25) m/s^2, rad/s^2: an agent's constant action of (0.05, -0.025)."""

    def step(self, observation):
        return np.array([0.5, -0.25])


def test_a_law_scored_from_its_run_earns_what_the_environment_pays_the_same_inputs():
    scene = paper_scene()
    scene = dataclasses.replace(scene, simulation=dataclasses.replace(scene.simulation, duration=3.0))
    env = FormationEnv(scene, "vessel1", start_noise_m=0.8)
    try:
        by_policy = episode_scores(env, lambda obs: np.array([0.05, -0.025]), [3, 4], window_s=1.0)
    finally:
        env.close()
    by_law = law_scores(env.design, ConstantLaw, [3, 4], window_s=1.0)
    for a, b in zip(by_policy, by_law):
        assert a.seed == b.seed and a.duration_s == pytest.approx(b.duration_s) and a.terminated == b.terminated
        assert a.episode_return == pytest.approx(b.episode_return, rel=1e-9)
        assert a.final_error_m == pytest.approx(b.final_error_m, rel=1e-9)
        assert a.last_window_error_m == pytest.approx(b.last_window_error_m, rel=1e-9)
    assert by_policy[0].episode_return != pytest.approx(by_policy[1].episode_return)  # two different starts


def test_a_law_is_held_to_the_agents_limits_and_the_paper_law_beats_doing_nothing():
    scene = paper_scene()
    scene = dataclasses.replace(scene, simulation=dataclasses.replace(scene.simulation, duration=10.0))
    env = FormationEnv(scene, "vessel2", start_noise_m=1.0, max_error_m=50.0)
    paper = law_scores(env.design, "paper", [0])[0]
    zero = episode_scores(env, lambda obs: np.zeros(2), [0])[0]
    env.close()
    assert paper.episode_return > zero.episode_return and paper.final_error_m < 0.1 < zero.final_error_m
    assert 0.0 < paper.saturated_share < 0.5  # it asks more than 10 rad/s^2 at the start, then less
