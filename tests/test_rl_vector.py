"""The vector environment stepped in C against the Python single environment, its autoreset,
its registration with Gymnasium, and its errors."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")  # the [rl] extra (in [test] too)

from helpers import HAS_COMPILER, ROOT, every_disturbance, paper_scene  # noqa: E402

from formation_mj.config.catalog import scene_path  # noqa: E402
from formation_mj.config.scene import load_scene  # noqa: E402
from formation_mj.errors import FormationError  # noqa: E402
from formation_mj.rl import ENV_ID, FormationEnv, FormationVectorEnv  # noqa: E402
from formation_mj.rl.design import DIVERGED_REWARD  # noqa: E402

pytestmark = pytest.mark.skipif(not HAS_COMPILER, reason="the vector environment needs the native engine")


def short(scene, seconds: float):
    return dataclasses.replace(scene, simulation=dataclasses.replace(scene.simulation, duration=seconds))


def faulty(data: dict) -> None:
    """Every fault of the network and every disturbance kind (the draws depend on the seed)."""
    every_disturbance(data)
    data["network"] = {"position_noise_m": 0.01, "velocity_noise_m_s": 0.02, "delay_steps": 3,
                       "loss_probability": 0.2}


def run_both(scene, followers, copies: int, steps: int, seed: int, noise: float):
    """The vector environment's copies and a single environment seeded alike, given the same actions."""
    vector = FormationVectorEnv(copies, scene, followers, start_noise_m=noise)
    singles = [FormationEnv(scene, followers, start_noise_m=noise) for _ in range(copies)]
    try:
        obs, _ = vector.reset(seed=seed)
        for e, single in enumerate(singles):
            first, _ = single.reset(seed=seed + e)
            np.testing.assert_array_equal(obs[e], first)
        rng = np.random.default_rng(seed)
        for k in range(steps):
            actions = rng.uniform(-1.2, 1.2, vector.action_space.shape)  # beyond 1: clipped alike
            obs, rewards, terminated, truncated, infos = vector.step(actions)
            for e, single in enumerate(singles):
                o, r, term, trunc, info = single.step(actions[e])
                np.testing.assert_allclose(obs[e], o, rtol=1e-6, atol=1e-6)  # float32 of equal doubles
                np.testing.assert_allclose(infos["slot_errors_m"][e], info["slot_errors_m"], rtol=0, atol=1e-12)
                assert rewards[e] == pytest.approx(r, rel=1e-12, abs=1e-12)
                assert (terminated[e], truncated[e]) == (term, trunc)
                assert infos["reward_formation"][e] == pytest.approx(info["reward_formation"], rel=1e-12, abs=1e-12)
                assert infos["reward_input"][e] == pytest.approx(info["reward_input"], rel=1e-12, abs=1e-15)
    finally:
        vector.close()
        for single in singles:
            single.close()


def test_each_copy_runs_the_single_environments_episode_with_faults_and_disturbances():
    run_both(paper_scene(faulty), "all", copies=3, steps=250, seed=11, noise=0.4)


def test_each_copy_runs_the_single_environments_episode_in_a_changing_leader_frame_formation():
    """The agents' offsets d_ij(t) turn with the relayed frame; their slots with the true one;
    two agents given out of the topology's order."""
    scene = load_scene(scene_path("leader_frame_wedge"))
    order = scene.topology.order
    run_both(scene, [order[-1], order[2]], copies=2, steps=200, seed=3, noise=0.2)


