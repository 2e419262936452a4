"""Every topology error, the follower order and the slot offsets."""

import numpy as np
import pytest

from formation_mj.control.topology import Link, Topology, TopologyError

NAMES = ("v0", "v1", "v2")
PAPER = (
    Link("v1", "v0", 1.0, (-1.0, -1.0)),
    Link("v2", "v0", 0.8, (1.0, -1.0)),
    Link("v2", "v1", 0.2, (2.0, 0.0)),
)


def test_paper_topology_order_and_slots():
    topo = Topology(NAMES, "v0", PAPER)
    assert topo.order == ("v1", "v2")
    slots = topo.slot_offsets()
    np.testing.assert_array_equal(slots["v1"], [-1.0, -1.0])
    np.testing.assert_array_equal(slots["v2"], [1.0, -1.0])
    assert [link.neighbour for link in topo.neighbours("v2")] == ["v0", "v1"]


def test_cycle_among_followers_with_consistent_offsets_is_accepted():
    links = (
        Link("v1", "v0", 0.5, (-1.0, -1.0)),
        Link("v1", "v2", 0.5, (-2.0, 0.0)),
        Link("v2", "v1", 1.0, (2.0, 0.0)),
    )
    assert Topology(NAMES, "v0", links).order == ("v1", "v2")


@pytest.mark.parametrize(
    "names, leader, links, message",
    [
        (NAMES, "v0", (Link("v1", "v0", 1.0, (0, 0)), Link("v2", "v0", 0.7, (1, 0))), "weights sum to 0.7"),
        (NAMES, "v0", (Link("v1", "v0", 1.2, (0, 0)), Link("v1", "v2", -0.2, (0, 0)), Link("v2", "v0", 1.0, (0, 0))),
         "weight must be finite and >= 0"),
        (NAMES, "v0", (Link("v1", "v1", 1.0, (0, 0)), Link("v2", "v0", 1.0, (0, 0))), "self-loop"),
        (NAMES, "v0", PAPER + (Link("v0", "v1", 1.0, (1, 1)),), "the leader receives nothing"),
        (NAMES, "v0", (Link("v1", "v2", 1.0, (0, 0)), Link("v2", "v1", 1.0, (0, 0))), "not reachable from the leader"),
        (NAMES, "v0", (Link("v1", "v0", 1.0, (0, 0)),), "follower 'v2' has no neighbours"),
        (NAMES, "v0", PAPER[:2] + (Link("v2", "v1", 0.2, (2.0, 0.5)),), "inconsistent around a cycle"),
        (NAMES, "v0", PAPER + (Link("v1", "ghost", 0.0, (0, 0)),), "unknown vessel 'ghost'"),
        (NAMES, "boss", PAPER, "leader 'boss' is not a vessel"),
        (("v0", "v1", "v1"), "v0", PAPER[:1], "unique"),
        (NAMES, "v0", PAPER + (Link("v1", "v0", 0.0, (-1.0, -1.0)),), "duplicate"),
        (NAMES, "v0", (Link("v1", "v0", 1.0, (float("nan"), 0)), Link("v2", "v0", 1.0, (0, 0))), "offset must be two finite"),
    ],
    ids=["weights-not-one", "negative-weight", "self-loop", "leader-receives", "unreachable", "no-neighbours",
         "inconsistent-offsets", "unknown-vessel", "unknown-leader", "duplicate-names", "duplicate-link", "nan-offset"],
)
def test_each_topology_error_is_reported(names, leader, links, message):
    with pytest.raises(TopologyError, match=message):
        Topology(names, leader, links)


def test_zero_weight_link_does_not_make_a_follower_reachable():
    links = (
        Link("v1", "v0", 1.0, (0, 0)),
        Link("v2", "v0", 0.0, (0, 0)),
        Link("v2", "v2b", 1.0, (0, 0)),
        Link("v2b", "v2", 1.0, (0, 0)),
    )
    with pytest.raises(TopologyError, match="not reachable"):
        Topology(("v0", "v1", "v2", "v2b"), "v0", links)
