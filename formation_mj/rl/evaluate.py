"""Scores of a policy or a law on the same held-out episodes, as the environment counts them.

``episode_scores`` runs a policy (a function of the observation) through ``FormationEnv``;
``law_scores`` runs a ``FollowerLaw`` (the paper's, a baseline, one of yours) in the
commanded followers' place on the very episodes a ``FormationEnv`` seeded alike would
draw, with its inputs clipped to the agent's limits (``Saturated``), and sums the reward
of the environment from the recorded run. Both return one ``EpisodeScore`` per seed.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np
from gymnasium.utils import seeding

from formation_mj import simulation
from formation_mj.closed_loop import ClosedLoop
from formation_mj.config.specs import run_spec
from formation_mj.control.interface import FollowerLaw, Observation
from formation_mj.rl.design import DIVERGED_REWARD, EpisodeDesign
from formation_mj.rl.env import FormationEnv

__all__ = ["EpisodeScore", "Saturated", "episode_scores", "law_scores"]


@dataclasses.dataclass(frozen=True)
class EpisodeScore:
    """One episode: its return, the commanded followers' worst slot error at its end and
    their mean slot error over its last ``window_s`` (m), its length (s), whether it
    terminated, and the share of steps with an input at its limit."""

    seed: int
    episode_return: float
    final_error_m: float
    last_window_error_m: float
    duration_s: float
    terminated: bool
    saturated_share: float


def _score(seed: int, rewards: np.ndarray, errors: np.ndarray, actions: np.ndarray, period: float,
           terminated: bool, window_s: float) -> EpisodeScore:
    """``errors`` (K, commanded) after each step, ``actions`` (K, commanded, 2) normalised."""
    last = max(1, int(round(window_s / period)))
    return EpisodeScore(seed, float(np.sum(rewards)), float(np.max(errors[-1])), float(np.mean(errors[-last:])),
                        len(rewards) * period, terminated, float(np.mean(np.any(np.abs(actions) >= 1.0, axis=-1))))


def episode_scores(env: FormationEnv, policy: Callable[[np.ndarray], np.ndarray], seeds: Sequence[int],
                   window_s: float = 10.0) -> list[EpisodeScore]:
    """``policy(observation) -> action`` over one episode of ``env`` per seed (``reset(seed=s)``)."""
    scores = []
    period = env.base.simulation.control_period
    for seed in seeds:
        obs, _ = env.reset(seed=int(seed))
        rewards, errors, actions, done, terminated = [], [], [], False, False
        while not done:
            action = np.asarray(policy(obs), dtype=float)
            obs, reward, terminated, truncated, info = env.step(action)
            rewards.append(reward)
            errors.append(info["slot_errors_m"])
            actions.append(np.clip(action.reshape(-1, 2), -1.0, 1.0))
            done = terminated or truncated
        scores.append(_score(int(seed), np.array(rewards), np.array(errors), np.array(actions), period, terminated,
                             window_s))
    return scores


class Saturated(FollowerLaw):
    """A law whose inputs are clipped to ``limits`` (tau1 m/s^2, tau2 rad/s^2), as an agent's are."""

    def __init__(self, law: FollowerLaw, limits: np.ndarray):
        super().__init__(law.setup)
        self.law, self.limits = law, np.asarray(limits, dtype=float)

    def step(self, observation: Observation) -> np.ndarray:
        return np.clip(np.asarray(self.law.step(observation), dtype=float), -self.limits, self.limits)

    def broadcast(self, observation: Observation, tau: np.ndarray):
        return self.law.broadcast(observation, tau)

    def offsets(self, observation: Observation):
        return self.law.offsets(observation)


def law_scores(design: EpisodeDesign, law: str, seeds: Sequence[int], plant: str = "mujoco",
               window_s: float = 10.0) -> list[EpisodeScore]:
    """The law named ``law`` (``simulation.law_spec``) as the commanded followers, the rest as
    in the scene, on the first episode a ``FormationEnv`` of ``design`` draws after
    ``reset(seed=s)``; the reward of every step summed as ``FormationEnv.step`` sums it."""
    scores = []
    commanded = list(design.commanded)
    for seed in seeds:
        scene = design.episode_scene(seeding.np_random(int(seed))[0], reseed=True)
        spec = run_spec(scene)
        laws = spec.control.build_laws()
        theirs = simulation.follower_laws(scene, simulation.law_spec(scene, law))
        for name, limits in zip(commanded, design.limits):
            laws[name] = Saturated(theirs[name], limits)  # type: ignore[arg-type]
        with ClosedLoop(spec, plant, laws=laws) as loop:
            outcome = loop.run()
        poses, inputs = outcome.record["poses"], outcome.record["inputs"]
        period = scene.simulation.control_period
        slots = simulation.slots(scene, poses, np.arange(len(poses)) * period)
        order, index = scene.topology.order, [scene.names.index(n) for n in commanded]
        errors = np.linalg.norm(poses[1:, index, :2] - slots[1:, [order.index(n) for n in commanded]], axis=-1)
        actions = inputs[:-1, index] / design.limits
        lost = np.flatnonzero(design.terminated(errors))
        steps = int(lost[0]) + 1 if len(lost) else len(errors)
        formation, effort = design.reward_terms(errors[:steps], actions[:steps])
        rewards = formation + effort
        terminated = bool(len(lost)) or outcome.diverged
        if outcome.diverged and not len(lost):
            rewards = np.append(rewards, DIVERGED_REWARD)
        scores.append(_score(int(seed), rewards, errors[:steps], actions[:steps], period, terminated, window_s))
    return scores