def test_next_step_autoreset_starts_the_next_episode_as_a_single_environment_would():
    scene = short(paper_scene(), 0.05)  # five control periods
    vector = FormationVectorEnv(2, scene, "vessel1", start_noise_m=1.0)
    single = FormationEnv(scene, "vessel1", start_noise_m=1.0)
    try:
        vector.reset(seed=4)
        single.reset(seed=5)  # copy 1
        for _ in range(5):
            obs, rewards, terminated, truncated, _ = vector.step(np.zeros((2, 2)))
            single.step(np.zeros(2))
        assert truncated.all() and not terminated.any()
        obs, rewards, terminated, truncated, infos = vector.step(np.ones((2, 2)))  # ignored: they restart
        first, _ = single.reset()  # the single environment's next episode, drawn by the same generator
        np.testing.assert_array_equal(obs[1], first)
        assert np.all(rewards == 0.0) and not (terminated | truncated).any() and not infos["_slot_errors_m"].any()
        obs, *_ = vector.step(np.zeros((2, 2)))
        o, *_ = single.step(np.zeros(2))
        np.testing.assert_allclose(obs[1], o, rtol=1e-6, atol=1e-6)
    finally:
        vector.close(), single.close()


def test_same_step_autoreset_hands_the_last_observation_in_the_infos():
    scene = short(paper_scene(), 0.03)
    vector = FormationVectorEnv(2, scene, "vessel2", start_noise_m=0.5, autoreset_mode="same_step")
    single = FormationEnv(scene, "vessel2", start_noise_m=0.5)  # copy 0's episodes
    try:
        first, _ = vector.reset(seed=0)
        single.reset(seed=0)
        for _ in range(3):
            obs, rewards, terminated, truncated, infos = vector.step(np.zeros((2, 2)))
            last, _, _, _, info = single.step(np.zeros(2))
        assert truncated.all() and infos["_final_obs"].all()
        np.testing.assert_allclose(infos["final_obs"][0], last, rtol=1e-6, atol=1e-6)  # the episode's last
        np.testing.assert_allclose(infos["final_info"]["slot_errors_m"][0], info["slot_errors_m"], atol=1e-12)
        next_first, _ = single.reset()
        np.testing.assert_array_equal(obs[0], next_first)  # and the next one's first, in the same step
        obs, rewards, terminated, truncated, infos = vector.step(np.zeros((2, 2)))
        assert np.all(rewards != 0.0) and not truncated.any()  # stepped at once: no wasted step
    finally:
        vector.close(), single.close()


def test_a_copy_that_fails_terminates_alone_with_its_reason():
    vector = FormationVectorEnv(2, "paper_triangle", "vessel1")
    try:
        vector.reset(seed=0)
        vector._copies[1].plant.data.qvel[:] = np.nan  # a plant gone bad between two steps
        obs, rewards, terminated, truncated, infos = vector.step(np.zeros((2, 2)))
        assert terminated.tolist() == [False, True] and rewards[1] == DIVERGED_REWARD
        assert infos["_reason"].tolist() == [False, True] and infos["reason"][1]
        obs, rewards, terminated, truncated, infos = vector.step(np.zeros((2, 2)))  # copy 1 restarts
        assert rewards[1] == 0.0 and np.all(np.isfinite(obs))
    finally:
        vector.close()


def test_threads_change_no_bit():
    results = []
    for threads in (1, 2):
        vector = FormationVectorEnv(6, "paper_triangle", "all", start_noise_m=0.5, threads=threads)
        obs, _ = vector.reset(seed=2)
        rng = np.random.default_rng(0)
        rows = [obs]
        for _ in range(50):
            rows.append(vector.step(rng.uniform(-1, 1, vector.action_space.shape))[0])
        vector.close()
        results.append(np.array(rows))
    np.testing.assert_array_equal(results[0], results[1])


def test_gymnasium_builds_both_forms_from_the_registered_id():
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make(ENV_ID, followers="vessel1", start_noise_m=0.3)
    assert isinstance(env.unwrapped, FormationEnv)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()
    vector = gymnasium.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", followers="vessel1")
    assert isinstance(vector.unwrapped, FormationVectorEnv) and vector.num_envs == 3
    obs, _ = vector.reset(seed=0)
    assert obs.shape == (3, 13) and vector.observation_space.contains(obs)
    obs, rewards, terminated, truncated, infos = vector.step(vector.action_space.sample())
    assert rewards.shape == (3,) and obs.dtype == np.float32
    vector.close()
    synced = gymnasium.make_vec(ENV_ID, num_envs=2, vectorization_mode="sync", followers="vessel1")
    assert synced.reset(seed=0)[0].shape == (2, 13)
    synced.close()


