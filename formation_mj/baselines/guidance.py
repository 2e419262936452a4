"""A practitioner's guidance law: line-of-sight to a virtual target with surge and heading
autopilots (scene name ``"los"``).

Guidance as in Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control*
(Wiley, 2011), ch. 10, and Breivik and Fossen, "Guidance laws for planar motion control",
CDC 2008: the follower chases its slot p_bar (8), a target moving with the slot velocity
v_t = sum_j w_ij p_dot_j (from the broadcasts). With e = p_bar - p and the target's course
unit vector t (|v_t| > speed_floor), the aim point is ``a = p_bar + Delta t`` (lookahead
Delta, m) and

    psi_d = atan2(a - p),   u_d = max(0, |v_t| + k_s e.t) * max(cos(theta - psi_d), 0),

so the follower speeds up while its slot is ahead and slows while it has overshot; with
a target at rest it aims at the slot itself with ``u_d = k_s |e|``. With sideslip (crab)
compensation (``sideslip_compensation``, on by default; Fossen 2011, sec. 10.3.2) the
heading command is the course to the aim minus the hull's measured sideslip
``beta = atan2(vy, vx)``, so that the velocity, not the bow, points at the aim: a hull
that turns slides outwards, and without it the follower lags its slot in every turn.
Autopilots on the nominal model (feedback linearising, as the leader's):

    tau1 = k_u (u_d - vx) - f_x(v),
    tau2 = r_t - f_omega(v) - k_psi wrap(theta - psi_d) - k_r (omega - r_t),

with the target's course rate r_t = (v_t x a_t) / |v_t|^2 from the broadcast
accelerations as feedforward. No model of the sway, no reference generator: what a
practitioner would tune on a real hull.
"""

from __future__ import annotations

import math

import numpy as np

from formation_mj.control.interface import FollowerLaw, FollowerSetup, Observation, slot_offsets
from formation_mj.dynamics.vessel import ParameterError, body_acceleration

__all__ = ["LineOfSightGuidance", "course_rate"]


def course_rate(velocity: np.ndarray, acceleration: np.ndarray) -> float:
    """d/dt atan2(v_y, v_x) = (v x a) / |v|^2, rad/s, of a point with world velocity
    ``velocity`` (m/s, non-zero) and acceleration ``acceleration`` (m/s^2)."""
    return float(velocity[0] * acceleration[1] - velocity[1] * acceleration[0]) / float(velocity @ velocity)


class LineOfSightGuidance(FollowerLaw):
    """Line-of-sight guidance to the slot with surge and heading autopilots.

    Parameters (scene ``[controller.parameters]``), all positive:
        lookahead_m: Delta, m.  k_s: along-track speed gain, 1/s.  k_u: surge gain, 1/s.
        k_psi: heading stiffness, 1/s^2.  k_r: yaw-rate damping, 1/s.
        speed_floor_m_s: below this target speed the target is treated as at rest, m/s
        (and below it the hull's own speed gives no sideslip).
        sideslip_compensation: subtract the hull's sideslip from the heading command (bool).
    Extras: ``guidance`` (along-track e.t m, cross-track m, desired heading psi_d rad).
    """

    EXTRAS = {"guidance": (3,)}

    # Defaults: the best of scripts/tune_laws.py's 12 gain sets (docs/baselines.md), to three digits.
    def __init__(self, setup: FollowerSetup, lookahead_m: float = 1.94, k_s: float = 1.48, k_u: float = 3.66,
                 k_psi: float = 6.16, k_r: float = 8.97, speed_floor_m_s: float = 0.02,
                 sideslip_compensation: bool = True):
        super().__init__(setup)
        self.gains = {"lookahead_m": lookahead_m, "k_s": k_s, "k_u": k_u, "k_psi": k_psi, "k_r": k_r,
                      "speed_floor_m_s": speed_floor_m_s}
        for name, value in self.gains.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
                raise ParameterError(f"must be a positive finite number, got {value!r}", field=name)
        if not isinstance(sideslip_compensation, bool):
            raise ParameterError(f"must be true or false, got {sideslip_compensation!r}", field="sideslip_compensation")
        self.sideslip_compensation = sideslip_compensation
        self.weights, self.constant = slot_offsets(setup.links)
        self._guidance = np.zeros(3)

    def step(self, obs: Observation) -> tuple[float, float]:
        g = self.gains
        d = self.offsets(obs)  # time-varying offsets (Remark 2), or the constant ones
        d = d if d is not None else np.stack([self.constant, np.zeros_like(self.constant),
                                              np.zeros_like(self.constant)], axis=1)
        e = self.weights @ (obs.relative_positions + d[:, 0])  # p_bar - p, world, m
        v_t = self.weights @ (np.array([m.velocity for m in obs.messages]) + d[:, 1])
        a_t = self.weights @ (np.array([m.acceleration for m in obs.messages]) + d[:, 2])
        speed = math.hypot(v_t[0], v_t[1])
        if speed > g["speed_floor_m_s"]:
            t = v_t / speed
            aim = e + g["lookahead_m"] * t
            along, cross = float(e @ t), float(t[0] * e[1] - t[1] * e[0])
            target_speed = max(0.0, speed + g["k_s"] * along)
            r_t = course_rate(v_t, a_t)
        else:  # a target at rest: aim at the slot itself
            aim, along, cross = e, float(math.hypot(e[0], e[1])), 0.0
            target_speed, r_t = g["k_s"] * along, 0.0
        psi_d = math.atan2(aim[1], aim[0]) - self._sideslip(obs.velocity)
        heading_error = math.remainder(obs.heading - psi_d, 2 * math.pi)
        u_d = target_speed * max(math.cos(heading_error), 0.0)
        f = body_acceleration(self.setup.model, obs.velocity)
        tau1 = g["k_u"] * (u_d - obs.velocity[0]) - f[0]
        tau2 = r_t - f[2] - g["k_psi"] * heading_error - g["k_r"] * (obs.velocity[2] - r_t)
        self._guidance = np.array([along, cross, psi_d])
        return tau1, tau2

    def _sideslip(self, velocity: np.ndarray) -> float:
        """beta = atan2(vy, vx), rad, where compensated and the hull moves faster than the floor; else 0."""
        vx, vy = float(velocity[0]), float(velocity[1])
        if not self.sideslip_compensation or math.hypot(vx, vy) <= self.gains["speed_floor_m_s"]:
            return 0.0
        return math.atan2(vy, vx)

    def extras(self) -> dict:
        return {"guidance": self._guidance}

    def parameters(self) -> dict:
        return {**self.gains, "sideslip_compensation": self.sideslip_compensation}
