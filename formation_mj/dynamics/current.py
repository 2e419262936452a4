"""Ocean current: uniform, sheared in space, and oscillating in time.

``V_c(p, t) = V0 + G p + A sin(2 pi t / T)`` in the world frame (m/s), with ``G`` the
2x2 spatial gradient (1/s), ``A`` the amplitude (m/s) and ``T`` the period (s). The
plants evaluate it at each vessel's position at every RK stage; its total derivative
along the vessel's path, ``G p_dot + dA/dt``, enters the body-frame dynamics.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from formation_mj.dynamics.vessel import ParameterError

__all__ = ["Current"]


@dataclasses.dataclass(frozen=True)
class Current:
    """A world-frame ocean current field."""

    velocity: tuple[float, float] = (0.0, 0.0)  # V0, m/s
    gradient: tuple[tuple[float, float], tuple[float, float]] = ((0.0, 0.0), (0.0, 0.0))  # G = dV/dp, 1/s
    amplitude: tuple[float, float] = (0.0, 0.0)  # A, m/s
    period: float = 0.0  # T, s (needed when A != 0)

    def __post_init__(self) -> None:
        if any(self.amplitude) and not (math.isfinite(self.period) and self.period > 0):
            raise ParameterError(f"must be positive for an oscillating current, got {self.period!r}", field="period_s")

    @property
    def zero(self) -> bool:
        return not (any(self.velocity) or any(map(any, self.gradient)) or any(self.amplitude))

    @property
    def uniform(self) -> bool:
        return not any(map(any, self.gradient))

    def __call__(self, p: np.ndarray, p_dot: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Current and its rate along the vessels' motion at positions p (N, 2), velocities
        p_dot (N, 2) and time t: ``(V (N, 2), dV/dt (N, 2))``, m/s and m/s^2."""
        g = np.asarray(self.gradient)
        v = np.asarray(self.velocity) + p @ g.T
        rate = p_dot @ g.T
        if self.period:
            w = 2 * math.pi / self.period
            v = v + np.asarray(self.amplitude) * math.sin(w * t)
            rate = rate + np.asarray(self.amplitude) * w * math.cos(w * t)
        return v, rate
