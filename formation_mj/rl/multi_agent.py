"""``FormationParallelEnv``: the PettingZoo form, one agent per commanded follower.

Needs ``pettingzoo`` (``pip install 'formation-mj[rl]'``). Every agent acts at every
control instant (a ``ParallelEnv``) and observes only its own follower's row of
``formation_mj.rl.design`` (what a ``FollowerLaw`` observes: decentralised execution);
its action is its follower's two normalised inputs and its reward
``-(e_i^2 + input_weight |a_i|^2)``, its own slot error and effort. ``state()`` is the
global state for a centralised critic: every vessel's pose (x m, y m, cos and sin of the
heading) and body velocity, every follower's slot p_bar_i (m), and the time (s). The
formation is one episode: it ends for every agent at once (a lost follower, a failed
plant or controller: terminated; the scene's duration: truncated). ``infos[agent]`` holds
its ``slot_error_m``, ``reward_formation`` and ``reward_input``, and ``reason`` where the
plant or a controller failed.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from formation_mj import simulation
from formation_mj.config.scene import Scene
from formation_mj.errors import FormationError
from formation_mj.rl.env import FormationEnv

__all__ = ["FormationParallelEnv"]


class FormationParallelEnv(ParallelEnv):
    """The followers of a scene as agents (module docstring); arguments as ``FormationEnv``."""

    metadata = {"name": "formation_mj_formation_v0", "render_modes": ["rgb_array"], "render_fps": 30,
                "is_parallelizable": True}

    def __init__(self, scene: Scene | str | Path = "paper_triangle", followers: str | list[str] = "all", *,
                 plant: str = "mujoco", start_noise_m: float = 0.0, input_weight: float = 0.01,
                 max_error_m: float = 20.0, render_mode: str | None = None):
        self.env = FormationEnv(scene, followers, plant=plant, start_noise_m=start_noise_m,
                                input_weight=input_weight, max_error_m=max_error_m, render_mode=render_mode)
        design = self.env.design
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": self.env.metadata["render_fps"]}
        self.possible_agents = list(design.commanded)
        self.agents: list[str] = []
        ends = np.cumsum((0,) + design.sizes)
        self._rows = {name: slice(int(a), int(b)) for name, a, b in zip(self.possible_agents, ends[:-1], ends[1:])}
        n, f = len(design.base.names), len(design.base.topology.order)
        self.state_space = spaces.Box(-np.inf, np.inf, shape=(7 * n + 2 * f + 1,), dtype=np.float32)

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent: str) -> spaces.Box:
        rows = self._rows[agent]
        return spaces.Box(-np.inf, np.inf, shape=(rows.stop - rows.start,), dtype=np.float32)

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent: str) -> spaces.Box:
        return spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, _ = self.env.reset(seed=seed, options=options)
        self.agents = list(self.possible_agents)
        return self._split(obs), {name: {} for name in self.agents}

    def step(self, actions: dict[str, Any]):
        if not self.agents:
            raise FormationError("FormationParallelEnv.step: no episode running: call reset() first "
                                 "(before the first step, after an episode ended, and after close())")
        missing = [name for name in self.agents if name not in actions]
        if missing:
            raise FormationError(f"FormationParallelEnv.step: no action for {', '.join(missing)}")
        try:
            action = np.concatenate([np.asarray(actions[name], dtype=float).reshape(2)
                                     for name in self.possible_agents])
        except (TypeError, ValueError):
            raise FormationError("FormationParallelEnv.step: each agent's action must be 2 numbers, got "
                                 + ", ".join(f"{name}: {np.shape(actions[name])}" for name in self.possible_agents))

        obs, _, terminated, truncated, info = self.env.step(action)
        design = self.env.design
        clipped = np.clip(action.reshape(-1, 2), -1.0, 1.0)
        errors = info["slot_errors_m"]
        rewards, infos = {}, {}
        for a, name in enumerate(self.possible_agents):
            formation, effort = design.reward_terms(errors[a:a + 1], clipped[a:a + 1])
            failed = "reason" in info
            rewards[name] = float(info["reward_formation"]) if failed else float(formation + effort)
            infos[name] = {"slot_error_m": float(errors[a]), "reward_formation": float(formation),
                           "reward_input": float(effort), **({"reason": info["reason"]} if failed else {})}
        observations = self._split(obs)
        terminations = {name: bool(terminated) for name in self.agents}
        truncations = {name: bool(truncated) for name in self.agents}
        if terminated or truncated:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        env = self.env
        scene, q, v = env.scene, env.q, env.v
        t = env.k * scene.simulation.control_period
        slots = simulation.slots(scene, q[None], np.array([t]), env.network.autopilot.initial_heading)[0]
        pose = np.c_[q[:, :2], np.cos(q[:, 2]), np.sin(q[:, 2])]
        return np.concatenate([pose.ravel(), v.ravel(), slots.ravel(), [t]]).astype(np.float32)

    def render(self):
        return self.env.render()

    def close(self) -> None:
        self.agents = []
        self.env.close()

    def _split(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        return {name: obs[self._rows[name]] for name in self.possible_agents}
