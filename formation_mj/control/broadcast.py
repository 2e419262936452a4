"""What each vessel broadcasts to the followers that listen to it.

A vessel knows its own heading (compass), body velocity (log and gyro), its nominal
model and the input it has just commanded; it never knows its global position. At each
control instant it sends its heading and the world-frame velocity, acceleration and
jerk of its own motion. Acceleration and jerk are those of its *nominal* model with the
commanded input held (zero-order hold), which is exactly how the input is applied until
the next control instant: for an undisturbed plant they are the true derivatives just
after the instant. Disturbances are unknown to the vessel and so are not in the message.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from formation_mj.dynamics.vessel import VesselModel, nominal_motion

__all__ = ["Broadcast", "lift", "make_broadcast", "weighted_heading"]


@dataclasses.dataclass(frozen=True)
class Broadcast:
    """One vessel's message at one control instant.

    Attributes:
        heading: theta_j, rad (continuous, not wrapped).
        velocity: world-frame velocity p_dot_j, m/s, shape (2,).
        acceleration: world-frame acceleration, m/s^2, shape (2,).
        jerk: world-frame jerk, m/s^3, shape (2,).
        frame: a leader-frame formation's heading psi and its first three derivatives
            (rad, rad/s, rad/s^2, rad/s^3), relayed from the leader
            (``formation_mj.control.formation``); None otherwise.
    """

    heading: float
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    frame: tuple[float, float, float, float] | None = None


def make_broadcast(model: VesselModel, heading: float, v: np.ndarray, tau: np.ndarray) -> Broadcast:
    """The message of a vessel with body velocity ``v`` (3,) and held input ``tau`` (2,)."""
    vx, vy, w = float(v[0]), float(v[1]), float(v[2])
    vdot, vddot = nominal_motion(model, v, tau)  # tau is constant while held
    ax, ay = vdot[0] - w * vy, vdot[1] + w * vx  # body-frame acceleration of the position
    jx = vddot[0] - vdot[2] * vy - w * vdot[1] - w * ay  # and its jerk, rotated with the body
    jy = vddot[1] + vdot[2] * vx + w * vdot[0] + w * ax
    c, s = math.cos(heading), math.sin(heading)
    return Broadcast(
        heading=float(heading),
        velocity=np.array([c * vx - s * vy, s * vx + c * vy]),
        acceleration=np.array([c * ax - s * ay, s * ax + c * ay]),
        jerk=np.array([c * jx - s * jy, s * jx + c * jy]),
    )


def weighted_heading(weights: list[float], headings: list[float], near: float) -> float:
    """Weighted circular mean of headings, lifted to within pi of ``near``, rad."""
    s = sum(w * math.sin(h) for w, h in zip(weights, headings))
    c = sum(w * math.cos(h) for w, h in zip(weights, headings))
    mean = math.atan2(s, c) if (s or c) else near
    return lift(mean, near)


def lift(angle: float, near: float) -> float:
    """``angle + 2*pi*k`` closest to ``near``, rad."""
    return near + math.remainder(angle - near, 2.0 * math.pi)
