"""``FormationEnv``: a Gymnasium environment in which an agent commands followers of a scene.

Install the extra: ``pip install 'formation-mj[rl]'``. Registered as
``formation_mj/Formation-v0`` when ``formation_mj.rl`` is imported. The agent commands one,
several or all followers (``followers``); the other followers run the scene's law and the
leader its autopilot. Each step holds the action for one control period. The action,
observation, reward and episode are those of ``formation_mj.rl.design`` (units there); the
observation never holds a global position. ``info`` of a step: ``slot_errors_m`` (per
commanded follower, m), ``reward_formation`` and ``reward_input`` (the reward's two terms),
``tau`` (the scaled inputs held, m/s^2 and rad/s^2), and ``reason`` where the episode
ended because the plant or a controller failed.

``render_mode="rgb_array"``: ``render()`` returns the frame of the state now as the
videos draw it (``formation_mj.outputs.video``), trails and slots over the episode so far;
needs an OpenGL context (``MUJOCO_GL=egl`` headless).
"""

from __future__ import annotations

import weakref
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

from formation_mj import simulation
from formation_mj.closed_loop import ClosedLoop
from formation_mj.config.scene import Scene
from formation_mj.config.specs import run_spec
from formation_mj.control.broadcast import make_broadcast
from formation_mj.control.interface import FollowerLaw, Observation
from formation_mj.errors import ControllerSingularity, FormationError, LawFailed, PlantDiverged, ReferenceSingularity
from formation_mj.rl.design import DIVERGED_REWARD, EpisodeDesign
from formation_mj.rl.live_render import LiveRenderer

__all__ = ["FormationEnv"]


class _Agent(FollowerLaw):
    """A follower whose input is the agent's action; remembers what it observed."""

    def __init__(self, setup) -> None:
        super().__init__(setup)
        self.action = np.zeros(2)
        self.seen: Observation | None = None

    def step(self, observation: Observation) -> np.ndarray:
        self.seen = observation
        return self.action


def _close_all(held: dict[str, Any]) -> None:
    """Close what an environment holds (its loop and renderer); safe to call twice."""
    for key in ("loop", "renderer"):
        item = held.pop(key, None)
        if item is not None:
            item.__exit__(None, None, None)


