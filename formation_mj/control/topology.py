"""Directed, weighted communication graph with formation offsets (Section II-B, C).

An edge ``Link(follower=i, neighbour=j, weight=w_ij, offset=d_ij)`` means follower ``i``
receives ``j``'s broadcast and measures ``p_j - p_i``; ``d_ij`` is the desired
``p_i - p_j`` in the world frame, m.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque

import numpy as np

from formation_mj.errors import TopologyError

__all__ = ["Link", "Topology", "TopologyError"]

WEIGHT_SUM_TOLERANCE = 1e-9
OFFSET_CYCLE_TOLERANCE_M = 1e-9


@dataclasses.dataclass(frozen=True)
class Link:
    """One directed edge: ``follower`` listens to ``neighbour``."""

    follower: str
    neighbour: str
    weight: float  # w_ij, dimensionless, >= 0
    offset: tuple[float, float]  # d_ij = desired p_i - p_j, world frame, m


@dataclasses.dataclass(frozen=True)
class Topology:
    """A validated leader-follower graph.

    Attributes:
        vessels: all vessel names, the leader first.
        leader: the leader's name.
        links: the edges.
        order: followers in an order where every follower comes after at least one
            neighbour on a path from the leader (breadth-first from the leader).
    """

    vessels: tuple[str, ...]
    leader: str
    links: tuple[Link, ...]

    def __post_init__(self) -> None:
        _validate(self)

    @property
    def followers(self) -> tuple[str, ...]:
        return tuple(self.order)

    @property
    def order(self) -> tuple[str, ...]:
        children: dict[str, list[str]] = {name: [] for name in self.vessels}
        for link in self.links:
            if link.weight > 0:  # a zero-weight edge carries no information
                children[link.neighbour].append(link.follower)
        seen, queue, order = {self.leader}, deque([self.leader]), []
        while queue:
            for child in children[queue.popleft()]:
                if child not in seen:
                    seen.add(child)
                    order.append(child)
                    queue.append(child)
        return tuple(order)

    def neighbours(self, follower: str) -> tuple[Link, ...]:
        """The links into ``follower``, in file order."""
        return tuple(link for link in self.links if link.follower == follower)

    def slot_offsets(self) -> dict[str, np.ndarray]:
        """Each vessel's desired position relative to the leader, m (consistent offsets)."""
        return _potentials(self)


def _validate(topology: Topology) -> None:
    names = topology.vessels
    if len(set(names)) != len(names):
        raise TopologyError("vessel names must be unique")
    if topology.leader not in names:
        raise TopologyError(f"leader {topology.leader!r} is not a vessel")
    known = set(names)
    weights: dict[str, float] = {}
    seen_edges: set[tuple[str, str]] = set()
    for k, link in enumerate(topology.links):
        where = f"link {link.follower!r} <- {link.neighbour!r}"
        for role in ("follower", "neighbour"):
            name = getattr(link, role)
            if name not in known:
                raise TopologyError(f"{where}: unknown vessel {name!r}", k, role)
        if link.follower == link.neighbour:
            raise TopologyError(f"{where}: self-loop", k, "neighbour")
        if link.follower == topology.leader:
            raise TopologyError(f"{where}: the leader receives nothing", k, "follower")
        if (link.follower, link.neighbour) in seen_edges:
            raise TopologyError(f"{where}: duplicate", k)
        seen_edges.add((link.follower, link.neighbour))
        if not (math.isfinite(link.weight) and link.weight >= 0):
            raise TopologyError(f"{where}: weight must be finite and >= 0, got {link.weight!r}", k, "weight")
        if len(link.offset) != 2 or not all(math.isfinite(x) for x in link.offset):
            raise TopologyError(f"{where}: offset must be two finite numbers", k, "offset")
        weights[link.follower] = weights.get(link.follower, 0.0) + link.weight
    for name in names:
        if name == topology.leader:
            continue
        total = weights.get(name)
        if total is None:
            raise TopologyError(f"follower {name!r} has no neighbours")
        if abs(total - 1.0) > WEIGHT_SUM_TOLERANCE:
            raise TopologyError(f"follower {name!r}: weights sum to {total:g}, not 1")
    unreachable = sorted(set(names) - {topology.leader} - set(topology.order))
    if unreachable:
        raise TopologyError(f"not reachable from the leader: {', '.join(unreachable)}")
    _potentials(topology)


def _potentials(topology: Topology) -> dict[str, np.ndarray]:
    """Positions relative to the leader implied by the offsets; checks cycle consistency.

    Offsets live on the undirected graph: around any cycle they must sum to zero,
    otherwise no formation satisfies all of them.
    """
    adjacency: dict[str, list[tuple[str, np.ndarray]]] = {n: [] for n in topology.vessels}
    for link in topology.links:
        d = np.array(link.offset, dtype=float)
        adjacency[link.neighbour].append((link.follower, d))  # p_i = p_j + d_ij
        adjacency[link.follower].append((link.neighbour, -d))
    position = {topology.leader: np.zeros(2)}
    queue = deque([topology.leader])
    while queue:
        here = queue.popleft()
        for there, d in adjacency[here]:
            expected = position[here] + d
            if there not in position:
                position[there] = expected
                queue.append(there)
            elif np.max(np.abs(position[there] - expected)) > OFFSET_CYCLE_TOLERANCE_M:
                raise TopologyError(
                    f"offsets are inconsistent around a cycle through {here!r} and {there!r}: "
                    f"{there!r} would be at both {tuple(position[there])} and {tuple(expected)} from the leader"
                )
    return position
