"""A cascaded tracking law for underactuated ships, driven by the feasible reference of
Section II-D (scene name ``"cascade"``).

The structure is that of Lefeber, Pettersen and Nijmeijer, "Tracking control of an
underactuated ship", IEEE Trans. Control Syst. Technol. 11(1), 2003: the yaw moment makes
the heading-error subsystem linear and exponentially stable, and the surge force then
stabilises the translational errors, which are coupled to the sway only through the
reference yaw rate; the sway is left to its own damping. The feedback terms below are
derived here for the model (1) in scaled inputs (docs, "Baselines").

With the reference q_bar = (p_bar, theta_bar), v_bar = (u_d, v_d), omega_bar = r_d of the
follower's ``ReferenceGenerator`` and the errors, in the follower's body frame,

    (x_e, y_e) = J(theta) (p - p_bar),  psi_e = theta - theta_bar (wrapped),

the exact error kinematics are

    x_e' = u - (u_d cos psi_e + v_d sin psi_e) + omega y_e,
    y_e' = v - (v_d cos psi_e - u_d sin psi_e) - omega x_e.

Yaw: ``tau2 = r_d' - f_omega(v) - k_psi psi_e - k_r (omega - r_d)``, so
``psi_e'' = -k_psi psi_e - k_r psi_e'``. Surge: a virtual surge speed
``alpha = u_d - k_x x_e + k_y r_d y_e`` and ``tau1 = alpha' - f_x(v) - k_u (u - alpha)``
(alpha' from the error kinematics above). On psi_e = 0, u = alpha, the translational
errors have ``d/dt (x_e^2 + (1 + k_y) y_e^2) = -2 k_x x_e^2 + 2 (1 + k_y) y_e v_e``: y_e
converges only while r_d is persistently exciting (the cascade's known condition; on a
straight leg y_e is left to the sway dynamics), where the paper's law needs only the
reference surge speed to be persistently exciting.
"""

from __future__ import annotations

import math

import numpy as np

from formation_mj.control.interface import FollowerLaw, FollowerSetup, Observation
from formation_mj.control.reference import ReferenceGenerator
from formation_mj.dynamics.vessel import ParameterError, body_acceleration

__all__ = ["CascadeTracking", "error_rates"]


def error_rates(u: float, v: float, w: float, u_d: float, v_d: float, psi_e: float, x_e: float,
                y_e: float) -> tuple[float, float]:
    """(x_e', y_e'), m/s: the body-frame position error's rates (module docstring)."""
    cp, sp = math.cos(psi_e), math.sin(psi_e)
    return u - (u_d * cp + v_d * sp) + w * y_e, v - (v_d * cp - u_d * sp) - w * x_e


class CascadeTracking(FollowerLaw):
    """Cascaded heading-then-position tracking of the follower's feasible reference.

    Parameters (scene ``[controller.parameters]``), all positive except ``k_y >= 0``:
        k_psi: heading stiffness, 1/s^2.  k_r: yaw-rate damping, 1/s.
        k_x: along-track gain of the virtual surge speed, 1/s.
        k_y: cross-track coupling through r_d, dimensionless.  k_u: surge-speed gain, 1/s.
    Extras: ``body_errors`` (x_e m, y_e m, psi_e rad).
    """

    EXTRAS = {"body_errors": (3,)}

    # Defaults: the best of scripts/tune_laws.py's 12 gain sets (docs/baselines.md), to three digits.
    def __init__(self, setup: FollowerSetup, k_psi: float = 2.29, k_r: float = 1.44, k_x: float = 1.86,
                 k_y: float = 2.45, k_u: float = 4.28):
        super().__init__(setup)
        self.gains = {"k_psi": k_psi, "k_r": k_r, "k_x": k_x, "k_y": k_y, "k_u": k_u}
        for name, value in self.gains.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ParameterError(f"must be a finite number, got {value!r}", field=name)
            if value < 0 or (value == 0 and name != "k_y"):
                raise ParameterError(f"must be {'>= 0' if name == 'k_y' else 'positive'}, got {value!r}", field=name)
        self.reference = ReferenceGenerator(setup.model, setup.links, setup.reference)
        self._errors = np.zeros(3)

    def step(self, obs: Observation) -> tuple[float, float]:
        g = self.gains
        ref = self.reference.update(obs.heading, obs.relative_positions, obs.messages, self.offsets(obs))
        self.reference.advance(self.setup.period)
        u, v, w = (float(x) for x in obs.velocity)
        (u_d, v_d), r_d = ref.velocity, ref.omega
        du_d, dr_d = ref.velocity_rate[0], ref.omega_rate
        c, s = math.cos(obs.heading), math.sin(obs.heading)
        ex, ey = ref.position_error
        x_e, y_e = c * ex + s * ey, -s * ex + c * ey
        psi_e = math.remainder(obs.heading - ref.heading, 2 * math.pi)
        dx_e, dy_e = error_rates(u, v, w, u_d, v_d, psi_e, x_e, y_e)
        f = body_acceleration(self.setup.model, obs.velocity)
        alpha = u_d - g["k_x"] * x_e + g["k_y"] * r_d * y_e
        dalpha = du_d - g["k_x"] * dx_e + g["k_y"] * (dr_d * y_e + r_d * dy_e)
        tau1 = dalpha - f[0] - g["k_u"] * (u - alpha)
        tau2 = dr_d - f[2] - g["k_psi"] * psi_e - g["k_r"] * (w - r_d)
        self._errors = np.array([x_e, y_e, psi_e])
        return tau1, tau2

    def extras(self) -> dict:
        return {"body_errors": self._errors}

    def parameters(self) -> dict:
        return dict(self.gains)
