"""``FormationVectorEnv``: copies of a scene stepped together by the compiled loop (fleet.c).

Each copy is a MuJoCo plant of the scene with the native forces, and its network of the
paper's law packed for ``fm_step_copies``: one call advances every copy by one control
period, the commanded followers ("agents") holding the actions' inputs and every other
follower running the paper's law in C, then writes each copy's observations and slot
errors. Actions, observations, rewards and episodes are ``formation_mj.rl.design``'s, and
a copy seeded s runs exactly the episodes of a ``FormationEnv`` seeded s given the same
actions (``tests/test_rl_vector.py``). Copy e of ``reset(seed=s)`` is seeded ``s + e``.

Autoreset is Gymnasium's ``NEXT_STEP`` by default: the step after a copy's episode ended
resets it (its action is ignored) and returns its first observation, reward 0, neither
terminated nor truncated. With ``autoreset_mode="same_step"`` (what stable-baselines3's
vector environments do) a copy whose episode ends is reset in the same step: the step
returns its next episode's first observation, and the last one in ``infos["final_obs"]``
(and that copy's info in ``infos["final_info"]``).

It needs the native engine (a C compiler), the paper's law as the scene's law, and the
paper's hulls (crafts run their own loop): ``gymnasium.make_vec`` with
``vectorization_mode="sync"`` vectorises ``FormationEnv`` for any other scene.
"""

from __future__ import annotations

import os
import weakref
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from formation_mj.closed_loop import NativeStatus, native_reason
from formation_mj.config.scene import Scene
from formation_mj.config.specs import run_spec
from formation_mj.control.controller import PaperLaw
from formation_mj.errors import FormationError, NativeUnavailable
from formation_mj.native.loop import CompiledCopies
from formation_mj.plants.mujoco_plant import MujocoPlant
from formation_mj.rl.design import DIVERGED_REWARD, EpisodeDesign
from formation_mj.rl.live_render import LiveRenderer

__all__ = ["FormationVectorEnv", "MAX_COPIES"]

MAX_COPIES = 200  # fleet.c registers at most 256 native plants in one process
MIN_COPIES_PER_THREAD = 32  # fewer copies per thread: starting threads cost more than they saved (BENCHMARKS.md)


class _Copy:
    """One copy's plant (entered) and packed loop, its generator and its episode's scene."""

    def __init__(self, design: EpisodeDesign, rng: np.random.Generator, reseed: bool):
        from formation_mj.native.loop import pack_loop

        self.scene = design.episode_scene(rng, reseed)
        spec = run_spec(self.scene)
        plant = MujocoPlant(spec.plant, engine="native").__enter__()
        self.plant: MujocoPlant | None = plant
        self.packed = pack_loop(spec.control, plant.spec, plant.compiled, plant.fluid, plant.held_thrust,
                                agents=design.commanded)
        self.model, self.data = plant.model, plant.data
        self.steps = self.scene.simulation.control_steps

    def close(self) -> None:
        if self.plant is not None:
            self.plant.__exit__(None, None, None)
            self.plant = None


def _close_copies(copies: list) -> None:
    for copy in copies:
        if copy is not None:
            copy.close()


