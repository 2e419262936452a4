"""Time-varying formations (the paper's Remark 2): scheduled shapes, in the world frame
or in the leader's frame, and the offsets d_ij(t) with the derivatives the reference needs.

A shape gives each vessel's slot relative to the leader, ``s_i`` (the leader's is 0);
a link's offset is ``d_ij = s_i - s_j`` (so every cycle closes). Shapes follow each other
at their ``start_s``; the change from one to the next is blended over ``transition_s``
with the C3 polynomial ``B(x) = 35x^4 - 84x^5 + 70x^6 - 20x^7`` (its first three
derivatives vanish at both ends), so the offsets' velocity, acceleration and jerk stay
continuous and bounded: the reference heading rate (12) needs the jerk.

Frames: ``"world"``: ``d_ij(t) = b_ij(t)`` in world axes. ``"leader"``: the offsets are in
the leader's frame (x forward, y to port) and turn with its *reference* heading psi(t),
``d = R(psi) b``, with (``S`` the rotation by +90 degrees, ``S^2 = -I``)

    d'   = R (b' + psi' S b)
    d''  = R (b'' + 2 psi' S b' + psi'' S b - psi'^2 b)
    d''' = R (b''' + 3 psi' S b'' + 3 psi'' S b' - 3 psi'^2 b' + psi''' S b - 3 psi' psi'' b - psi'^3 S b).

psi and its derivatives reach each follower in the broadcasts (``Broadcast.frame``): the
leader sends its scheduled heading, each follower relays the weighted frame it received.
That is one more number per message, computed on board from messages only: the law
stays decentralised.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from formation_mj.control.broadcast import Broadcast
from formation_mj.control.topology import Link
from formation_mj.dynamics.vessel import ParameterError

__all__ = ["Shape", "Formation", "blend", "rotate_offsets", "link_offsets", "received_frame", "FRAMES"]

FRAMES = ("world", "leader")


def blend(x: float) -> tuple[float, float, float, float]:
    """B(x) = 35x^4 - 84x^5 + 70x^6 - 20x^7 clamped to [0, 1], and its first three
    derivatives with respect to x."""
    if x <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0, 0.0, 0.0
    x2, x3 = x * x, x * x * x
    return (x3 * x * (35.0 + x * (-84.0 + x * (70.0 - 20.0 * x))),
            140.0 * x3 * (1.0 - x) ** 3,
            420.0 * x2 * (1.0 - x) ** 2 * (1.0 - 2.0 * x),
            840.0 * x * (1.0 - x) * (1.0 - 5.0 * x + 5.0 * x2))


@dataclasses.dataclass(frozen=True)
class Shape:
    """One formation shape: each vessel's slot relative to the leader, from ``start``.

    Attributes:
        start: when the change to this shape begins, s (the first shape: 0).
        slots: name -> (x, y) m, in the formation's frame; the leader's slot is (0, 0).
        name: for summaries.
    """

    start: float
    slots: dict[str, tuple[float, float]]
    name: str = ""


@dataclasses.dataclass(frozen=True)
class Formation:
    """Scheduled shapes in a frame (module docstring)."""

    frame: str = "world"  # one of FRAMES
    shapes: tuple[Shape, ...] = ()  # empty: the links' constant offsets, in `frame`
    transition: float = 10.0  # s, the blend between consecutive shapes

    def __post_init__(self) -> None:
        if self.frame not in FRAMES:
            raise ParameterError(f"must be one of {', '.join(map(repr, FRAMES))}, got {self.frame!r}", field="frame")
        if not (math.isfinite(self.transition) and self.transition > 0):
            raise ParameterError(f"must be positive, got {self.transition!r}", field="transition_s")
        starts = [shape.start for shape in self.shapes]
        if self.shapes and starts[0] != 0.0:
            raise ParameterError(f"the first shape must start at 0, got {starts[0]!r}", field="shapes")
        if any(not b > a for a, b in zip(starts, starts[1:])):
            raise ParameterError(f"shapes must start in increasing order, got {starts}", field="shapes")
        for a, b in zip(starts[1:], starts[2:]):  # a change must end before the next begins
            if not b >= a + self.transition:
                raise ParameterError(f"shapes must start at least transition_s ({self.transition} s) apart, "
                                     f"got {a} and {b}", field="shapes")

    @property
    def constant(self) -> bool:
        """Constant world-frame offsets: the paper's case (and the compiled loop's)."""
        return self.frame == "world" and len(self.shapes) <= 1

    def body_offset(self, link: Link, t: float) -> np.ndarray:
        """(4, 2): b_ij and its first three time derivatives at time t, in the formation's frame."""
        out = np.zeros((4, 2))
        if not self.shapes:
            out[0] = link.offset
            return out
        previous = None
        for shape in self.shapes:
            d = np.subtract(shape.slots[link.follower], shape.slots[link.neighbour])
            if previous is None:
                out[0] = d
            else:
                b = blend((t - shape.start) / self.transition)
                step = d - previous
                for k in range(4):
                    out[k] += step * b[k] / self.transition**k
            previous = d
        return out


def rotate_offsets(body: np.ndarray, frame: Sequence[float]) -> np.ndarray:
    """d and its derivatives (4, 2) from the body-frame offset's (4, 2) and the frame
    heading ``(psi, psi', psi'', psi''')`` (module docstring)."""
    psi, w, a, j = frame
    b0, b1, b2, b3 = body
    s0, s1, s2 = (np.array([-v[1], v[0]]) for v in (b0, b1, b2))  # S v
    inner = np.array([
        b0,
        b1 + w * s0,
        b2 + 2 * w * s1 + a * s0 - w * w * b0,
        b3 + 3 * w * s2 + 3 * a * s1 - 3 * w * w * b1 + j * s0 - 3 * w * a * b0 - w**3 * s0,
    ])
    c, s = math.cos(psi), math.sin(psi)
    return inner @ np.array([[c, s], [-s, c]])  # each row rotated by R(psi)


def received_frame(weights: np.ndarray, messages: Sequence[Broadcast]) -> tuple[float, float, float, float] | None:
    """The weighted formation frame (psi and three derivatives) of the messages that carry
    one, psi averaged after lifting each near the first; None if none carries one."""
    framed = [(w, m.frame) for w, m in zip(weights, messages) if m.frame is not None]
    if not framed:
        return None
    total = sum(w for w, _ in framed)
    if total <= 0:
        return framed[0][1]
    first = framed[0][1][0]
    lifted = [(w, (first + math.remainder(f[0] - first, 2 * math.pi), *f[1:])) for w, f in framed]
    psi, rate, acceleration, jerk = (sum(w * f[k] for w, f in lifted) / total for k in range(4))
    return psi, rate, acceleration, jerk


def link_offsets(formation: Formation | None, links: Sequence[Link], t: float,
                 frame: Sequence[float] | None) -> np.ndarray:
    """(n_links, 4, 2): each link's offset d_ij(t) and its first three derivatives, world
    axes. ``frame``: the received leader frame (needed for ``"leader"``; a follower that
    has none yet uses the frame of heading 0 at rest, and says so by its errors)."""
    out = np.zeros((len(links), 4, 2))
    for n, link in enumerate(links):
        if formation is None:
            out[n, 0] = link.offset
            continue
        body = formation.body_offset(link, t)
        if formation.frame == "leader":
            out[n] = rotate_offsets(body, frame if frame is not None else (0.0, 0.0, 0.0, 0.0))
        else:
            out[n] = body
    return out
