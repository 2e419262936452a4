"""Distances between hull centres over a whole run, fast and in bounded memory.

A run of K samples and N vessels has N(N-1)/2 pairs at every instant: 10,001 x 4,950 for
a 100-vessel run, 400 MB of doubles per array if built at once (and the (K, N, N) table
of every vessel's distance to every other, 800 MB). The functions here work through
blocks of instants and hold a few tiles of ``TILE`` doubles (8 MB each), arrays the size
of the (K, N) result and, for the pairs, their two index arrays (80 KB for 100 vessels,
8 MB for 1,000): tens of MB, whatever K.

Their values are bit for bit those of the one-shot numpy expressions they replace: a
distance is ``sqrt(dx * dx + dy * dy)``, as ``np.linalg.norm(..., axis=-1)`` computes
it, and a minimum of distances is the square root of the minimum of the squares (the
square root is correctly rounded, hence monotonic). They are fast because most pairs
are never computed: over a block of instants, each vessel's bounding box bounds from
below its squared distance to every other vessel, in floating point too (the box's
corners are coordinates the vessel took, and rounding is monotonic), and a vessel whose
bound exceeds the largest squared distance to one fixed partner over the block cannot
be the nearest at any instant of it. A block where the bounds prune little, or an
instant with a non-finite or huge coordinate, falls back to every pair.
"""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["nearest_distances", "pair_separation", "PairSeparation", "TILE"]

TILE = 1 << 20  # doubles per tile (8 MB); a function holds a few tiles at once
BLOCK = 128  # instants per block of the pruned search: shorter blocks have tighter boxes, longer ones less overhead
TAME = 1e150  # m: coordinates up to this size square and sum without overflow in the pruned search


