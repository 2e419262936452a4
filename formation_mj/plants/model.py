"""The independent numpy/scipy plant: the network's ODEs (1a)-(1b) integrated directly.

The state is kept in MuJoCo's generalized coordinates for a planar vessel (slide x,
slide y, hinge yaw): ``q = (x, y, theta)`` and ``q_dot`` in the world frame. The right-hand
side converts to the body frame, applies (1b) and converts back, so fixed-step RK4 here
takes the same steps in the same variables as MuJoCo's RK4 integrator, and the two
plants can be compared to round-off. ``integrator = "adaptive"`` instead integrates each
control period with scipy's DOP853 to the scene's tolerances.
"""

from __future__ import annotations

import numpy as np

from formation_mj.dynamics.vessel import body_acceleration, coefficients
from formation_mj.errors import PlantError
from formation_mj.plants.base import PlantDiverged, whole_steps
from formation_mj.config.specs import PlantSpec

__all__ = ["ModelPlant", "environment_delta", "fleet_rhs"]


def environment_delta(environment, masses: np.ndarray, t: float, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
    """The sea's and wind's loads on the paper's hulls as the disturbance accelerations they
    are in (1b): ``tau_env / (m11, m22, m33)``, body frame, (N, 3) (m/s^2, m/s^2, rad/s^2).

    Args:
        environment: the plant's ``EnvironmentField``.
        masses: (N, 3) the simulated models' m11, m22, m33.
        q, qdot: poses and world-frame velocities, (N, 3).
    """
    c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
    nu = np.stack([c * qdot[:, 0] + s * qdot[:, 1], -s * qdot[:, 0] + c * qdot[:, 1], qdot[:, 2]], axis=1)
    return environment.total(t, q, nu) / masses


def fleet_rhs(coeffs, q, qdot, tau, delta, current=None):
    """Generalized acceleration of every vessel, shape (N, 3).

    With an ocean current V_c the hydrodynamics act on the velocity relative to the
    water, ``v_r = v - u_c`` with ``u_c = R(theta)^T V_c``: ``v_r_dot = f(v_r) + tau + delta``
    and ``v_dot = v_r_dot + omega (u_cy, -u_cx) + R^T dV_c/dt``.

    Args:
        coeffs: ``(m, d, alpha)`` arrays of shape (N, 3) (``vessel.coefficients``).
        q, qdot: poses and world-frame velocities, shape (N, 3).
        tau: scaled inputs, shape (N, 2).
        delta: disturbance accelerations (body frame), shape (N, 3).
        current: None, or ``(V_c, dV_c/dt)`` at each vessel, world frame, each (N, 2).
    """
    c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
    vx = c * qdot[:, 0] + s * qdot[:, 1]
    vy = -s * qdot[:, 0] + c * qdot[:, 1]
    w = qdot[:, 2]
    v = np.stack([vx, vy, w], axis=1)
    if current is None:
        vdot = body_acceleration(coeffs, v) + delta
    else:
        (cx, cy), (rx, ry) = current[0].T, current[1].T
        ucx, ucy = c * cx + s * cy, -s * cx + c * cy
        relative = v - np.stack([ucx, ucy, np.zeros_like(w)], axis=1)
        vdot = body_acceleration(coeffs, relative) + delta
        vdot[:, 0] += w * ucy + c * rx + s * ry
        vdot[:, 1] += -w * ucx - s * rx + c * ry
    vdot[:, 0] += tau[:, 0]
    vdot[:, 2] += tau[:, 1]
    ax = vdot[:, 0] - w * vy
    ay = vdot[:, 1] + w * vx
    return np.stack([c * ax - s * ay, s * ax + c * ay, vdot[:, 2]], axis=1)


class ModelPlant:
    """Fleet ODE plant with fixed-step RK4 or adaptive DOP853."""

    name = "model"

    def __init__(self, spec: PlantSpec):
        if spec.has_crafts:
            raise PlantError(f"{spec.source}: crafts run on plants.craft_loop.CraftLoopPlant (closed_loop.build_plant)")
        self.spec = spec
        self.coeffs = coefficients(list(spec.models))
        self.disturbances = spec.disturbance_field()
        self.environment = spec.environment_field()  # the sea and wind, or None
        self.integrator = spec.integrator
        self.step = spec.physics_step  # RK4 step, s
        self.rtol, self.atol = spec.rtol, spec.atol
        self.n = len(spec.hulls)
        self.input_limits = spec.input_limits  # (N, 2) bounds on |tau|, like the MuJoCo plants' limits
        self.input_gains = spec.input_gains  # (N, 2) simulated acceleration per commanded tau (model mismatch)
        self.current = spec.current  # ocean current field
        q0 = np.asarray(spec.initial_poses, dtype=float)
        c, s = np.cos(q0[:, 2]), np.sin(q0[:, 2])
        v0 = np.asarray(spec.initial_velocities, dtype=float)
        qdot0 = np.stack([c * v0[:, 0] - s * v0[:, 1], s * v0[:, 0] + c * v0[:, 1], v0[:, 2]], axis=1)
        self._x = np.concatenate([q0, qdot0])  # (2N, 3): q rows then q_dot rows
        self._time = 0.0

    def __enter__(self) -> "ModelPlant":
        return self

    def __exit__(self, *exc) -> None:
        return None

    @property
    def time(self) -> float:
        return self._time

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        q, qdot = self._x[: self.n], self._x[self.n :]
        c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
        v = np.stack([c * qdot[:, 0] + s * qdot[:, 1], -s * qdot[:, 0] + c * qdot[:, 1], qdot[:, 2]], axis=1)
        return q.copy(), v

    def _f(self, t: float, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        q, qdot = x[: self.n], x[self.n :]
        delta = self.disturbances(t)
        if self.environment is not None:
            delta = delta + environment_delta(self.environment, self.coeffs[0], t, q, qdot)
        flow = None if self.current.zero else self.current(q[:, :2], qdot[:, :2], t)
        return np.concatenate([qdot, fleet_rhs(self.coeffs, q, qdot, tau, delta, flow)])

    def advance(self, tau: np.ndarray, duration: float) -> None:
        if self.input_limits is not None:
            tau = np.clip(tau, -self.input_limits, self.input_limits)
        if self.input_gains is not None:
            tau = tau * self.input_gains
        if self.integrator == "rk4":
            steps = whole_steps(duration, self.step)
            h = self.step
            x, t = self._x, self._time
            for _ in range(steps):
                k1 = self._f(t, x, tau)
                k2 = self._f(t + 0.5 * h, x + 0.5 * h * k1, tau)
                k3 = self._f(t + 0.5 * h, x + 0.5 * h * k2, tau)
                k4 = self._f(t + h, x + h * k3, tau)
                x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
                t = self._time + (_ + 1) * h
            self._x, self._time = x, t
        else:
            shape = self._x.shape
            from scipy.integrate import solve_ivp  # only the adaptive integrator needs scipy

            sol = solve_ivp(
                lambda t, y: self._f(t, y.reshape(shape), tau).ravel(),
                (self._time, self._time + duration),
                self._x.ravel(),
                method="DOP853",
                rtol=self.rtol,
                atol=self.atol,
            )
            if not sol.success:
                raise PlantDiverged(f"scipy DOP853 failed at t = {sol.t[-1]:.3f} s: {sol.message}")
            self._x, self._time = sol.y[:, -1].reshape(shape), self._time + duration
        if not np.all(np.isfinite(self._x)):
            raise PlantDiverged(f"non-finite state at t = {self._time:.3f} s")