class FormationVectorEnv(VectorEnv):
    """``num_envs`` copies of a scene whose agents' inputs come from a batch of actions.

    Args:
        num_envs: copies (1 to ``MAX_COPIES``).
        scene, followers, start_noise_m, input_weight, max_error_m: as ``FormationEnv``.
        plant: ``"mujoco"`` only (the compiled loop's plant).
        render_mode: None or ``"rgb_array"`` (``render`` returns one frame per copy).
        autoreset_mode: ``"next_step"`` (default) or ``"same_step"`` (module docstring).
        threads: threads that step the copies (default: one per core, at most one per
            ``MIN_COPIES_PER_THREAD`` copies); the results do not depend on it.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 8, scene: Scene | str | Path = "paper_triangle",
                 followers: str | list[str] = "all", *, plant: str = "mujoco", start_noise_m: float = 0.0,
                 input_weight: float = 0.01, max_error_m: float = 20.0, render_mode: str | None = None,
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP, threads: int | None = None):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or not 1 <= num_envs <= MAX_COPIES:
            raise FormationError(f"num_envs: must be a whole number from 1 to {MAX_COPIES}, got {num_envs!r}")
        if plant != "mujoco":
            raise FormationError(f"plant: the vector environment runs the mujoco plant in C, got {plant!r} "
                                 "(vectorization_mode='sync' vectorises FormationEnv on any plant)")
        if render_mode not in (None, "rgb_array"):
            raise FormationError(f"render_mode: must be None or 'rgb_array', got {render_mode!r}")
        self.design = design = EpisodeDesign.of(scene, followers, start_noise_m=start_noise_m,
                                                input_weight=input_weight, max_error_m=max_error_m)
        base = design.base
        spec = run_spec(base)
        law, crafts = spec.control.law, spec.plant.has_crafts
        if law.factory is not PaperLaw or crafts:
            raise FormationError(f"{base.name}: the vector environment runs the paper's law on the paper's hulls "
                                 "in C; this scene has " + ("crafts" if crafts else f"the law {law.name!r}")
                                 + " (vectorization_mode='sync' vectorises FormationEnv for it)")
        modes = {"nextstep": AutoresetMode.NEXT_STEP, "samestep": AutoresetMode.SAME_STEP}
        key = autoreset_mode.value if isinstance(autoreset_mode, AutoresetMode) else str(autoreset_mode)
        mode = modes.get(key.replace("_", "").lower())
        if mode is None:
            raise FormationError(f"autoreset_mode: must be 'next_step' or 'same_step' (or Gymnasium's "
                                 f"AutoresetMode of either), got {autoreset_mode!r}")
        self.metadata = {**self.metadata, "autoreset_mode": mode,
                         "render_fps": round(1.0 / base.simulation.control_period)}
        if threads is None:
            threads = max(1, min(os.cpu_count() or 1, num_envs // MIN_COPIES_PER_THREAD))
        if isinstance(threads, bool) or not isinstance(threads, int) or not 1 <= threads <= num_envs:
            raise FormationError(f"threads: must be a whole number from 1 to num_envs ({num_envs}), got {threads!r}")
        self.num_envs, self.render_mode, self.threads = num_envs, render_mode, threads
        order = base.topology.order
        agents = np.array([order.index(name) for name in design.commanded], np.int32)
        try:
            self._c = CompiledCopies(num_envs, len(base.names), agents, sum(design.sizes), threads)
        except NativeUnavailable as exc:
            raise FormationError(f"the vector environment needs the native engine: {exc}") from None
        self.single_action_space, self.single_observation_space = design.action_space, design.observation_space
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self._ended = np.zeros(num_envs, bool)
        self._copies: list[_Copy | None] = [None] * num_envs
        self._finalizer = weakref.finalize(self, _close_copies, self._copies)  # at exit too
        # each copy's generator, as a FormationEnv's: random until reset gives it a seed, which
        # then also draws each episode's seed of disturbances, faults and sea
        self._rngs = [seeding.np_random()[0] for _ in range(num_envs)]
        self._seeded = [False] * num_envs
        self._history: list[list[np.ndarray]] = [[] for _ in range(num_envs)]
        self._renderers: dict[int, LiveRenderer] = {}  # by copy, made at its first render
        self._k = np.zeros(num_envs, np.int64)  # control instants of each copy's episode so far
        self._steps = np.zeros(num_envs, np.int64)  # and of its whole episode
        self._period = base.simulation.control_period
        self._same_step = mode == AutoresetMode.SAME_STEP
        self._closed_or_new = True  # step needs a reset first

    # -- copies ---------------------------------------------------------------------------------
    def _restart(self, e: int) -> None:
        """Copy e's next episode (its generator draws it), observed at its start."""
        old = self._copies[e]
        if old is not None:
            old.close()
        self._copies[e] = None
        copy = _Copy(self.design, self._rngs[e], self._seeded[e])
        self._copies[e] = copy
        self._c.attach(e, copy.plant, copy.packed)
        self._k[e], self._steps[e] = 0, copy.steps
        if self.render_mode:
            self._history[e] = [self._c.q[e].copy()]
            if e in self._renderers:
                self._renderers[e].restart(copy.scene)

    # -- Gymnasium API ----------------------------------------------------------------------------
    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        """Every copy's new episode. ``seed``: an int (copy e gets ``seed + e``), one per copy,
        or None (each copy's generator goes on; a copy never seeded runs the scene's own
        seed, and draws any start noise from a random generator, as ``FormationEnv``)."""
        if seed is not None:
            seeds = [seed + e for e in range(self.num_envs)] if isinstance(seed, int) else list(seed)
            if len(seeds) != self.num_envs:
                raise FormationError(f"reset: {len(seeds)} seeds for {self.num_envs} copies")
            for e, s in enumerate(seeds):
                if s is not None:
                    self._rngs[e], self._seeded[e] = seeding.np_random(s)[0], True
        for e in range(self.num_envs):
            self._restart(e)
        self._ended[:] = False
        self._closed_or_new = False
        return self._c.obs.astype(np.float32), {}

    def step(self, actions):
        if self._closed_or_new:
            raise FormationError("FormationVectorEnv.step: call reset() first (before the first step, and after close())")
        design, na, c = self.design, len(self.design.commanded), self._c
        try:
            batch = np.asarray(actions, dtype=float).reshape(self.num_envs, na, 2)
        except (TypeError, ValueError):
            raise FormationError(f"FormationVectorEnv.step: the actions must be ({self.num_envs}, {2 * na}) numbers, "
                                 f"got {np.shape(actions)}") from None
        if not np.isfinite(batch).all():
            raise FormationError("FormationVectorEnv.step: the actions must be finite")
        action = np.clip(batch, -1.0, 1.0)
        np.multiply(action, design.limits, out=c.tau)
        ended = self._ended
        if ended.any():  # NEXT_STEP autoreset: this step only starts their next episode
            for e in np.flatnonzero(ended):
                self._restart(int(e))
        c.step(ended)
        stepped = ~ended
        formation, effort = design.reward_terms(c.errors, action)
        failed = stepped & (c.status != NativeStatus.OK.value)
        rewards = np.where(stepped, formation + effort, 0.0)
        terminated = stepped & design.terminated(c.errors)
        self._k += stepped & ~failed
        truncated = stepped & ~failed & (self._k >= self._steps)
        if self.render_mode:
            for e in np.flatnonzero(stepped & ~failed):
                self._history[e].append(c.q[e].copy())
        infos: dict[str, Any] = {"slot_errors_m": c.errors.copy(), "reward_formation": formation,
                                 "reward_input": effort, "tau": c.tau.copy()}
        if failed.any():
            rewards[failed] = infos["reward_formation"][failed] = DIVERGED_REWARD
            effort[failed] = 0.0
            terminated |= failed
            reasons = np.full(self.num_envs, None, dtype=object)
            for e in np.flatnonzero(failed):
                copy = self._copies[e]
                problem = copy.plant.problem() if copy is not None and copy.plant is not None else ""
                reasons[e] = native_reason(int(c.status[e]), self._k[e] * self._period, 0.0, problem)
            infos["reason"], infos["_reason"] = reasons, failed
        for key in ("slot_errors_m", "reward_formation", "reward_input", "tau"):
            infos["_" + key] = stepped
        self._ended = terminated | truncated
        obs = c.obs.astype(np.float32)
        if self._same_step and self._ended.any():
            over = np.flatnonzero(self._ended)
            infos["final_info"] = {key: value.copy() for key, value in infos.items()}
            infos["final_obs"] = np.full(self.num_envs, None, dtype=object)
            infos["final_obs"][over] = list(obs[over])
            infos["_final_obs"] = infos["_final_info"] = self._ended.copy()
            for e in over:
                self._restart(int(e))
            obs[over] = c.obs[over]
            self._ended = np.zeros(self.num_envs, bool)
        return obs, rewards, terminated, truncated, infos

    def render(self):
        """One (height, width, 3) uint8 frame per copy, of its state now (``render_mode="rgb_array"``)."""
        if self.render_mode != "rgb_array":
            raise FormationError(f"FormationVectorEnv.render: render_mode is {self.render_mode!r}; "
                                 "make the environment with render_mode='rgb_array'")
        frames = []
        for e, copy in enumerate(self._copies):
            if copy is None:
                raise FormationError("FormationVectorEnv.render: call reset() first")
            if e not in self._renderers:
                self._renderers[e] = LiveRenderer(copy.scene)
            frames.append(self._renderers[e].frame(np.array(self._history[e]), copy.scene.simulation.control_period,
                                               None))
        return tuple(frames)

    def close_extras(self, **kwargs) -> None:
        self._closed_or_new = True
        _close_copies(self._copies)
        self._copies[:] = [None] * self.num_envs
        for renderer in self._renderers.values():
            renderer.__exit__(None, None, None)
        self._renderers.clear()