def _planar(poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(K, N) x and (K, N) y, contiguous float64 copies."""
    p = np.asarray(poses, dtype=float)
    if p.ndim != 3 or p.shape[-1] < 2:
        raise ValueError(f"poses must be (K, N, >= 2), got shape {p.shape}")
    return np.ascontiguousarray(p[..., 0]), np.ascontiguousarray(p[..., 1])


def _tame(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(K,) whether every coordinate of an instant is finite and at most TAME in size."""
    return (np.abs(x) <= TAME).all(axis=1) & (np.abs(y) <= TAME).all(axis=1)


def _squares(x: np.ndarray, y: np.ndarray, i, j) -> np.ndarray:
    """Squared distances dx * dx + dy * dy between columns i and j of (B, N) x and y,
    broadcast as indexed: exactly the terms ``np.linalg.norm`` sums."""
    s = np.subtract(x[i], x[j])
    np.multiply(s, s, out=s)
    d = np.subtract(y[i], y[j])
    np.multiply(d, d, out=d)
    s += d
    return s


def _nearest_squared_all(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(K, N) squared distance to the nearest other vessel, every pair computed, in tiles
    of instants x vessels (any values: a NaN enters every minimum it meets)."""
    k_total, n = x.shape
    out = np.empty((k_total, n))
    if not k_total or not n:
        return out
    width = max(1, min(n, TILE // n))  # vessels per tile
    rows = max(1, TILE // (width * n))  # instants per tile
    for a in range(0, n, width):
        b = min(n, a + width)
        own = np.arange(a, b)
        for k0 in range(0, k_total, rows):
            k1 = min(k_total, k0 + rows)
            block = slice(k0, k1)
            s = _squares(x, y, (block, slice(a, b), None), (block, None, slice(None)))  # (B, b - a, N)
            s[:, own - a, own] = np.inf
            s.min(axis=2, out=out[k0:k1, a:b])
    return out


def _nearest_squared_block(x: np.ndarray, y: np.ndarray) -> np.ndarray | None:
    """(B, N) squared distance to the nearest other vessel over a block of instants with
    tame coordinates (``_tame``) and N >= 2, computing only the pairs the bounding boxes
    allow; None where they allow more than half of them (every pair is then as fast)."""
    b_rows, n = x.shape
    width = max(1, min(n, TILE // n))
    middle = b_rows // 2
    lo_x, hi_x, lo_y, hi_y = x.min(axis=0), x.max(axis=0), y.min(axis=0), y.max(axis=0)
    partner = np.empty(n, dtype=np.intp)
    for a in range(0, n, width):  # each vessel's nearest at the middle instant: its fixed partner
        b = min(n, a + width)
        s = _squares(x[middle], y[middle], (slice(a, b), None), (None, slice(None)))
        s[np.arange(b - a), np.arange(a, b)] = np.inf
        partner[a:b] = s.argmin(axis=1)
    everyone = np.arange(n)
    bound = _squares(x, y, (slice(None), everyone), (slice(None), partner)).max(axis=0)  # (N,)
    rows_i, cols_j = [], []
    for a in range(0, n, width):  # the pairs whose boxes are closer than that bound
        b = min(n, a + width)
        gap_x = np.maximum(np.maximum(lo_x[None, :] - hi_x[a:b, None], lo_x[a:b, None] - hi_x[None, :]), 0.0)
        gap_y = np.maximum(np.maximum(lo_y[None, :] - hi_y[a:b, None], lo_y[a:b, None] - hi_y[None, :]), 0.0)
        np.multiply(gap_x, gap_x, out=gap_x)
        np.multiply(gap_y, gap_y, out=gap_y)
        gap_x += gap_y
        keep = gap_x <= bound[a:b, None]
        keep[np.arange(b - a), np.arange(a, b)] = False
        i, j = np.nonzero(keep)  # row-major: grouped by i, every i present (its partner passes)
        rows_i.append(i + a)
        cols_j.append(j)
    i, j = np.concatenate(rows_i), np.concatenate(cols_j)
    if 2 * len(i) > n * (n - 1):
        return None
    starts = np.flatnonzero(np.r_[True, i[1:] != i[:-1]])
    out = np.empty((b_rows, n))
    rows = max(1, TILE // max(1, len(i)))
    for k0 in range(0, b_rows, rows):
        k1 = min(b_rows, k0 + rows)
        s = _squares(x[k0:k1], y[k0:k1], (slice(None), i), (slice(None), j))  # (rows, candidates)
        np.minimum.reduceat(s, starts, axis=1, out=out[k0:k1])
    return out


def _nearest_squared(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(K, N) squared distance to the nearest other vessel (inf for N = 1)."""
    k_total, n = x.shape
    if n < 2:
        return np.full((k_total, n), np.inf)
    tame = _tame(x, y)
    out = np.empty((k_total, n))
    if not tame.all():
        bad = np.flatnonzero(~tame)
        out[bad] = _nearest_squared_all(x[bad], y[bad])
        good = np.flatnonzero(tame)
        x, y = x[good], y[good]
    else:
        good = None
    result = np.empty(x.shape)
    for k0 in range(0, len(x), BLOCK):
        k1 = min(len(x), k0 + BLOCK)
        block = _nearest_squared_block(x[k0:k1], y[k0:k1])
        result[k0:k1] = _nearest_squared_all(x[k0:k1], y[k0:k1]) if block is None else block
    if good is None:
        return result
    out[good] = result
    return out


def nearest_distances(poses: np.ndarray) -> np.ndarray:
    """(K, N) each vessel's distance to its nearest other vessel, centre to centre, m.

    ``poses``: (K, N, >= 2), x and y first. A vessel with no other vessel (N = 1) is inf
    away; a NaN position (a run that stopped) makes NaN every distance it enters. Bit
    for bit ``np.linalg.norm(p[:, :, None] - p[:, None, :], axis=-1)`` with an inf
    diagonal, minimised over the last axis, without its (K, N, N) table.
    """
    x, y = _planar(poses)
    with np.errstate(over="ignore", invalid="ignore"):  # inf and huge coordinates: inf and NaN, as they should
        return np.sqrt(_nearest_squared(x, y))


@dataclasses.dataclass(frozen=True)
class PairSeparation:
    """The closest approach of any two vessels over a run, and the close approaches.

    Attributes:
        min_distance: the smallest finite centre-to-centre distance, m (inf if none).
        sample: the instant (row of ``poses``) where it first occurs (0 if none).
        pair: its vessels (i, j), i < j: the first such pair at that instant in
            ``np.triu_indices(N, 1)`` order ((0, 1) if none).
        close_approaches: how many times a pair came closer than ``safety_distance``:
            entries into that state, counted per pair (a pair already closer at the first
            instant counts once).
        samples_below: instants where at least one pair was closer.
    """

    min_distance: float
    sample: int
    pair: tuple[int, int]
    close_approaches: int
    samples_below: int


def _pair_rows(x: np.ndarray, y: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """(B, P) distances of the pairs (i, j) at each row, NaN counted as infinitely far."""
    gaps = _squares(x, y, (slice(None), i), (slice(None), j))
    np.sqrt(gaps, out=gaps)
    gaps[np.isnan(gaps)] = np.inf  # only NaN is not finite besides inf
    return gaps


def pair_separation(poses: np.ndarray, safety_distance: float) -> PairSeparation:
    """Closest approach and close approaches over every pair of vessels and every instant.

    ``poses``: (K, N, >= 2), x and y first. A pair's distance is ``sqrt(dx * dx + dy *
    dy)``; a NaN distance (a vessel with a NaN position) counts as infinitely far. The
    values are bit for bit those of the whole (K, N(N-1)/2) table of ``np.linalg.norm``
    over ``np.triu_indices(N, 1)``, ties broken as ``np.argmin`` of that table does
    (earliest instant, then lowest pair). Only the instants where some pair is closer
    than ``safety_distance`` (or with a non-finite or huge coordinate) have every pair
    computed; the others need only each vessel's nearest (``nearest_distances``).
    """
    x, y = _planar(poses)
    k_total, n = x.shape
    if n < 2 or not k_total:
        return PairSeparation(np.inf, 0, (0, 1), 0, 0)
    with np.errstate(over="ignore", invalid="ignore"):  # inf and huge coordinates: inf and NaN, as they should
        return _pair_separation(x, y, safety_distance)


def _pair_separation(x: np.ndarray, y: np.ndarray, safety_distance: float) -> PairSeparation:
    n = x.shape[1]
    i, j = np.triu_indices(n, 1)
    tame = _tame(x, y)
    closest = np.sqrt(_nearest_squared(x, y).min(axis=1))  # (K,) the closest pair's distance, where finite
    closest[~tame] = np.inf  # not yet known: computed below with every pair
    full = np.flatnonzero(~tame | (closest < safety_distance))  # the instants needing every pair
    rows = max(1, TILE // len(i))
    entries, below_rows = 0, 0
    previous_k, previous = -2, np.zeros(len(i), dtype=bool)
    for c0 in range(0, len(full), rows):
        ks = full[c0:c0 + rows]
        gaps = _pair_rows(x[ks], y[ks], i, j)
        closest[ks] = gaps.min(axis=1)
        below = gaps < safety_distance
        # a pair enters where it is below and was not at the instant before (never, if that
        # instant had no pair below: it is then not in `full`)
        before = np.empty_like(below)
        before[1:] = below[:-1] & (np.diff(ks) == 1)[:, None]
        before[0] = previous if ks[0] == previous_k + 1 else False
        entries += int(np.count_nonzero(below & ~before))
        below_rows += int(np.count_nonzero(below.any(axis=1)))
        previous_k, previous = int(ks[-1]), below[-1]
    k = int(np.argmin(closest))  # the first instant with the closest approach
    best = float(closest[k])
    pair = int(np.argmin(_pair_rows(x[k:k + 1], y[k:k + 1], i, j)[0]))
    return PairSeparation(best, k, (int(i[pair]), int(j[pair])), entries, below_rows)
