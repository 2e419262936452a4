"""A real craft: its maneuvering model, its thrusters and its shape, and their derivative.

A craft's state is its pose, its velocity and its thrusters' shaft speeds. ``derivative``
is the one right-hand side both craft plants integrate (``plants.craft``): MuJoCo through
its passive-force callback and actuator dynamics, the model plant directly.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from formation_mj.dynamics.maneuvering import ManeuveringModel, nominal_paper_model
from formation_mj.dynamics.thrusters import ThrusterSet
from formation_mj.dynamics.vessel import VesselModel
from formation_mj.environment.exposure import HullExposure
from formation_mj.errors import ParameterError

__all__ = ["Craft", "body_derivative"]


@dataclasses.dataclass(frozen=True)
class Craft:
    """One craft type.

    Attributes:
        name: its name ("otter", "cybership2").
        model: the 3-DOF maneuvering model.
        thrusters: its thrusters, in actuator order.
        length, beam: overall length and beam, m (for figures and the nondimensional
            measures of maneuvering trials).
        mjcf: the shape (a hull file: ``config.hull``'s contract without the motors).
        source: the citation of its parameters.
        exposure: its draft and shape above water, for waves and wind (None: not given).
    """

    name: str
    model: ManeuveringModel
    thrusters: ThrusterSet
    length: float
    beam: float
    mjcf: Path
    source: str
    exposure: HullExposure | None = None

    def __post_init__(self) -> None:
        for name in ("length", "beam"):
            if not getattr(self, name) > 0:
                raise ParameterError(f"must be positive, got {getattr(self, name)!r}", field=name)

    @property
    def nominal(self) -> VesselModel:
        """The diagonal model the paper's controller uses for this craft (``nominal_paper_model``)."""
        return nominal_paper_model(self.model)

    def command_fractions(self, fractions) -> np.ndarray:
        """Shaft commands (rad/s) from fractions of their limits: +1 is ``n_max``, -1 is ``n_min``."""
        f = np.asarray(fractions, dtype=float)
        if f.shape != (len(self.thrusters.propellers),):
            raise ParameterError(f"needs {len(self.thrusters.propellers)} commands "
                                 f"({', '.join(self.thrusters.names)}), got {f.size}", field="inputs")
        if not np.all(np.isfinite(f)) or np.any(np.abs(f) > 1.0):
            raise ParameterError(f"must be fractions in [-1, 1], got {list(f)}", field="inputs")
        low, high = self.thrusters.limits
        return np.where(f >= 0.0, f * high, -f * low)


def body_derivative(craft: Craft, nu: np.ndarray, n: np.ndarray, n_command: np.ndarray, current_body: np.ndarray,
                    current_rate: np.ndarray, delta: np.ndarray,
                    external: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(nu_dot, n_dot)`` of G crafts of one type.

    Args:
        nu: body velocities (u, v, r), m/s and rad/s, shape (G, 3).
        n, n_command: shaft speeds and their (already limited) commands, rad/s, shape (G, p).
        current_body: the current's velocity in each body frame (u_c, v_c), m/s, (G, 2).
        current_rate: ``R^T dV_c/dt`` along each path, body frame, m/s^2, (G, 2).
        delta: disturbance accelerations (body frame), m/s^2 and rad/s^2, (G, 3).
        external: environmental body force and moment (waves, wind), N and N m, (G, 3), or None.

    Returns:
        ``nu_dot`` (G, 3) and ``n_dot`` (G, p).
    """
    r = nu[:, 2]
    nu_r = nu.copy()
    nu_r[:, :2] -= current_body
    force = craft.thrusters.body_force(n)
    if external is not None:
        force = force + external
    nu_dot = craft.model.acceleration(nu_r, force) + delta
    nu_dot[:, 0] += r * current_body[:, 1] + current_rate[:, 0]  # d(nu_c)/dt = -S(r) nu_c + R^T dV_c/dt
    nu_dot[:, 1] += -r * current_body[:, 0] + current_rate[:, 1]
    return nu_dot, (n_command - n) / craft.thrusters.time_constants
