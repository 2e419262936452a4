"""What every formation_mj environment shares: who the agent commands, what it sees, what it earns.

An ``EpisodeDesign`` is built once from a scene and the commanded followers. It fixes

- the **action**: per commanded follower two numbers in [-1, 1] (clipped), the scaled
  inputs ``tau = a * limit`` (tau1 m/s^2, tau2 rad/s^2) with the hull's actuator limits,
  10 m/s^2 and 10 rad/s^2 where it sets none (``DEFAULT_LIMITS``): the agent can never ask
  more than the hull can give;
- the **observation** of each commanded follower, what a ``FollowerLaw`` observes
  (``formation_mj.control.interface``) and never a global position: cos and sin of its
  heading, its body velocity (vx m/s, vy m/s, omega rad/s), then for each link, in the
  topology's order, the neighbour's relative position p_j - p_i (m), the link's offset
  d_ij(t) (m) and the velocity (m/s) and acceleration (m/s^2) of the broadcast the link
  delivered at the previous control instant (each neighbour's zero-input message before
  the first), world axes; ``5 + 8 * links`` float32 numbers;
- the **reward** of a step, ``-(sum_i e_i^2 + input_weight * sum_i |a_i|^2)`` over the
  commanded followers, with e_i = |p_i - p_bar_i| the slot error (8) after the step (m;
  the input term is dimensionless), and ``DIVERGED_REWARD`` for a step whose plant or
  controller failed; its two terms are reported in ``info``;
- the **episode**: it terminates when the plant or a controller fails or a commanded
  follower is ``max_error_m`` from its slot, and is truncated at the scene's duration.
  Each reset draws the episode's start noise and the seed of its disturbances, network
  faults and sea from the environment's generator (``episode_scene``).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
from gymnasium import spaces

from formation_mj.config.catalog import scene_path
from formation_mj.config.scene import Scene, load_scene
from formation_mj.errors import FormationError

__all__ = ["EpisodeDesign", "DEFAULT_LIMITS", "DIVERGED_REWARD"]

DEFAULT_LIMITS = (10.0, 10.0)  # |tau1| m/s^2, |tau2| rad/s^2 where a hull sets no actuator limit
DIVERGED_REWARD = -1e3  # a step whose plant diverged or whose controller met a singular point


def _number(label: str, value, least: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < least:
        raise FormationError(f"{label}: must be a finite number >= {least:g}, got {value!r}")
    return float(value)


@dataclasses.dataclass(frozen=True)
class EpisodeDesign:
    """The commanded followers of a scene and the episode's rules (module docstring).

    Build with ``EpisodeDesign.of``; fields:
        base: the scene every episode starts from.
        commanded: the followers the agent commands, in the order of its actions and observations.
        limits: (len(commanded), 2) the inputs an action of 1 commands, m/s^2 and rad/s^2.
        sizes: the observation's length of each commanded follower.
        start_noise_m: each reset moves every commanded follower's start by up to this on each axis, m.
        input_weight: the inputs' weight in the reward.
        max_error_m: a commanded follower this far from its slot ends the episode, m.
    """

    base: Scene
    commanded: tuple[str, ...]
    limits: np.ndarray
    sizes: tuple[int, ...]
    start_noise_m: float
    input_weight: float
    max_error_m: float

    @classmethod
    def of(cls, scene: Scene | str | Path, followers: str | list[str] | tuple[str, ...] = "all", *,
           start_noise_m: float = 0.0, input_weight: float = 0.01, max_error_m: float = 20.0) -> "EpisodeDesign":
        """``scene``: a Scene, a scene file or a shipped scene's name; ``followers``: ``"all"``,
        one name or a list. Bad values raise a one-line FormationError."""
        base = scene if isinstance(scene, Scene) else load_scene(scene_path(str(scene)))
        order = base.topology.order
        names = list(order) if followers == "all" else [followers] if isinstance(followers, str) else list(followers)
        unknown = [n for n in names if n not in order]
        if unknown or not names or len(set(names)) != len(names):
            raise FormationError(f"followers: unknown, repeated or none: {unknown or names} "
                                 f"(followers: {', '.join(order)})")
        noise = _number("start_noise_m", start_noise_m, 0.0)
        weight = _number("input_weight", input_weight, 0.0)
        bound = _number("max_error_m", max_error_m, 1e-9)
        hull = dict(zip(base.names, base.input_limits))
        limits = np.array([[x if np.isfinite(x) else d for x, d in zip(hull[n], DEFAULT_LIMITS)] for n in names])
        sizes = tuple(5 + 8 * len(base.topology.neighbours(n)) for n in names)
        return cls(base, tuple(names), limits, sizes, noise, weight, bound)

    # -- spaces -------------------------------------------------------------------------------
    @property
    def action_space(self) -> spaces.Box:
        return spaces.Box(-1.0, 1.0, shape=(2 * len(self.commanded),), dtype=np.float32)

    @property
    def observation_space(self) -> spaces.Box:
        return spaces.Box(-np.inf, np.inf, shape=(sum(self.sizes),), dtype=np.float32)

    # -- episodes -----------------------------------------------------------------------------
    def episode_scene(self, rng: np.random.Generator, reseed: bool) -> Scene:
        """The scene of a new episode: with ``reseed`` (the environment was given a seed),
        its own seed for disturbances, faults and sea drawn from ``rng``, else the base
        scene's; then the start noise (if any) drawn from ``rng``."""
        scene = self.base
        if reseed:
            drawn = int(rng.integers(0, 2**31 - 1))
            scene = dataclasses.replace(scene, simulation=dataclasses.replace(scene.simulation, seed=drawn),
                                        network=dataclasses.replace(scene.network, seed=drawn))
        if self.start_noise_m:
            vessels = tuple(dataclasses.replace(v, position=tuple(np.add(v.position, rng.uniform(
                -self.start_noise_m, self.start_noise_m, 2)).tolist())) if v.name in self.commanded else v
                for v in scene.vessels)
            scene = dataclasses.replace(scene, vessels=vessels)
        return scene

    def checked_action(self, action, where: str) -> np.ndarray:
        """(len(commanded), 2) the action as given, clipped to [-1, 1]; a wrong size or a
        non-finite number raises a one-line FormationError naming ``where``."""
        try:
            array = np.asarray(action, dtype=float).reshape(len(self.commanded), 2)
        except (TypeError, ValueError):
            raise FormationError(f"{where}: the action must be {2 * len(self.commanded)} numbers, "
                                 f"got {np.shape(action)}") from None
        if not np.all(np.isfinite(array)):
            raise FormationError(f"{where}: the action must be finite")
        return np.clip(array, -1.0, 1.0)

    def reward_terms(self, errors: np.ndarray, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(formation, input)`` terms of the reward, each (...,) over the last axes of
        ``errors`` (..., commanded) m and ``action`` (..., commanded, 2): ``-sum e^2`` and
        ``-input_weight * sum a^2``."""
        formation = -np.add.reduce(errors * errors, axis=-1)  # the ufuncs' own reductions: no wrapper per call
        return formation, -self.input_weight * np.add.reduce(action * action, axis=(-2, -1))

    def terminated(self, errors: np.ndarray) -> np.ndarray:
        """Whether a commanded follower is lost: a non-finite error or one above ``max_error_m``."""
        return ~np.logical_and.reduce(np.isfinite(errors), axis=-1) | np.logical_or.reduce(
            errors > self.max_error_m, axis=-1)