class FormationEnv(gymnasium.Env):
    """Followers of a scene commanded by an agent (module docstring).

    Args:
        scene: a Scene, a scene file or a shipped scene's name (default ``"paper_triangle"``).
        followers: the followers the agent commands: ``"all"``, one name, or a list.
        plant: ``"mujoco"`` (default), ``"mujoco-fluid"`` or ``"model"``.
        start_noise_m, input_weight, max_error_m: ``formation_mj.rl.design.EpisodeDesign``.
        render_mode: None or ``"rgb_array"``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100}  # per instance: 1 / control period

    def __init__(self, scene: Scene | str | Path = "paper_triangle", followers: str | list[str] = "all", *,
                 plant: str = "mujoco", start_noise_m: float = 0.0, input_weight: float = 0.01,
                 max_error_m: float = 20.0, render_mode: str | None = None):
        self.design = EpisodeDesign.of(scene, followers, start_noise_m=start_noise_m, input_weight=input_weight,
                                       max_error_m=max_error_m)
        if render_mode not in (None, "rgb_array"):
            raise FormationError(f"render_mode: must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.base, self.commanded, self.limits = self.design.base, self.design.commanded, self.design.limits
        self.plant_name = plant
        self.action_space = self.design.action_space
        self.observation_space = self.design.observation_space
        self._held: dict[str, Any] = {}  # the loop (entered from reset to close) and the renderer
        self._finalizer = weakref.finalize(self, _close_all, self._held)  # at exit too, before teardown
        self._seeded = False  # whether reset was ever given a seed
        # a frame per step plays in real time (Gymnasium's RecordVideo reads this)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.base.simulation.control_period)}

    @property
    def _loop(self) -> ClosedLoop | None:
        return self._held.get("loop")

    # -- Gymnasium API ---------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """A new episode. ``seed`` seeds the environment's generator, which draws each
        episode's start noise and the seed of its disturbances, network faults and sea
        (later resets without a seed draw the next ones); an environment never given a
        seed runs its scene's own seed."""
        super().reset(seed=seed)
        self._seeded = self._seeded or seed is not None
        _close_all({"loop": self._held.pop("loop", None)})
        self.scene = self.design.episode_scene(self.np_random, self._seeded)
        spec = run_spec(self.scene)
        laws = spec.control.build_laws()
        setups = spec.control.follower_setups()
        self.agents = {}
        for name in self.commanded:
            self.agents[name] = laws[name] = _Agent(setups[name])
        self._held["loop"] = loop = ClosedLoop(spec, self.plant_name, laws=laws).__enter__()
        self.network = loop.network
        self.k = 0
        self.q, self.v = loop.observe()
        self._history = [self.q]
        if "renderer" in self._held:
            self._held["renderer"].restart(self.scene)
        return self._observation(), {}

    def step(self, action):
        loop = self._loop
        if loop is None:
            raise FormationError("FormationEnv.step: call reset() first (before the first step, and after close())")
        action = self.design.checked_action(action, "FormationEnv.step")
        tau_agent = action * self.limits
        for name, tau in zip(self.commanded, tau_agent):
            self.agents[name].action = tau
        info: dict[str, Any] = {"tau": tau_agent}
        try:
            tau = loop.control(self.q, self.v)
            loop.advance(tau)
        except (PlantDiverged, ControllerSingularity, ReferenceSingularity, LawFailed) as exc:
            info["reason"] = f"t = {self.k * self.scene.simulation.control_period:.3f} s: {exc}"
            info.update(slot_errors_m=self._slot_errors(), reward_formation=DIVERGED_REWARD, reward_input=0.0)
            return self._observation(), DIVERGED_REWARD, True, False, info  # the last trusted state
        self.k = loop.k
        self.q, self.v = loop.observe()
        self._history.append(self.q)
        errors = self._slot_errors()
        formation, effort = self.design.reward_terms(errors, action)
        info.update(slot_errors_m=errors, reward_formation=float(formation), reward_input=float(effort))
        terminated = bool(self.design.terminated(errors))
        truncated = self.k >= self.scene.simulation.control_steps
        return self._observation(), float(formation + effort), terminated, truncated, info

    def render(self):
        """The frame of the state now (``render_mode="rgb_array"``): (height, width, 3) uint8."""
        if self.render_mode != "rgb_array":
            raise FormationError(f"FormationEnv.render: render_mode is {self.render_mode!r}; "
                                 "make the environment with render_mode='rgb_array'")
        if self._loop is None:
            raise FormationError("FormationEnv.render: call reset() first")
        if "renderer" not in self._held:
            self._held["renderer"] = LiveRenderer(self.scene)
        period = self.scene.simulation.control_period
        return self._held["renderer"].frame(np.array(self._history), period,
                                            self.network.autopilot.initial_heading)

    def close(self) -> None:
        _close_all(self._held)

    # -- helpers -------------------------------------------------------------------------------
    def _slot_errors(self) -> np.ndarray:
        """|p_i - p_bar_i| of the commanded followers now, m."""
        t = self.k * self.scene.simulation.control_period
        slots = simulation.slots(self.scene, self.q[None], np.array([t]), self.network.autopilot.initial_heading)[0]
        order = self.scene.topology.order
        return np.array([np.linalg.norm(self.q[self.scene.names.index(n), :2] - slots[order.index(n)])
                         for n in self.commanded])

    def _observation(self) -> np.ndarray:
        parts = []
        t = self.k * self.scene.simulation.control_period
        for name in self.commanded:
            agent, i = self.agents[name], self.scene.names.index(name)
            links = self.scene.topology.neighbours(name)
            heading, v = self.q[i, 2], self.v[i]
            if agent.seen is None:  # before any instant: each neighbour's zero-input message
                messages = [make_broadcast(self.scene.models[self.scene.names.index(link.neighbour)],
                                           self.q[self.scene.names.index(link.neighbour), 2],
                                           self.v[self.scene.names.index(link.neighbour)], np.zeros(2))
                            for link in links]
            else:
                messages = list(agent.seen.messages)
            obs = Observation(t, heading, v, np.array([self.q[self.scene.names.index(link.neighbour), :2]
                                                       - self.q[i, :2] for link in links]), messages)
            offsets = agent.offsets(obs)
            d = offsets[:, 0] if offsets is not None else np.array([link.offset for link in links], dtype=float)
            row = [np.cos(heading), np.sin(heading), *v]
            for n in range(len(links)):
                row += [*obs.relative_positions[n], *d[n], *messages[n].velocity, *messages[n].acceleration]
            parts.append(np.asarray(row, dtype=np.float64))
        return np.concatenate(parts).astype(np.float32)
