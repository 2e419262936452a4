"""Reinforcement learning on the testbed's scenes (``pip install 'formation-mj[rl]'``).

Importing this package registers with Gymnasium

- ``formation_mj/Formation-v0``: ``FormationEnv`` (an agent commands followers of a scene),
  whose vector entry point is ``FormationVectorEnv`` (copies of the scene stepped together
  in C): ``gymnasium.make_vec("formation_mj/Formation-v0", num_envs=N,
  vectorization_mode="vector_entry_point", scene=...)``.

``formation_mj.rl.multi_agent.FormationParallelEnv`` is the PettingZoo form (one agent per
follower; needs ``pettingzoo``). The action, observation, reward and episode of all three
are ``formation_mj.rl.design``'s (docs/rl.md).
"""

from __future__ import annotations

import gymnasium

from formation_mj.rl.design import EpisodeDesign
from formation_mj.rl.env import FormationEnv
from formation_mj.rl.vector import FormationVectorEnv

__all__ = ["FormationEnv", "FormationVectorEnv", "EpisodeDesign", "ENV_ID"]

ENV_ID = "formation_mj/Formation-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="formation_mj.rl.env:FormationEnv",
                       vector_entry_point="formation_mj.rl.vector:FormationVectorEnv")
