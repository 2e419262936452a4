"""The batched follower-law interface: one call per control instant for many followers.

A ``FollowerLaw`` (``formation_mj.control.interface``) is called once per follower and
instant, which costs a Python call and a few small arrays each time: on a 100-vessel
fleet that is most of the run. A ``BatchLaw`` is built once for every follower that runs
it, ``Law(setups, **parameters)``, and each instant receives a ``BatchObservation``: one
*row* per follower of the call, with arrays in place of the scalar observation's fields.
Row ``b`` holds exactly what follower ``rows[b]`` would observe alone (its own heading
and velocity, its own links' relative positions and received broadcasts): nothing of
another row's links is in it, so a law whose row ``b`` reads only row ``b`` is as
decentralised as the scalar interface (``tests/test_batch.py`` checks that the testbed
builds the rows so).

Followers are called in the topology's order (``Topology.order``) and hear the
broadcasts their upstream neighbours sent at the same instant. The network groups
consecutive followers of one law into one call wherever none of them listens to another
of the same group (``call_groups``), so a star or a tree of depth one is one call, and
a chain is one call per follower; the results equal the scalar interface's.

The network (``formation_mj.control.network``) serves both interfaces from one message
store: a scalar ``FollowerLaw`` is called once per follower, a ``BatchLaw`` once per group.
"""

from __future__ import annotations

import abc
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar, NamedTuple

import numpy as np

from formation_mj.control.broadcast import Broadcast
from formation_mj.control.formation import link_offsets, received_frame
from formation_mj.control.interface import FollowerSetup, Observation
from formation_mj.control.topology import Topology
from formation_mj.dynamics.vessel import coefficients, nominal_motion_rows
from formation_mj.errors import ParameterError

__all__ = ["BatchLaw", "BatchObservation", "Messages", "MESSAGE_SIZE", "call_groups", "pack_broadcast",
           "unpack_broadcast", "broadcast_rows"]

# One message as 12 doubles, as fleet.c's FM_MSG: heading (rad), world velocity (2, m/s),
# acceleration (2, m/s^2), jerk (2, m/s^3), whether a leader frame is carried (0 or 1),
# and the frame psi, psi', psi'', psi''' (rad, rad/s, rad/s^2, rad/s^3).
MESSAGE_SIZE = 12
HEADING, VELOCITY, ACCELERATION, JERK, HAS_FRAME, FRAME = 0, slice(1, 3), slice(3, 5), slice(5, 7), 7, slice(8, 12)


class Messages:
    """Received broadcasts, one per row and link, (B, L, ...); zeros on padded links.

    Attributes:
        packed: (B, L, 12) the messages as sent (``MESSAGE_SIZE``).
        heading: theta_j, rad, (B, L).
        velocity, acceleration, jerk: world-frame, m/s, m/s^2, m/s^3, (B, L, 2).
        frame: a leader-frame formation's psi and three derivatives, (B, L, 4); NaN where
            the message carries none.
    """

    __slots__ = ("packed",)

    def __init__(self, packed: np.ndarray):
        self.packed = packed

    @property
    def heading(self) -> np.ndarray:
        return self.packed[..., HEADING]

    @property
    def velocity(self) -> np.ndarray:
        return self.packed[..., VELOCITY]

    @property
    def acceleration(self) -> np.ndarray:
        return self.packed[..., ACCELERATION]

    @property
    def jerk(self) -> np.ndarray:
        return self.packed[..., JERK]

    @property
    def frame(self) -> np.ndarray:
        return np.where(self.packed[..., HAS_FRAME, None] > 0, self.packed[..., FRAME], np.nan)


class BatchObservation(NamedTuple):
    """What several followers sense and receive at one control instant, a row each.

    Attributes:
        rows: (B,) which of the law's followers each row is (indices into ``BatchLaw.setups``).
        time: t, s.
        heading: (B,) own theta_i, rad (continuous).
        velocity: (B, 3) own body velocity (vx m/s, vy m/s, omega rad/s).
        relative_positions: (B, L, 2) p_j - p_i per link, world axes, m; zeros past a row's
            own links (``links``).
        links: (B, L) bool, which link slots a row has (L is the most links of any row).
        messages: the broadcasts received on each link.
    """

    rows: np.ndarray
    time: float
    heading: np.ndarray
    velocity: np.ndarray
    relative_positions: np.ndarray
    links: np.ndarray
    messages: Messages

    def row(self, b: int, setup: FollowerSetup) -> Observation:
        """Row ``b`` as the scalar interface's ``Observation`` (copies: a law cannot edit the batch)."""
        n = len(setup.links)
        return Observation(self.time, float(self.heading[b]), self.velocity[b].copy(),
                           self.relative_positions[b, :n].copy(),
                           [unpack_broadcast(m) for m in self.messages.packed[b, :n]])


