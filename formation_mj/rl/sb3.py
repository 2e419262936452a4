"""stable-baselines3's ``VecEnv`` over ``FormationVectorEnv`` (``pip install 'formation-mj[train]'``).

stable-baselines3 resets a vector environment's finished copies in the step that ends
them and hands the last observation in ``infos[e]["terminal_observation"]``, and reads
``TimeLimit.truncated`` to bootstrap a truncated episode; this adapter runs the copies
with ``autoreset_mode="same_step"`` and translates. ``FormationVecEnv(n, scene=...,
followers=...)`` takes ``FormationVectorEnv``'s arguments.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from formation_mj.rl.vector import FormationVectorEnv

__all__ = ["FormationVecEnv"]


class FormationVecEnv(VecEnv):
    """``num_envs`` copies stepped in C, as stable-baselines3 steps a vector environment."""

    def __init__(self, num_envs: int = 8, **kwargs: Any):
        self.venv = FormationVectorEnv(num_envs, autoreset_mode="same_step", **kwargs)
        super().__init__(num_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        seeds = self._seeds if any(s is not None for s in self._seeds) else None
        obs, _ = self.venv.reset(seed=seeds)
        self._reset_seeds()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, rewards, terminated, truncated, infos = self.venv.step(self._actions)
        per_copy: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for key in ("slot_errors_m", "reward_formation", "reward_input"):
            for e in range(self.num_envs):
                per_copy[e][key] = infos[key][e]
        for e in np.flatnonzero(terminated | truncated):
            per_copy[e]["terminal_observation"] = infos["final_obs"][e]
            per_copy[e]["TimeLimit.truncated"] = bool(truncated[e] and not terminated[e])
        if "reason" in infos:
            for e in np.flatnonzero(infos["_reason"]):
                per_copy[e]["reason"] = infos["reason"][e]
        return obs, rewards.astype(np.float32), terminated | truncated, per_copy

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.venv, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        return [getattr(self.venv, method_name)(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]