def test_bad_options_and_misuse_are_one_line_errors():
    for kwargs, match in (({"num_envs": 0}, "num_envs"), ({"num_envs": 1000}, "num_envs"),
                          ({"plant": "model"}, "plant"), ({"autoreset_mode": "later"}, "autoreset_mode"),
                          ({"threads": 0}, "threads"), ({"followers": "vessel9"}, "unknown"),
                          ({"followers": ["vessel1", "vessel1"]}, "repeated"), ({"render_mode": "human"}, "render_mode")):
        with pytest.raises(FormationError, match=match):
            FormationVectorEnv(**{"num_envs": 2, **kwargs})
    with pytest.raises(FormationError, match="the law 'los'"):
        FormationVectorEnv(2, paper_scene(lambda d: d.update(controller={"law": "los"})))
    with pytest.raises(FormationError, match="crafts"):
        FormationVectorEnv(2, "otter_wedge")
    vector = FormationVectorEnv(2)
    with pytest.raises(FormationError, match="call reset"):
        vector.step(np.zeros((2, 4)))
    vector.reset(seed=0)
    with pytest.raises(FormationError, match="must be \\(2, 4\\) numbers"):
        vector.step(np.zeros(3))
    with pytest.raises(FormationError, match="finite"):
        vector.step(np.full((2, 4), np.nan))
    with pytest.raises(FormationError, match="render_mode"):
        vector.render()
    vector.close()
    with pytest.raises(FormationError, match="call reset"):
        vector.step(np.zeros((2, 4)))


@pytest.mark.parametrize("kind", ["FormationEnv", "FormationVectorEnv"])
def test_an_environment_never_closed_exits_without_a_traceback(kind):
    args = "'paper_triangle', 'vessel1'" if kind == "FormationEnv" else "2, 'paper_triangle', 'vessel1'"
    code = (f"import numpy as np\nfrom formation_mj.rl import {kind}\nenv = {kind}({args})\nenv.reset(seed=0)\n"
            f"env.step(env.action_space.sample())\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 0 and done.stderr == "", done.stderr


def test_rgb_array_frames_show_the_episode_so_far():
    env = gymnasium.make(ENV_ID, followers="vessel1", render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(100):
        env.step(np.array([1.0, 0.0], dtype=np.float32))
    frame = env.render()
    assert frame.shape == (360, 640, 3) and frame.dtype == np.uint8 and frame.std() > 5
    env.close()
    vector = FormationVectorEnv(2, followers="vessel1", start_noise_m=1.0, render_mode="rgb_array")
    vector.reset(seed=0)
    vector.step(np.zeros((2, 2)))
    frames = vector.render()
    assert len(frames) == 2 and frames[0].shape == (360, 640, 3) and not np.array_equal(frames[0], frames[1])
    vector.close()


def test_stable_baselines3s_adapter_hands_the_last_observation_and_marks_truncation():
    pytest.importorskip("stable_baselines3")  # the [train] extra, not a test dependency
    from formation_mj.rl.sb3 import FormationVecEnv

    venv = FormationVecEnv(2, scene=short(paper_scene(), 0.03), followers="vessel1", start_noise_m=0.5)
    try:
        venv.seed(7)
        first = venv.reset()
        single = FormationEnv(short(paper_scene(), 0.03), "vessel1", start_noise_m=0.5)
        np.testing.assert_array_equal(first[1], single.reset(seed=8)[0])
        single.close()
        for _ in range(3):
            obs, rewards, dones, infos = venv.step(np.zeros((2, 2)))
        assert dones.all() and infos[0]["TimeLimit.truncated"] and infos[0]["terminal_observation"].shape == (13,)
        assert not np.array_equal(infos[0]["terminal_observation"], obs[0])
    finally:
        venv.close()
