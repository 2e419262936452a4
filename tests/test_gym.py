"""The Gymnasium environment: Gymnasium's own checker, and what the agent sees and earns."""

from __future__ import annotations

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")  # the [rl] extra (in [test] too)

from gymnasium.utils.env_checker import check_env  # noqa: E402

from formation_mj.errors import FormationError  # noqa: E402
from formation_mj.gym import FormationEnv  # noqa: E402


@pytest.mark.parametrize("followers", ["all", "vessel2"])
def test_gymnasiums_checker_passes(followers):
    env = FormationEnv("paper_triangle", followers, start_noise_m=0.3)
    check_env(env, skip_render_check=True)
    env.close()


def test_the_observation_is_what_a_follower_knows_and_is_translation_invariant():
    env = FormationEnv("paper_triangle", "vessel2")
    obs, _ = env.reset(seed=1)
    assert obs.shape == (5 + 8 * 2,) and obs.dtype == np.float32  # vessel2 listens to vessel0 and vessel1
    shifted = env.base.vessels
    import dataclasses

    moved = dataclasses.replace(env.base, vessels=tuple(dataclasses.replace(v, position=(v.position[0] + 500.0,
                                                                                        v.position[1] - 300.0))
                                                       for v in shifted))
    other = FormationEnv(moved, "vessel2")
    obs2, _ = other.reset(seed=1)
    np.testing.assert_allclose(obs, obs2, atol=1e-4)  # float32 of the same relative quantities
    env.close(), other.close()


def test_the_paper_law_as_the_agent_earns_more_than_doing_nothing():
    """Reward is minus the slot error squared (plus a small input cost): an agent copying
    the paper's law for vessel1 out-earns one that holds zero input."""
    from formation_mj import simulation

    def episode(policy):
        env = FormationEnv("paper_triangle", "vessel1")
        env.reset(seed=0)
        law = simulation.follower_laws(env.scene, env.scene.law)["vessel1"]
        total, steps = 0.0, 0
        while steps < 300:
            seen = env.agents["vessel1"].seen
            action = np.zeros(2) if policy == "zero" or seen is None else law.step(seen) / env.limits[0]
            _, reward, terminated, truncated, info = env.step(np.asarray(action, dtype=np.float32))
            total += reward
            steps += 1
            if terminated or truncated:
                break
        env.close()
        return total, info["slot_errors_m"]

    paper, paper_error = episode("paper")
    zero, zero_error = episode("zero")
    assert paper > zero and paper_error[0] < zero_error[0]


def test_unknown_followers_are_refused():
    with pytest.raises(FormationError, match="unknown"):
        FormationEnv("paper_triangle", "vessel9")


def test_reset_seeds_reproduce_an_episode_and_different_seeds_draw_different_disturbances():
    from helpers import paper_scene

    scene = paper_scene(lambda d: d.update(disturbances=[
        {"vessel": "vessel1", "axis": "y", "kind": "random", "bound": 0.3, "frequency_hz": 1.0}]))
    env = FormationEnv(scene, "vessel1", plant="model")

    def episode(seed):
        env.reset(seed=seed)
        return np.array([env.step(np.zeros(2))[0] for _ in range(60)])

    try:
        first, again, other = episode(1), episode(1), episode(2)
    finally:
        env.close()
    np.testing.assert_array_equal(first, again)
    assert np.abs(first - other).max() > 1e-6  # its own disturbance differs


def test_step_before_reset_bad_actions_and_bad_options_are_one_line_errors():
    env = FormationEnv("paper_triangle", "vessel1", plant="model")
    with pytest.raises(FormationError, match="call reset\\(\\) first"):
        env.step(np.zeros(2))
    env.reset(seed=0)
    try:
        with pytest.raises(FormationError, match="must be 2 numbers"):
            env.step(np.zeros(3))
        with pytest.raises(FormationError, match="must be finite"):
            env.step(np.array([np.nan, 0.0]))
    finally:
        env.close()
    with pytest.raises(FormationError, match="call reset\\(\\) first"):
        env.step(np.zeros(2))
    for option, value in (("start_noise_m", float("nan")), ("start_noise_m", -1.0), ("input_weight", float("inf")),
                          ("max_error_m", 0.0)):
        with pytest.raises(FormationError, match=f"{option}: must be a finite number"):
            FormationEnv("paper_triangle", "vessel1", plant="model", **{option: value})


def test_an_environment_never_seeded_runs_the_scenes_seed_and_still_draws_start_noise():
    from formation_mj.rl import FormationVectorEnv

    env = FormationEnv("paper_triangle", "vessel1", plant="model", start_noise_m=1.0)
    try:
        first, _ = env.reset()
        assert env.scene.simulation.seed == env.base.simulation.seed
        again, _ = env.reset()
        assert not np.array_equal(first, again)  # a new start each episode, not the scene's own
    finally:
        env.close()
    vector = FormationVectorEnv(2, "paper_triangle", "vessel1", start_noise_m=1.0)
    try:
        obs, _ = vector.reset()
        assert not np.array_equal(obs[0], obs[1]) and vector._copies[0].scene.simulation.seed == 0
    finally:
        vector.close()
