"""On-board feasible reference generator of a follower (Section II-D, (8), (12), (13)).

Inputs available on board follower ``i``: its own heading, the relative positions
``p_j - p_i`` of its neighbours, and their broadcasts (``formation_mj.control.broadcast``).
From these:

* ``e_xy = p_i - p_bar_i = -sum_j w_ij (p_j - p_i + d_ij)`` (8), without global positions;
* ``p_bar`` derivatives are the weighted broadcast velocity, acceleration and jerk;
* ``theta_bar`` is the follower's own integrator state. With ``f_y^C = -eta*vx*omega``
  (both paper models) (12) is algebraic in omega_bar (docs/math-notes.md):
  ``omega_bar = (f_y^D(vy_bar) - a_y) / ((eta - 1) * vx_bar)``,
  ``vx_bar_dot = omega_bar*vy_bar + a_x``, ``vy_bar_dot = -omega_bar*vx_bar + a_y``,
  and ``omega_bar_dot`` is its exact time derivative (uses the broadcast jerk).

Low-speed treatment (``ReferenceOptions.low_speed``): ``"literal"`` divides by ``vx_bar``
and raises ``ReferenceSingularity`` at zero; ``"regularized"`` replaces ``1/vx_bar`` by
``vx_bar / (vx_bar^2 + sigma^2)``; ``"bounded"`` (the default) writes
``omega_bar = n vx_bar / D`` with ``n = (f_y^D(vy_bar) - a_y) / (eta - 1)`` and

    D = vx_bar^2 + F (sigma^2 + (n / W)^2),    F = exp(-vx_bar^2 / sigma^2),

``W = ReferenceOptions.max_yaw_rate`` (rad/s), and passes it through the hull's turning
ability ``turning_limit``: kept where ``|omega_bar| <= 0.75 W``, bent smoothly towards
``+-W`` above. Both terms of D fade with speed, so above a few sigma (12) is exact up to
a relative ``F (sigma^2 / vx_bar^2 + (omega_exact / W)^2)`` (below 1e-10 above 5 sigma)
wherever the yaw rate it asks is within 0.75 W: the reference is bounded at low speed by D
and at any speed only by what the hull can turn. At rest ``|omega_bar| <= W / 2`` and
``|d omega_bar / d vx_bar| <= W / (2 sigma)`` (AM-GM on D), where the "regularized" form
grows like ``n / sigma^2`` (``omega_bar_dot`` in the hundreds of rad/s^2 while a
neighbour's transient mixes into a reference at rest); ``|omega_bar| <= W`` everywhere.
A treatment is reported *active* while it changes omega_bar by more
than 1 %, and its size as the residual of (12),
``r = (eta - 1) vx_bar omega_bar - (f_y^D(vy_bar) - a_y)`` (m/s^2): the sway acceleration
the reference asks of the hull beyond what its sway dynamics give (zero where feasible).
The reference derivatives passed on to the controller are always the exact derivatives
of the reference actually generated, so the reduced error dynamics (20) hold exactly
either way; the treatment only makes the reference infeasible for the vessel, by r,
while it is active.

``theta_bar`` is advanced between control instants by a second-order Taylor step
``theta_bar += h*omega_bar + h^2/2*omega_bar_dot``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Literal

import numpy as np

from formation_mj.control.broadcast import Broadcast, lift, weighted_heading
from formation_mj.control.topology import Link
from formation_mj.dynamics.vessel import ParameterError, VesselModel
from formation_mj.errors import ReferenceSingularity

__all__ = ["ReferenceOptions", "Reference", "ReferenceGenerator", "ReferenceSingularity", "feasible_motion",
           "turning_limit"]

LOW_SPEED = ("literal", "regularized", "bounded")
LOW_SPEED_ACTIVE_FRACTION = 0.01
SPEED_SINGULARITY = ("reference surge speed vx_bar is exactly zero: (12) has no solution for omega_bar "
                     "under the literal low-speed treatment (use low_speed = 'regularized')")


@dataclasses.dataclass(frozen=True)
class ReferenceOptions:
    """How the reference generator treats low speed and picks its initial heading."""

    low_speed: Literal["literal", "regularized", "bounded"] = "bounded"
    speed_scale: float = 0.05  # sigma of the regularised division, m/s
    initial_heading: Literal["neighbours", "own", "motion"] = "neighbours"
    max_yaw_rate: float = 1.0  # W of the "bounded" treatment, rad/s: |omega_bar| < W; exact up to 0.75 W

    def __post_init__(self) -> None:
        if self.low_speed not in LOW_SPEED:
            raise ParameterError(f"must be one of {', '.join(map(repr, LOW_SPEED))}, got {self.low_speed!r}", field="low_speed")
        if not (math.isfinite(self.max_yaw_rate) and self.max_yaw_rate > 0):
            raise ParameterError(f"must be positive and finite, got {self.max_yaw_rate!r}", field="max_yaw_rate")
        if self.initial_heading not in ("neighbours", "own", "motion"):
            raise ParameterError(f"must be 'neighbours', 'own' or 'motion', got {self.initial_heading!r}",
                                 field="initial_heading")
        if not (math.isfinite(self.speed_scale) and self.speed_scale > 0):
            raise ParameterError(f"must be positive and finite, got {self.speed_scale!r}", field="speed_scale")


@dataclasses.dataclass(frozen=True)
class Reference:
    """The reference of one follower at one instant.

    Attributes:
        position_error: e_xy = p_i - p_bar_i, world frame, m, shape (2,).
        heading: theta_bar, rad.
        velocity: (vx_bar, vy_bar), m/s, shape (2,) (13).
        omega: omega_bar, rad/s.
        velocity_rate: (vx_bar_dot, vy_bar_dot), m/s^2, shape (2,).
        omega_rate: omega_bar_dot, rad/s^2.
        world_velocity: p_bar_dot, m/s, shape (2,).
        low_speed_active: whether the low-speed treatment changed omega_bar by > 1 %.
        sway_residual: the residual of (12), m/s^2 (module docstring; 0 where feasible).
    """

    position_error: np.ndarray
    heading: float
    velocity: np.ndarray
    omega: float
    velocity_rate: np.ndarray
    omega_rate: float
    world_velocity: np.ndarray
    low_speed_active: bool
    sway_residual: float = 0.0


TURNING_KNEE = 0.75  # turning_limit keeps rates up to this fraction of the limit


def turning_limit(rate: float, limit: float) -> tuple[float, float]:
    """The hull's turning ability: ``rate`` (rad/s) kept where ``|rate| <= 0.75 limit``
    (TURNING_KNEE), bent smoothly (C^2) towards ``+-limit`` above it. Returns the limited
    rate and its slope."""
    knee = TURNING_KNEE * limit
    if abs(rate) <= knee:
        return rate, 1.0
    span = limit - knee
    t = math.tanh((abs(rate) - knee) / span)
    return math.copysign(knee + span * t, rate), 1.0 - t * t


def feasible_motion(
    model: VesselModel,
    options: ReferenceOptions,
    heading: float,
    velocity: np.ndarray,
    acceleration: np.ndarray,
    jerk: np.ndarray,
) -> tuple[np.ndarray, float, np.ndarray, float, bool, float]:
    """Body-frame reference motion from theta_bar and the world-frame derivatives of p_bar.

    Returns:
        ``(v_bar (2,), omega_bar, v_bar_dot (2,), omega_bar_dot, low_speed_active,
        sway_residual)``, the last the residual of (12) in m/s^2.

    Raises:
        ReferenceSingularity: literal treatment and vx_bar == 0.
    """
    c, s = math.cos(heading), math.sin(heading)
    vx = c * velocity[0] + s * velocity[1]
    vy = -s * velocity[0] + c * velocity[1]
    ax = c * acceleration[0] + s * acceleration[1]
    ay = -s * acceleration[0] + c * acceleration[1]
    jy = -s * jerk[0] + c * jerk[1]
    sigma2 = options.speed_scale**2
    k = 1.0 / (model.eta - 1.0)
    numerator = model.sway_damping(vy) - ay
    if options.low_speed == "bounded":
        n = k * numerator
        fade = math.exp(-vx * vx / sigma2)
        w2 = options.max_yaw_rate**2
        low = sigma2 + n * n / w2
        den = vx * vx + fade * low
        inner = n * vx / den
        omega, slope = turning_limit(inner, options.max_yaw_rate)
        kept = (vx * vx / den) * (omega / inner if inner != 0.0 else 1.0)  # omega_bar / (12)'s, 1 where exact
        active = 1.0 - kept > LOW_SPEED_ACTIVE_FRACTION
        vx_dot = omega * vy + ax
        vy_dot = -omega * vx + ay
        n_dot = k * (model.sway_damping_slope(vy) * vy_dot - (-omega * ax + jy))
        den_dot = 2.0 * vx * vx_dot * (1.0 - fade * low / sigma2) + 2.0 * fade * n * n_dot / w2
        omega_dot = slope * ((n_dot * vx + n * vx_dot) * den - n * vx * den_dot) / (den * den)
        residual = (model.eta - 1.0) * vx * omega - numerator
        return np.array([vx, vy]), omega, np.array([vx_dot, vy_dot]), omega_dot, active, residual
    if options.low_speed == "literal":
        if vx == 0.0:
            raise ReferenceSingularity(SPEED_SINGULARITY)
        gain, gain_slope, active = 1.0 / vx, -1.0 / vx**2, False
    else:
        den = vx * vx + sigma2
        gain, gain_slope = vx / den, (sigma2 - vx * vx) / den**2
        active = sigma2 / den > LOW_SPEED_ACTIVE_FRACTION
    omega = k * numerator * gain
    vx_dot = omega * vy + ax
    vy_dot = -omega * vx + ay
    numerator_dot = model.sway_damping_slope(vy) * vy_dot - (-omega * ax + jy)
    omega_dot = k * (numerator_dot * gain + numerator * gain_slope * vx_dot)
    residual = (model.eta - 1.0) * vx * omega - numerator
    return np.array([vx, vy]), omega, np.array([vx_dot, vy_dot]), omega_dot, active, residual


class ReferenceGenerator:
    """Follower ``i``'s reference generator; holds theta_bar between control instants."""

    def __init__(self, model: VesselModel, links: tuple[Link, ...], options: ReferenceOptions):
        if model.eta == 1.0:
            raise ParameterError("m11 == m22: (12) does not determine omega_bar (eta - 1 = 0)")
        self.model = model
        self.links = links
        self.options = options
        self._weights = np.array([link.weight for link in links])
        self._offsets = np.array([link.offset for link in links], dtype=float)
        self.heading: float | None = None  # theta_bar, rad; set on the first update
        self._last: tuple[float, float] | None = None

    def update(
        self, own_heading: float, relative_positions: np.ndarray, messages: Sequence[Broadcast],
        offsets: np.ndarray | None = None,
    ) -> Reference:
        """The reference now.

        Args:
            own_heading: theta_i, rad.
            relative_positions: p_j - p_i for each link, m, shape (n_links, 2).
            messages: each neighbour's latest broadcast, in link order.
            offsets: time-varying offsets d_ij(t) with their first three derivatives,
                (n_links, 4, 2) (``formation.link_offsets``); None: the links' constant ones.
        """
        w = self._weights
        velocity = w @ np.array([m.velocity for m in messages])
        acceleration = w @ np.array([m.acceleration for m in messages])
        jerk = w @ np.array([m.jerk for m in messages])
        if offsets is None:
            error = -(w @ (relative_positions + self._offsets))
        else:  # (8) with d_ij(t): the derivatives of p_bar gain those of the offsets (Remark 2)
            error = -(w @ (relative_positions + offsets[:, 0]))
            velocity = velocity + w @ offsets[:, 1]
            acceleration = acceleration + w @ offsets[:, 2]
            jerk = jerk + w @ offsets[:, 3]
        if self.heading is None:
            self.heading = self._initial_heading(own_heading, messages, velocity, acceleration)
        v_bar, omega, v_dot, omega_dot, active, residual = feasible_motion(
            self.model, self.options, self.heading, velocity, acceleration, jerk
        )
        self._last = (omega, omega_dot)
        return Reference(error, self.heading, v_bar, omega, v_dot, omega_dot, velocity, active, residual)

    def advance(self, h: float) -> None:
        """Integrate theta_bar over one control period ``h`` (s) after an update."""
        if self._last is None or self.heading is None:
            raise RuntimeError("advance before update: the reference has no rate to integrate")
        omega, omega_dot = self._last
        self.heading += h * omega + 0.5 * h * h * omega_dot

    def _initial_heading(self, own, messages, velocity, acceleration) -> float:
        """theta_bar(0): the paper leaves it open (docs/math-notes.md); see ReferenceOptions."""
        choice = self.options.initial_heading
        if choice == "own":
            return own
        if choice == "motion":
            for vector, scale in ((velocity, self.options.speed_scale), (acceleration, 1e-9)):
                if np.hypot(*vector) > scale:
                    return lift(math.atan2(vector[1], vector[0]), own)
        return weighted_heading(list(self._weights), [m.heading for m in messages], own)
