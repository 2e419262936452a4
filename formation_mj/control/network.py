"""The whole formation's controllers for one control instant, with its sensors and radio.

This is the only place that sees global positions: it plays the role of each follower's
relative-position sensor (``p_j - p_i``) and of the radio that delivers broadcasts. The
leader computes first, then followers breadth-first from the leader, so a follower hears
its upstream neighbours' messages of the same instant. A message from a neighbour that
comes later in that order (a link closing a cycle) is the one it sent at the previous
instant; before any exists, the neighbour's zero-input message is used.

``NetworkFaults`` degrade the sensors and the radio: Gaussian noise on each measured
relative position and on each received broadcast velocity, a delay of whole control
periods, and independent loss of each message on each link, after which the follower
holds the last message it received on that link. Every draw is a pure function of the
scene's seed, the control instant, the link (its index in ``Topology.order``'s links) and
what it is for (``formation_mj.control.draws``; the native engine draws the same numbers), so a
run is reproducible and the same on either engine.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Mapping

import numpy as np

from formation_mj.control import draws
from formation_mj.control.broadcast import Broadcast, make_broadcast
from formation_mj.control.formation import Formation, received_frame
from formation_mj.control.interface import FollowerLaw, Observation
from formation_mj.control.leader import LeaderAutopilot
from formation_mj.control.topology import Topology
from formation_mj.dynamics.vessel import VesselModel

__all__ = ["NetworkController", "NetworkFaults", "MAX_DELAY_STEPS"]

MAX_DELAY_STEPS = 100_000  # control periods (1,000 s at 10 ms): every delayed instant is held in memory


@dataclasses.dataclass(frozen=True)
class NetworkFaults:
    """Sensor noise and radio faults (all zero: a perfect network)."""

    position_noise: float = 0.0  # std of each measured relative-position component, m
    velocity_noise: float = 0.0  # std of each received broadcast velocity component, m/s
    delay_steps: int = 0  # broadcast delay, control periods
    loss_probability: float = 0.0  # probability that one message on one link is lost
    seed: int = 0

    def __post_init__(self) -> None:
        from formation_mj.dynamics.vessel import ParameterError

        for name in ("position_noise", "velocity_noise"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ParameterError(f"must be >= 0, got {getattr(self, name)!r}", field=name)
        if not 0 <= self.delay_steps <= MAX_DELAY_STEPS:
            raise ParameterError(f"must be between 0 and {MAX_DELAY_STEPS}, got {self.delay_steps!r}",
                                 field="delay_steps")
        if not 0.0 <= self.loss_probability < 1.0:
            raise ParameterError(f"must be in [0, 1), got {self.loss_probability!r}", field="loss_probability")

    @property
    def perfect(self) -> bool:
        return self == NetworkFaults(seed=self.seed)


class NetworkController:
    """Leader autopilot plus one ``FollowerLaw`` per follower (``laws``, by name)."""

    def __init__(
        self,
        names: tuple[str, ...],
        models: tuple[VesselModel, ...],
        topology: Topology,
        autopilot: LeaderAutopilot,
        laws: Mapping[str, FollowerLaw],
        period: float,
        faults: NetworkFaults = NetworkFaults(),
        formation: Formation = Formation(),
    ):
        missing = set(topology.order) - set(laws)
        if missing:
            raise ValueError(f"no law for follower(s) {', '.join(sorted(missing))}")
        self.names = names
        self.faults = faults
        self.period = period
        self._instant = 0  # control instants stepped so far: the draws' counter
        self._sent: deque[dict[str, Broadcast]] = deque(maxlen=max(1, faults.delay_steps))
        self._held: dict[tuple[str, str], Broadcast] = {}
        self.models = dict(zip(names, models))
        self.index = {name: i for i, name in enumerate(names)}
        self.topology = topology
        self.autopilot = autopilot
        self.laws = dict(laws)
        self.leader_frame = formation.frame == "leader"  # the leader sends its reference heading; followers relay
        self._weights = {name: np.array([link.weight for link in topology.neighbours(name)]) for name in topology.order}
        self._perfect = faults.perfect
        heard = {link.neighbour for link in topology.links}
        self._plan = [(name, self.index[name], np.array([self.index[link.neighbour] for link in topology.neighbours(name)]),
                       [link.neighbour for link in topology.neighbours(name)], self.laws[name], name in heard)
                      for name in topology.order]
        self._previous: dict[str, Broadcast] = {}
        counts = [len(topology.neighbours(name)) for name in topology.order]
        self._first_link = dict(zip(topology.order, np.cumsum([0] + counts[:-1]).tolist()))

    def step(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Inputs of every vessel (N, 2), scene order, to hold until the next instant, from
        poses q (N, 3) and body velocities v (N, 3)."""
        tau = np.zeros((len(self.names), 2))
        leader_name = self.topology.leader
        leader = self.index[leader_name]
        tau[leader] = self.autopilot.step(t, q[leader, 2], v[leader])
        now = {leader_name: make_broadcast(self.models[leader_name], q[leader, 2], v[leader], tau[leader])}
        if self.leader_frame:
            now[leader_name] = dataclasses.replace(now[leader_name], frame=self.autopilot.frame(t, q[leader, 2]))
        perfect = self._perfect
        for name, i, neighbours, senders, law, heard in self._plan:
            messages = [now.get(sender) or self._message(sender, q, v) for sender in senders]
            relative = q[neighbours, :2] - q[i, :2]
            if not perfect:
                relative, messages = self._degrade(name, neighbours, relative, messages)
            observation = Observation(t, q[i, 2], v[i], relative, messages)
            out = np.asarray(law.step(observation), dtype=float)
            if out.shape != (2,):
                raise ValueError(f"{type(law).__name__}.step returned shape {out.shape} for {name}, expected (2,)")
            tau[i] = out
            if heard:  # a broadcast nobody listens to is not computed
                message = law.broadcast(observation, tau[i])
                if self.leader_frame:  # relay the formation frame as received
                    message = dataclasses.replace(message, frame=received_frame(self._weights[name], messages))
                now[name] = message
        self._previous = now
        self._sent.append(now)
        self._instant += 1
        return tau

    def _degrade(self, name, neighbours, relative, messages):
        """Delay, loss and noise on what follower ``name`` receives this instant.

        Draws for link ``l`` at instant ``k``: component 0 decides the loss, normal pairs 0
        and 1 the velocity noise (x, y), pairs 2 and 3 the position noise (x, y).
        """
        f, k = self.faults, self._instant
        relative = relative.copy()
        received = []
        for n, (j, message) in enumerate(zip(neighbours, messages)):
            link = self._first_link[name] + n
            sender, key = self.names[j], (name, self.names[j])
            if f.delay_steps and self._sent:  # the message of delay_steps ago (or the oldest one there is)
                message = self._sent[0].get(sender, message)
            if f.loss_probability and key in self._held and draws.uniform(f.seed, k, link, 0) < f.loss_probability:
                message = self._held[key]  # lost: hold the last one received on this link
            else:
                if f.velocity_noise:
                    noise = np.array([f.velocity_noise * draws.normal(f.seed, k, link, pair) for pair in (0, 1)])
                    message = dataclasses.replace(message, velocity=message.velocity + noise)
                self._held[key] = message
            if f.position_noise:
                relative[n] += [f.position_noise * draws.normal(f.seed, k, link, pair) for pair in (2, 3)]
            received.append(message)
        return relative, received

    def _message(self, name: str, q: np.ndarray, v: np.ndarray) -> Broadcast:
        """A message of a neighbour that has not computed this instant (a link closing a cycle)."""
        if name in self._previous:
            return self._previous[name]
        j = self.index[name]
        return make_broadcast(self.models[name], q[j, 2], v[j], np.zeros(2))
