"""The leader: a physical vessel commanded along a schedule of surge speed and yaw rate.

The schedule is a list of segments (duration, surge speed, yaw rate). Targets change
between segments along a C2 smootherstep of length ``transition_s`` centred on the
segment boundary; the first one ramps up from rest starting at t = 0. Because the
smootherstep is antisymmetric about its midpoint, a segment keeps its exact integral:
a turn segment of duration ``pi / r`` turns the leader by 180 degrees.

The leader's autopilot is inverse dynamics on its own nominal model with proportional
feedback (gain k, 1/s):
``tau1 = u_d_dot + k (u_d - vx) - f_x(v)``, ``tau2 = r_d_dot + k (r_d - omega) - f_omega(v)``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from formation_mj.vessel import ParameterError, VesselModel, body_acceleration

__all__ = ["Segment", "LeaderSchedule", "LeaderAutopilot"]


@dataclasses.dataclass(frozen=True)
class Segment:
    """One piece of the leader's schedule."""

    duration: float  # s
    surge_speed: float  # target vx, m/s
    yaw_rate: float  # target omega, rad/s


def _smootherstep(x: float) -> tuple[float, float]:
    """S(x) = 6x^5 - 15x^4 + 10x^3 on [0, 1] and its derivative."""
    if x <= 0.0:
        return 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0
    return x**3 * (10.0 + x * (-15.0 + 6.0 * x)), 30.0 * x * x * (1.0 - x) ** 2


@dataclasses.dataclass(frozen=True)
class LeaderSchedule:
    """Smoothly blended piecewise-constant surge-speed and yaw-rate targets."""

    segments: tuple[Segment, ...]
    transition: float  # blend length, s

    def __post_init__(self) -> None:
        if not self.segments:
            raise ParameterError("the leader needs at least one segment")
        if not (math.isfinite(self.transition) and self.transition > 0):
            raise ParameterError(f"transition_s must be positive, got {self.transition!r}")
        for k, seg in enumerate(self.segments):
            if not (math.isfinite(seg.duration) and seg.duration >= self.transition):
                raise ParameterError(
                    f"segment {k}: duration_s must be finite and >= transition_s ({self.transition}), got {seg.duration!r}"
                )
            if not (math.isfinite(seg.surge_speed) and math.isfinite(seg.yaw_rate)):
                raise ParameterError(f"segment {k}: speeds must be finite")

    def targets(self, t: float) -> tuple[float, float, float, float]:
        """``(u_d m/s, u_d_dot m/s^2, r_d rad/s, r_d_dot rad/s^2)`` at time t (s)."""
        u = du = r = dr = 0.0
        prev_u = prev_r = 0.0
        start = 0.0
        for k, seg in enumerate(self.segments):
            centre = 0.5 * self.transition if k == 0 else start
            s, ds = _smootherstep((t - centre) / self.transition + 0.5)
            u += (seg.surge_speed - prev_u) * s
            du += (seg.surge_speed - prev_u) * ds / self.transition
            r += (seg.yaw_rate - prev_r) * s
            dr += (seg.yaw_rate - prev_r) * ds / self.transition
            prev_u, prev_r = seg.surge_speed, seg.yaw_rate
            start += seg.duration
        return u, du, r, dr


class LeaderAutopilot:
    """Speed and yaw-rate autopilot of the leader vessel."""

    def __init__(self, model: VesselModel, schedule: LeaderSchedule, gain: float):
        if not (math.isfinite(gain) and gain > 0):
            raise ParameterError(f"autopilot_gain_per_s must be positive, got {gain!r}")
        self.model = model
        self.schedule = schedule
        self.gain = gain  # 1/s

    def step(self, t: float, v: np.ndarray) -> np.ndarray:
        """Scaled inputs (tau1 m/s^2, tau2 rad/s^2) at time t from body velocity v (3,)."""
        u, du, r, dr = self.schedule.targets(t)
        f = body_acceleration(self.model, v)
        return np.array([du + self.gain * (u - v[0]) - f[0], dr + self.gain * (r - v[2]) - f[2]])
