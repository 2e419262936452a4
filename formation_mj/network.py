"""The whole formation's controllers for one control instant, with its sensors and radio.

This is the only place that sees global positions: it plays the role of each follower's
relative-position sensor (``p_j - p_i``) and of the radio that delivers broadcasts. The
leader computes first, then followers breadth-first from the leader, so a follower hears
its upstream neighbours' messages of the same instant. A message from a neighbour that
comes later in that order (a link closing a cycle) is the one it sent at the previous
instant; before any exists, the neighbour's zero-input message is used.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from formation_mj.broadcast import Broadcast, make_broadcast
from formation_mj.controller import ControlOutput, FollowerController, Gains
from formation_mj.leader import LeaderAutopilot
from formation_mj.reference import ReferenceOptions
from formation_mj.topology import Topology
from formation_mj.vessel import VesselModel

__all__ = ["NetworkController", "NetworkOutput"]


@dataclasses.dataclass(frozen=True)
class NetworkOutput:
    """Inputs for every vessel and the followers' diagnostics at one instant.

    Attributes:
        tau: scaled inputs of every vessel in scene order, shape (N, 2).
        followers: each follower's ControlOutput, in ``Topology.order``.
    """

    tau: np.ndarray
    followers: dict[str, ControlOutput]


class NetworkController:
    """Leader autopilot plus one FollowerController per follower."""

    def __init__(
        self,
        names: tuple[str, ...],
        models: tuple[VesselModel, ...],
        topology: Topology,
        autopilot: LeaderAutopilot,
        gains: Gains,
        reference_options: ReferenceOptions,
        period: float,
    ):
        self.names = names
        self.models = dict(zip(names, models))
        self.index = {name: i for i, name in enumerate(names)}
        self.topology = topology
        self.autopilot = autopilot
        self.followers = {
            name: FollowerController(self.models[name], topology.neighbours(name), gains, reference_options, period)
            for name in topology.order
        }
        self._neighbour_index = {
            name: np.array([self.index[link.neighbour] for link in topology.neighbours(name)])
            for name in topology.order
        }
        self._previous: dict[str, Broadcast] = {}

    def step(self, t: float, q: np.ndarray, v: np.ndarray) -> NetworkOutput:
        """Inputs to hold until the next instant, from poses q (N, 3) and body velocities v (N, 3)."""
        tau = np.zeros((len(self.names), 2))
        leader = self.index[self.topology.leader]
        tau[leader] = self.autopilot.step(t, q[leader, 2], v[leader])
        now = {self.topology.leader: make_broadcast(self.models[self.topology.leader], q[leader, 2], v[leader], tau[leader])}
        outputs: dict[str, ControlOutput] = {}
        for name in self.topology.order:
            i = self.index[name]
            neighbours = self._neighbour_index[name]
            messages = [self._message(self.names[j], now, q, v) for j in neighbours]
            relative = q[neighbours, :2] - q[i, :2]
            out = self.followers[name].step(q[i, 2], v[i], relative, messages)
            tau[i] = out.tau
            now[name] = out.broadcast
            outputs[name] = out
        self._previous = now
        return NetworkOutput(tau, outputs)

    def _message(self, name: str, now: dict[str, Broadcast], q: np.ndarray, v: np.ndarray) -> Broadcast:
        if name in now:
            return now[name]
        if name in self._previous:
            return self._previous[name]
        j = self.index[name]
        return make_broadcast(self.models[name], q[j, 2], v[j], np.zeros(2))
