"""The PettingZoo form: PettingZoo's own API test, decentralised observations, per-agent rewards."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pettingzoo")  # the [rl] extra (in [test] too)

from pettingzoo.test import parallel_api_test  # noqa: E402

from formation_mj.errors import FormationError  # noqa: E402
from formation_mj.rl import FormationEnv  # noqa: E402
from formation_mj.rl.multi_agent import FormationParallelEnv  # noqa: E402


def test_pettingzoos_parallel_api_test_passes():
    env = FormationParallelEnv("paper_triangle", start_noise_m=0.3)
    parallel_api_test(env, num_cycles=100)
    env.close()


def test_each_agent_sees_its_own_followers_row_and_earns_its_own_reward():
    parallel = FormationParallelEnv("paper_triangle", plant="model", start_noise_m=0.5)
    single = FormationEnv("paper_triangle", ["vessel1", "vessel2"], plant="model", start_noise_m=0.5)
    try:
        observations, _ = parallel.reset(seed=8)
        whole, _ = single.reset(seed=8)
        assert parallel.agents == ["vessel1", "vessel2"]
        np.testing.assert_array_equal(np.concatenate([observations["vessel1"], observations["vessel2"]]), whole)
        assert observations["vessel1"].shape == (13,) and observations["vessel2"].shape == (21,)
        actions = {"vessel1": np.array([0.5, -0.2]), "vessel2": np.array([-1.0, 0.3])}
        for _ in range(20):
            observations, rewards, terms, truncs, infos = parallel.step(actions)
            whole, reward, *_ = single.step(np.concatenate([actions["vessel1"], actions["vessel2"]]))
        for name, a in actions.items():
            error = infos[name]["slot_error_m"]
            assert rewards[name] == pytest.approx(-(error**2 + 0.01 * np.sum(a**2)), rel=1e-12)
        assert sum(rewards.values()) == pytest.approx(reward, rel=1e-12)  # the agents share the single reward out
        state = parallel.state()
        assert parallel.state_space.contains(state) and state[-1] == pytest.approx(0.2)
    finally:
        parallel.close(), single.close()


def test_the_episode_ends_for_every_agent_and_a_step_after_it_is_an_error():
    env = FormationParallelEnv("paper_triangle", "vessel2", plant="model", max_error_m=0.5, start_noise_m=2.0)
    env.reset(seed=1)
    for _ in range(1000):
        _, _, terms, truncs, _ = env.step({"vessel2": np.array([1.0, 1.0])})
        if any(terms.values()) or any(truncs.values()):
            break
    assert terms == {"vessel2": True} and env.agents == []
    with pytest.raises(FormationError, match="call reset"):
        env.step({"vessel2": np.zeros(2)})
    env.reset(seed=2)
    with pytest.raises(FormationError, match="no action for vessel2"):
        env.step({})
    with pytest.raises(FormationError, match="must be 2 numbers, got vessel2: \\(3,\\)"):
        env.step({"vessel2": np.zeros(3)})
    env.close()
    with pytest.raises(FormationError, match="call reset"):
        env.step({"vessel2": np.zeros(2)})
