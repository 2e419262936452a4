"""The leader: a physical vessel commanded along a schedule of surge speed and yaw rate.

The schedule is a list of segments (duration, surge speed, yaw rate). Targets change
between segments along a C2 smootherstep of length ``transition_s`` centred on the
segment boundary; the first one ramps, starting at t = 0, from the leader's initial surge
speed and yaw rate (rest unless the scene gives the leader an initial velocity). Because the
smootherstep is antisymmetric about its midpoint, a segment keeps its exact integral:
a turn segment of duration ``pi / r`` turns the leader by 180 degrees.

The leader's autopilot is inverse dynamics on its own nominal model with feedback of
gain k (1/s): proportional on surge speed, and a critically damped PD on heading about
the scheduled heading ``psi_d = theta(0) + integral of r_d`` (so a plant that is not the
nominal model still turns the scheduled angle):
``tau1 = u_d_dot + k (u_d - vx) - f_x(v)``,
``tau2 = r_d_dot - 2k (omega - r_d) - k^2 (theta - psi_d) - f_omega(v)``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from formation_mj.dynamics.vessel import ParameterError, VesselModel, body_acceleration

__all__ = ["Segment", "LeaderSchedule", "LeaderAutopilot"]


@dataclasses.dataclass(frozen=True)
class Segment:
    """One piece of the leader's schedule."""

    duration: float  # s
    surge_speed: float  # target vx, m/s
    yaw_rate: float  # target omega, rad/s


def _smootherstep(x: float) -> tuple[float, float, float]:
    """S(x) = 6x^5 - 15x^4 + 10x^3 clamped to [0, 1], its derivative and its integral from 0."""
    if x <= 0.0:
        return 0.0, 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0, x - 0.5
    return x**3 * (10.0 + x * (-15.0 + 6.0 * x)), 30.0 * x * x * (1.0 - x) ** 2, x**4 * (2.5 + x * (-3.0 + x))


def _smootherstep_curvature(x: float) -> float:
    """S''(x) = 60 x (1 - x) (1 - 2x) on (0, 1), zero outside."""
    return 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) if 0.0 < x < 1.0 else 0.0


@dataclasses.dataclass(frozen=True)
class LeaderSchedule:
    """Smoothly blended piecewise-constant surge-speed and yaw-rate targets."""

    segments: tuple[Segment, ...]
    transition: float  # blend length, s
    start_speed: float = 0.0  # surge speed target at t = 0, m/s
    start_yaw_rate: float = 0.0  # yaw rate target at t = 0, rad/s

    def __post_init__(self) -> None:
        if not self.segments:
            raise ParameterError("the leader needs at least one segment")
        if not (math.isfinite(self.transition) and self.transition > 0):
            raise ParameterError(f"must be positive, got {self.transition!r}", field="transition_s")
        for k, seg in enumerate(self.segments):
            if not (math.isfinite(seg.duration) and seg.duration >= self.transition):
                raise ParameterError(f"segment {k}: duration_s must be finite and >= transition_s ({self.transition}), "
                                     f"got {seg.duration!r}")
            if not (math.isfinite(seg.surge_speed) and math.isfinite(seg.yaw_rate)):
                raise ParameterError(f"segment {k}: speeds must be finite")

    def targets(self, t: float) -> tuple[float, float, float, float, float]:
        """``(u_d m/s, u_d_dot m/s^2, r_d rad/s, r_d_dot rad/s^2, turned rad)`` at time t (s).

        ``turned`` is the integral of r_d from 0 to t.
        """
        u, du, r, dr, turned = self.start_speed, 0.0, self.start_yaw_rate, 0.0, self.start_yaw_rate * t
        prev_u, prev_r = self.start_speed, self.start_yaw_rate
        start = 0.0
        for k, seg in enumerate(self.segments):
            centre = 0.5 * self.transition if k == 0 else start
            x0 = 0.5 - centre / self.transition
            s, ds, area = _smootherstep((t - centre) / self.transition + 0.5)
            step_u, step_r = seg.surge_speed - prev_u, seg.yaw_rate - prev_r
            u += step_u * s
            du += step_u * ds / self.transition
            r += step_r * s
            dr += step_r * ds / self.transition
            turned += step_r * self.transition * (area - _smootherstep(x0)[2])
            prev_u, prev_r = seg.surge_speed, seg.yaw_rate
            start += seg.duration
        return u, du, r, dr, turned

    def yaw_rate_curvature(self, t: float) -> float:
        """r_d_ddot at time t, rad/s^3 (the third derivative of the scheduled heading)."""
        out, prev_r, start = 0.0, self.start_yaw_rate, 0.0
        for k, seg in enumerate(self.segments):
            centre = 0.5 * self.transition if k == 0 else start
            out += (seg.yaw_rate - prev_r) * _smootherstep_curvature((t - centre) / self.transition + 0.5) \
                / self.transition**2
            prev_r = seg.yaw_rate
            start += seg.duration
        return out


class LeaderAutopilot:
    """Speed and yaw-rate autopilot of the leader vessel."""

    def __init__(self, model: VesselModel, schedule: LeaderSchedule, gain: float):
        if not (math.isfinite(gain) and gain > 0):
            raise ParameterError(f"must be positive, got {gain!r}", field="autopilot_gain_per_s")
        self.model = model
        self.schedule = schedule
        self.gain = gain  # 1/s
        self.initial_heading: float | None = None  # theta(0), rad

    def frame(self, t: float, heading: float) -> tuple[float, float, float, float]:
        """The leader's reference heading psi_d(t) = theta(0) + integral of r_d, and its first
        three derivatives (rad, rad/s, rad/s^2, rad/s^3): what a leader-frame formation turns
        with. ``heading`` fixes theta(0) on the first call, as ``step`` does."""
        if self.initial_heading is None:
            self.initial_heading = heading
        _, _, r, dr, turned = self.schedule.targets(t)
        return self.initial_heading + turned, r, dr, self.schedule.yaw_rate_curvature(t)

    def step(self, t: float, heading: float, v: np.ndarray) -> np.ndarray:
        """Scaled inputs (tau1 m/s^2, tau2 rad/s^2) at time t from heading (rad) and body velocity v (3,).

        The first call fixes theta(0), the start of the scheduled heading.
        """
        if self.initial_heading is None:
            self.initial_heading = heading
        u, du, r, dr, turned = self.schedule.targets(t)
        f = body_acceleration(self.model, v)
        k = self.gain
        heading_error = heading - (self.initial_heading + turned)
        return np.array([du + k * (u - v[0]) - f[0], dr - 2 * k * (v[2] - r) - k * k * heading_error - f[2]])
