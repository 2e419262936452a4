"""The follower-controller interface: what a decentralised follower may know and do.

A *law* is a class deriving from ``FollowerLaw``. The testbed builds one instance per
follower, ``Law(setup, **parameters)``, from a ``FollowerSetup`` (the follower's name,
its nominal model, its links with weights and offsets, the control period, its actuator
limits and the scene's reference options) and the scene's ``[controller.parameters]``.
At every control instant it calls ``step(observation)`` with an ``Observation`` (time,
own heading and body velocity, neighbours' relative positions and broadcasts) and holds
the returned ``(tau1, tau2)`` until the next instant. Nothing in either gives a global
position: the relative positions are measured by the follower's sensor, the broadcasts
are what its neighbours chose to send (``FollowerLaw.broadcast``).

The paper's controller (``formation_mj.control.controller.PaperLaw``) is one such law.
Laws are named in scenes by ``[controller] law`` (``formation_mj.control.laws``); the
batched form of this interface, one call for many followers, is
``formation_mj.control.batch.BatchLaw``.
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Mapping
from typing import Any, ClassVar, NamedTuple

import numpy as np

from formation_mj.control.broadcast import Broadcast, make_broadcast
from formation_mj.control.formation import Formation, link_offsets, received_frame
from formation_mj.control.reference import ReferenceOptions
from formation_mj.control.topology import Link
from formation_mj.dynamics.vessel import VesselModel
from formation_mj.errors import ParameterError

__all__ = ["FollowerSetup", "Observation", "FollowerLaw", "slot_offsets"]

@dataclasses.dataclass(frozen=True)
class FollowerSetup:
    """What a follower knows before it starts (fixed for the run).

    Attributes:
        name: the follower's name.
        model: its nominal model (1) (what the controller is designed on).
        links: its incoming links, in the order of ``Observation.relative_positions`` and
            ``Observation.messages``: weight w_ij and offset d_ij (desired p_i - p_j, world
            frame, m).
        period: control period, s (inputs are held for this long).
        input_limits: bounds on |tau1| (m/s^2) and |tau2| (rad/s^2); inf where none.
        reference: the scene's ``[reference]`` options, for laws that generate the
            feasible reference of Section II-D (``formation_mj.ReferenceGenerator``).
        formation: the scheduled shapes and their frame (``formation_mj.Formation``):
            with it the offsets vary in time (``FollowerLaw.offsets``).
    """

    name: str
    model: VesselModel
    links: tuple[Link, ...]
    period: float
    input_limits: tuple[float, float] = (float("inf"), float("inf"))
    reference: ReferenceOptions = ReferenceOptions()
    formation: Formation = Formation()


class Observation(NamedTuple):
    """What a follower senses and receives at one control instant.

    Attributes:
        time: t, s.
        heading: own theta_i, rad (continuous, not wrapped: a compass with turn count).
        velocity: own body velocity (vx m/s, vy m/s, omega rad/s), shape (3,).
        relative_positions: p_j - p_i for each link, world axes, m, shape (n_links, 2).
        messages: each neighbour's latest broadcast received, in link order.
    """

    time: float
    heading: float
    velocity: np.ndarray
    relative_positions: np.ndarray
    messages: tuple[Broadcast, ...] | list[Broadcast]


class FollowerLaw(abc.ABC):
    """A decentralised follower controller: one instance on board each follower.

    Subclasses implement ``step``; they may override ``broadcast`` (what the follower
    sends) and declare ``EXTRAS`` (per-instant diagnostics recorded in the trajectory).
    ``__init__`` receives the ``FollowerSetup`` and the scene's ``[controller.parameters]``
    as keyword arguments; it should raise ``ParameterError(problem, field=name)`` for a bad
    parameter (scenes report it as ``controller.parameters.<name>``).
    """

    # name -> shape of one follower's value per instant; ``extras()`` returns them
    EXTRAS: ClassVar[Mapping[str, tuple[int, ...]]] = {}
    EXTRA_TYPES: ClassVar[Mapping[str, type]] = {}  # an extra's type where it is not float (e.g. bool)

    def __init__(self, setup: FollowerSetup, **parameters: Any):
        if parameters:
            raise ParameterError(f"unknown parameter(s) {', '.join(sorted(parameters))}",
                                 field=sorted(parameters)[0])
        self.setup = setup

    @abc.abstractmethod
    def step(self, observation: Observation) -> tuple[float, float] | np.ndarray:
        """The scaled inputs (tau1 m/s^2, tau2 rad/s^2) to hold until the next instant."""

    def broadcast(self, observation: Observation, tau: np.ndarray) -> Broadcast:
        """This follower's message for the instant, after ``step`` returned ``tau``.

        Default: its heading and the world-frame velocity, acceleration and jerk of its
        nominal model with ``tau`` held (``formation_mj.control.broadcast``).
        """
        return make_broadcast(self.setup.model, observation.heading, observation.velocity, tau)

    def offsets(self, observation: Observation) -> np.ndarray | None:
        """The links' offsets d_ij(t) and their first three derivatives, (n_links, 4, 2),
        world axes, from the formation schedule and the leader frame in the messages; None
        where the formation is the constant world-frame one (then ``link.offset`` holds)."""
        formation = self.setup.formation
        if formation.constant:
            return None
        weights = np.array([link.weight for link in self.setup.links])
        frame = received_frame(weights, observation.messages) if formation.frame == "leader" else None
        return link_offsets(formation, self.setup.links, observation.time, frame)

    def extras(self) -> Mapping[str, Any]:
        """The diagnostics of the last ``step`` named in ``EXTRAS``."""
        return {}

    def parameters(self) -> dict[str, Any]:
        """The parameters this instance runs with (for summaries); JSON-serialisable."""
        return {}


def slot_offsets(links: tuple[Link, ...]) -> tuple[np.ndarray, np.ndarray]:
    """``(weights (n,), offsets (n, 2))`` of a follower's links: its slot is
    ``p_bar_i = p_i + sum_j w_ij (p_j - p_i + d_ij)`` (8), from relative positions alone."""
    return np.array([link.weight for link in links]), np.array([link.offset for link in links], dtype=float)
