"""Test helpers: scenes from the shipped paper scene, and the held-input network in continuous time."""

from __future__ import annotations

import copy
import os
import shutil
import tomllib
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from formation_mj.config.scene import Scene, parse_scene
from formation_mj.control.broadcast import make_broadcast
from formation_mj.control.controller import error_terms
from formation_mj.control.formation import link_offsets
from formation_mj.control.leader import LeaderAutopilot
from formation_mj.control.reference import ReferenceGenerator
from formation_mj.dynamics.disturbances import DisturbanceField
from formation_mj.dynamics.vessel import derivative

ROOT = Path(__file__).resolve().parents[1]
# Where a C compiler exists the native engine must build: a fleet.c that does not compile
# fails the native tests instead of skipping them (and auto would silently run Python).
HAS_COMPILER = bool(os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")) and \
    os.environ.get("FORMATION_MJ_NATIVE", "1") != "0"
PAPER_SCENE = ROOT / "scenes" / "paper_triangle.toml"


# One disturbance of every kind on every vessel between them (for the engine comparisons).
EVERY_DISTURBANCE = (
    {"vessel": "vessel1", "axis": "x", "kind": "constant", "bound": 0.05},
    {"vessel": "vessel2", "axis": "y", "kind": "sinusoid", "bound": 0.05, "frequency_hz": 0.2, "phase_deg": 30.0},
    {"vessel": "vessel1", "axis": "yaw", "kind": "random", "bound": 0.05, "frequency_hz": 1.0},
    {"vessel": "vessel2", "axis": "x", "kind": "step", "bound": -0.05, "start_s": 1.0},
    {"vessel": "vessel0", "axis": "yaw", "kind": "gust", "bound": 0.05, "start_s": 2.0, "duration_s": 1.5},
)


def every_disturbance(data: dict) -> None:
    """Edit a scene dict (``paper_scene``) to carry EVERY_DISTURBANCE."""
    data["disturbances"] = copy.deepcopy(list(EVERY_DISTURBANCE))


def paper_data() -> dict:
    with open(PAPER_SCENE, "rb") as f:
        return tomllib.load(f)


def paper_scene(edit=None) -> Scene:
    """The paper scene, optionally edited as a TOML dict by ``edit(data)``."""
    data = copy.deepcopy(paper_data())
    if edit is not None:
        edit(data)
    return parse_scene(data, str(PAPER_SCENE))


class HeldInputNetwork:
    """The network in continuous time over one control period with every input held.

    Vessels follow (1a)-(1b) in body-frame form (``vessel.derivative``, independent of the
    plants' world-frame form); each follower's theta_bar is integrated exactly as an
    ODE state, and its neighbours' derivatives come from their states. The result is the
    exact continuous reference that the sampled generator approximates, so z(t) can be
    differentiated numerically.
    """

    def __init__(self, scene: Scene, t0: float, q: np.ndarray, v: np.ndarray, theta_bar: dict, tau: np.ndarray):
        self.scene = scene
        self.names = scene.names
        self.models = scene.models
        self.tau = tau
        self.field = DisturbanceField(scene.names, scene.disturbances, scene.simulation.seed)
        self.followers = scene.topology.order
        self.generators = {
            name: ReferenceGenerator(self.models[self.names.index(name)], scene.topology.neighbours(name), scene.reference)
            for name in self.followers
        }
        x0 = np.concatenate([np.hstack([q, v]).ravel(), [theta_bar[n] for n in self.followers]])
        self.solution = solve_ivp(
            self._rhs, (t0, t0 + scene.simulation.control_period), x0,
            method="DOP853", rtol=1e-13, atol=1e-13, dense_output=True,
        )
        assert self.solution.success

    def _unpack(self, x):
        n = len(self.names)
        states = x[: 6 * n].reshape(n, 6)
        return states[:, :3], states[:, 3:], dict(zip(self.followers, x[6 * n :]))

    def references(self, q, v, theta_bar, t):
        formation = self.scene.formation
        frame = None
        if formation.frame == "leader":  # the leader's scheduled heading, exact in continuous time
            leader = self.scene.leader
            autopilot = LeaderAutopilot(self.models[self.names.index(leader.vessel)], leader.schedule,
                                        leader.autopilot_gain)
            frame = autopilot.frame(t, self.scene.vessels[self.names.index(leader.vessel)].heading)
        out = {}
        for name in self.followers:
            i = self.names.index(name)
            gen = self.generators[name]
            idx = [self.names.index(link.neighbour) for link in gen.links]
            msgs = [make_broadcast(self.models[j], q[j, 2], v[j], self.tau[j]) for j in idx]
            offsets = None if formation.constant else link_offsets(formation, gen.links, t, frame)
            gen.heading = theta_bar[name]
            out[name] = gen.update(q[i, 2], q[idx, :2] - q[i, :2], msgs, offsets)
        return out

    def _rhs(self, t, x):
        q, v, theta_bar = self._unpack(x)
        delta = self.field(t)
        d = [derivative(t, np.concatenate([q[i], v[i]]), self.tau[i], self.models[i], delta[i]) for i in range(len(q))]
        refs = self.references(q, v, theta_bar, t)
        return np.concatenate([np.ravel(d), [refs[n].omega for n in self.followers]])

    def at(self, t: float, name: str):
        """``(z, psi, drift, v_i, reference)`` of follower ``name`` at time t."""
        q, v, theta_bar = self._unpack(self.solution.sol(t))
        ref = self.references(q, v, theta_bar, t)[name]
        i = self.names.index(name)
        z, psi, _, drift = error_terms(self.models[i], self.scene.gains, q[i, 2], v[i], ref)
        return z, psi, drift, v[i], ref


def random_maneuver(plant, seconds: float, seed: int) -> np.ndarray:
    """Drive a craft plant with shaft commands that change every second (turns both ways,
    astern: uniform between 0.8 of the astern limit and the ahead limit); its final poses."""
    low, high = plant.fleet.command_limits()
    rng = np.random.default_rng(seed)
    with plant:
        for _ in range(int(seconds)):
            plant.set_commands(rng.uniform(0.8 * low, high))
            plant.advance_commands(1.0)
    return plant.state()[0]