class BatchLaw(abc.ABC):
    """A decentralised follower law for many followers at once (module docstring).

    Subclasses implement ``step``; they may override ``broadcast`` and declare ``EXTRAS``
    (per-instant diagnostics of one follower, shape without the row axis). ``__init__``
    receives every follower's ``FollowerSetup`` and the scene's ``[controller.parameters]``.

    The base class lays the links out for array work: ``weights`` (F, L) w_ij (0 on padded
    links) and ``link_offsets`` (F, L, 2) d_ij, m, with F the law's followers.
    """

    EXTRAS: ClassVar[Mapping[str, tuple[int, ...]]] = {}
    EXTRA_TYPES: ClassVar[Mapping[str, type]] = {}

    def __init__(self, setups: Sequence[FollowerSetup], **parameters: Any):
        if parameters:
            raise ParameterError(f"unknown parameter(s) {', '.join(sorted(parameters))}", field=sorted(parameters)[0])
        self.setups = tuple(setups)
        width = max((len(s.links) for s in self.setups), default=0)
        self.weights = np.zeros((len(self.setups), width))
        self.link_offsets = np.zeros((len(self.setups), width, 2))
        for f, setup in enumerate(self.setups):
            for k, link in enumerate(setup.links):
                self.weights[f, k], self.link_offsets[f, k] = link.weight, link.offset
        self.models = coefficients([s.model for s in self.setups])  # (m, d, alpha), each (F, 3)

    @abc.abstractmethod
    def step(self, observation: BatchObservation) -> np.ndarray:
        """(B, 2) scaled inputs (tau1 m/s^2, tau2 rad/s^2) to hold until the next instant."""

    def broadcast(self, observation: BatchObservation, tau: np.ndarray) -> np.ndarray:
        """(B, 12) each row's message after ``step`` returned ``tau`` (layout: ``MESSAGE_SIZE``).

        Default: heading and the world-frame velocity, acceleration and jerk of each row's
        nominal model with ``tau`` held (``broadcast_rows``).
        """
        m, d, a = (x[observation.rows] for x in self.models)
        return broadcast_rows((m, d, a), observation.heading, observation.velocity, tau)

    def offsets(self, observation: BatchObservation) -> np.ndarray | None:
        """(B, L, 4, 2) the links' offsets d_ij(t) and three derivatives (as ``FollowerLaw.offsets``),
        or None for the constant world-frame formation (``link_offsets`` holds)."""
        formation = self.setups[0].formation if self.setups else None
        if formation is None or formation.constant:
            return None
        out = np.zeros(observation.relative_positions.shape[:2] + (4, 2))
        for b, f in enumerate(observation.rows):
            setup = self.setups[f]
            frame = None
            if formation.frame == "leader":
                frame = received_frame(self.weights[f, :len(setup.links)], observation.row(b, setup).messages)
            out[b, :len(setup.links)] = link_offsets(formation, setup.links, observation.time, frame)
        return out

    def extras(self) -> Mapping[str, np.ndarray]:
        """The diagnostics of the last ``step``, each (B, ...) (``EXTRAS``)."""
        return {}

    def parameters(self) -> dict[str, Any]:
        """The parameters the law runs with (for summaries); JSON-serialisable."""
        return {}


def pack_broadcast(message: Broadcast, out: np.ndarray | None = None) -> np.ndarray:
    """A ``Broadcast`` as ``MESSAGE_SIZE`` doubles (into ``out`` (12,) if given, else a new array)."""
    out = np.zeros(MESSAGE_SIZE) if out is None else out
    out[HEADING], out[VELOCITY], out[ACCELERATION], out[JERK] = (message.heading, message.velocity,
                                                                  message.acceleration, message.jerk)
    if message.frame is not None:
        out[HAS_FRAME], out[FRAME] = 1.0, message.frame
    return out


def unpack_broadcast(packed: np.ndarray) -> Broadcast:
    """The inverse of ``pack_broadcast``, with arrays of its own."""
    m = packed.copy()
    return Broadcast(float(m[HEADING]), m[VELOCITY], m[ACCELERATION], m[JERK],
                     (float(m[8]), float(m[9]), float(m[10]), float(m[11])) if m[HAS_FRAME] > 0 else None)


def broadcast_rows(models: tuple[np.ndarray, np.ndarray, np.ndarray], heading: np.ndarray, v: np.ndarray,
                   tau: np.ndarray) -> np.ndarray:
    """(B, 12) ``make_broadcast`` of each row, vectorised: ``models`` the rows' ``(m, d, alpha)``
    (B, 3) each, ``heading`` (B,) rad, body velocity ``v`` (B, 3), held input ``tau`` (B, 2)."""
    vdot, vddot = nominal_motion_rows(*models, v, tau)
    vx, vy, w = v[:, 0], v[:, 1], v[:, 2]
    ax, ay = vdot[:, 0] - w * vy, vdot[:, 1] + w * vx
    jx = vddot[:, 0] - vdot[:, 2] * vy - w * vdot[:, 1] - w * ay
    jy = vddot[:, 1] + vdot[:, 2] * vx + w * vdot[:, 0] + w * ax
    c, s = np.cos(heading), np.sin(heading)
    out = np.zeros((len(heading), MESSAGE_SIZE))
    out[:, HEADING] = heading
    out[:, 1], out[:, 2] = c * vx - s * vy, s * vx + c * vy
    out[:, 3], out[:, 4] = c * ax - s * ay, s * ax + c * ay
    out[:, 5], out[:, 6] = c * jx - s * jy, s * jx + c * jy
    return out


def call_groups(topology: Topology, law_of: Mapping[str, object]) -> list[tuple[str, ...]]:
    """Consecutive followers of ``Topology.order`` called together: a group ends where the
    next follower runs another law (``law_of``: follower -> its law) or listens to a member
    of the group (it must hear that member's broadcast of the same instant)."""
    groups: list[list[str]] = []
    for name in topology.order:
        senders = {link.neighbour for link in topology.neighbours(name)}
        if groups and law_of[groups[-1][0]] is law_of[name] and not senders & set(groups[-1]):
            groups[-1].append(name)
        else:
            groups.append([name])
    return [tuple(g) for g in groups]
