"""formation_mj.dynamics.geometry against the one-shot numpy expressions it replaces (issue 18):
bit for bit, on random motions with NaN and huge coordinates, ties, close approaches,
N = 1 and 2, small tiles and blocks, and in bounded memory."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from formation_mj.dynamics import geometry


def naive_nearest(poses: np.ndarray) -> np.ndarray:
    """formation_mj 0.x's simulation.nearest_distances: the whole (K, N, N) table."""
    p = poses[..., :2]
    with np.errstate(over="ignore", invalid="ignore"):
        gaps = np.linalg.norm(p[:, :, None] - p[:, None, :], axis=-1)
    n = p.shape[1]
    gaps[:, np.arange(n), np.arange(n)] = np.inf
    return gaps.min(axis=2)


def naive_separation(poses: np.ndarray, safety: float) -> geometry.PairSeparation:
    """formation_mj 0.x's metrics.separation: the whole (K, N(N-1)/2) table."""
    p = poses[..., :2]
    n = p.shape[1]
    i, j = np.triu_indices(n, 1)
    with np.errstate(over="ignore", invalid="ignore"):
        gaps = np.linalg.norm(p[:, i] - p[:, j], axis=-1)
    finite = np.where(np.isfinite(gaps), gaps, np.inf)
    k, pair = np.unravel_index(np.argmin(finite), finite.shape)
    below = finite < safety
    entries = int(np.count_nonzero(below[0]) + np.count_nonzero(below[1:] & ~below[:-1]))
    return geometry.PairSeparation(float(finite[k, pair]), int(k), (int(i[pair]), int(j[pair])), entries,
                                   int(np.count_nonzero(below.any(axis=1))))


def motion(rng: np.random.Generator, k: int, n: int, spread: float = 3.0, step: float = 0.05) -> np.ndarray:
    """(K, N, 3) vessels wandering from random starts (random walks), some crossing."""
    start = rng.uniform(-spread, spread, (1, n, 2))
    walk = np.cumsum(rng.normal(0.0, step, (k, n, 2)), axis=0)
    poses = np.zeros((k, n, 3))
    poses[..., :2] = start + walk
    poses[..., 2] = rng.uniform(-np.pi, np.pi, (k, n))
    return poses


def damaged(rng: np.random.Generator, poses: np.ndarray) -> np.ndarray:
    """NaN rows (a run that stopped), one NaN vessel, inf and huge coordinates, a grid of ties."""
    p = poses.copy()
    k, n = p.shape[:2]
    p[-3:] = np.nan  # whole rows
    p[k // 3, rng.integers(n), 0] = np.nan  # one vessel's x
    p[k // 2, rng.integers(n), 1] = np.inf
    p[k // 4, rng.integers(n)] = [1e200, -1e200, 0.0]
    p[k // 5, :, :2] = np.stack([np.arange(n) % 3, np.arange(n) // 3], axis=1)  # equal distances: ties
    p[k // 6, :, :2] = 0.0  # everyone at one point: distance 0 everywhere
    return p


def check(poses: np.ndarray, safety: float) -> None:
    expected = naive_nearest(poses)
    got = geometry.nearest_distances(poses)
    assert got.shape == expected.shape
    assert np.array_equal(got, expected, equal_nan=True)
    if poses.shape[1] >= 2 and len(poses):
        assert geometry.pair_separation(poses, safety) == naive_separation(poses, safety)


@pytest.fixture(params=["default", "small tiles"])
def tiles(request, monkeypatch):
    """The defaults, and tiles and blocks small enough that every loop runs many times."""
    if request.param == "small tiles":
        monkeypatch.setattr(geometry, "TILE", 150)
        monkeypatch.setattr(geometry, "BLOCK", 5)


@pytest.mark.parametrize("n", [1, 2, 3, 8, 40])
@pytest.mark.parametrize("seed", range(4))
def test_bit_for_bit_on_random_motions(tiles, n, seed):
    rng = np.random.default_rng([seed, n])
    poses = motion(rng, 97, n, spread=0.6 * n)  # sparse enough that the boxes prune
    for safety in (0.0, 0.3, 2.0, np.inf):
        check(poses, safety)
    check(damaged(rng, poses), 0.5)


@pytest.mark.parametrize("n", [1, 2, 5])
def test_edge_cases(tiles, n):
    rng = np.random.default_rng(n)
    check(np.full((4, n, 3), np.nan), 0.5)  # nothing known: no pair is ever close
    check(motion(rng, 1, n), 0.5)  # one instant
    check(np.zeros((3, n, 3)), 0.5)  # all in one place: distance 0
    check(motion(rng, 50, n)[:, :, :2], 0.5)  # x and y only
    assert geometry.nearest_distances(np.zeros((0, n, 3))).shape == (0, n)
    if n == 1:
        assert np.all(geometry.nearest_distances(np.full((3, 1, 3), np.nan)) == np.inf)


def test_close_approaches_are_counted_per_pair_and_across_blocks(monkeypatch):
    """Two vessels pass each other twice, a third stays away; the blocks split the passes."""
    monkeypatch.setattr(geometry, "BLOCK", 3)
    t = np.linspace(0.0, 4 * np.pi, 200)
    poses = np.zeros((200, 3, 3))
    poses[:, 1, 0] = 2.0 * np.cos(t) ** 2  # at 0 four times... within 0.5 twice per period
    poses[:, 2, :2] = [50.0, 50.0]
    out = geometry.pair_separation(poses, 0.5)
    assert out == naive_separation(poses, 0.5)
    assert out.close_approaches == 4 and out.pair == (0, 1) and out.samples_below > 0


def test_a_fleet_in_formation_prunes_and_stays_within_a_memory_bound(monkeypatch):
    """A 100-vessel wedge 2 m apart, swaying as it goes, for 4,000 instants: the naive
    tables would take 320 MB (nearest) and 160 MB (pairs, twice that for the
    differences); these functions stay far below."""
    rng = np.random.default_rng(7)
    k, n = 4000, 100
    row, side = (np.arange(n) + 1) // 2, np.where(np.arange(n) % 2, 1.0, -1.0)
    slot = np.stack([-2.0 * row, 2.0 * side * row], axis=1)
    t = np.arange(k)[:, None, None] * 0.01
    poses = np.zeros((k, n, 3))
    poses[..., :2] = slot + t * [0.0, 1.0] + 0.3 * np.sin(t + rng.uniform(0.0, 6.0, (1, n, 2)))
    def every_pair(x, y):
        raise AssertionError("the boxes should have pruned every block")

    monkeypatch.setattr(geometry, "_nearest_squared_all", every_pair)
    tracemalloc.start()
    try:
        nearest = geometry.nearest_distances(poses)
        separation = geometry.pair_separation(poses, 0.4)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 60e6, peak
    monkeypatch.undo()
    sample = np.arange(0, k, 7)  # the naive table of every instant would be the 320 MB
    assert np.array_equal(nearest[sample], naive_nearest(poses[sample]))
    closest = nearest.min(axis=1)
    assert separation.min_distance == closest.min() and separation.sample == int(np.argmin(closest))
