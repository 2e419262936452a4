"""Planar underactuated surface-vessel model (1a)-(1b) as pure derivative functions.

State of one vessel: ``q = (x, y, theta)`` in the world frame (m, m, rad) and
``v = (vx, vy, omega)`` in the body frame (m/s, m/s, rad/s). Inputs ``tau = (tau1, tau2)``
are the paper's *scaled* inputs (m/s^2, rad/s^2): a physical surge force is
``m11 * tau1`` (N) and a yaw moment ``m33 * tau2`` (N m).

Both of the paper's damping models are power laws ``d_k |v_k|^alpha_k sign(v_k)``;
linear damping is the special case ``alpha = 1`` (and exactly equal to it in floating
point, since ``|v|**1.0 == |v|``). One coefficient function serves a single vessel and
a whole fleet (leading array dimensions broadcast).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from formation_mj.errors import ParameterError

__all__ = [
    "nominal_motion_rows",
    "Inertia",
    "LinearDamping",
    "PowerDamping",
    "VesselModel",
    "ParameterError",
    "body_acceleration",
    "body_acceleration_jacobian",
    "coefficients",
    "derivative",
    "kinematics",
    "nominal_motion",
    "rotation",
]


MIN_INERTIA, MAX_INERTIA = 1e-6, 1e9  # kg or kg m^2: below, MuJoCo refuses the body; above, no vessel


def _require(name: str, value: float, *, positive: bool) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise ParameterError(f"must be a number, got {value!r}", field=name)
    if not math.isfinite(value):
        raise ParameterError(f"must be finite, got {value!r}", field=name)
    if positive and value <= 0:
        raise ParameterError(f"must be positive, got {value!r}", field=name)
    if not positive and value < 0:
        raise ParameterError(f"must be non-negative, got {value!r}", field=name)


@dataclasses.dataclass(frozen=True)
class Inertia:
    """Diagonal rigid-body plus added-mass inertia of one vessel."""

    m11: float  # surge inertia incl. added mass, kg
    m22: float  # sway inertia incl. added mass, kg
    m33: float  # yaw inertia incl. added mass, kg m^2

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            _require(field.name, getattr(self, field.name), positive=True)
            if not MIN_INERTIA <= getattr(self, field.name) <= MAX_INERTIA:
                raise ParameterError(f"must be between {MIN_INERTIA:g} and {MAX_INERTIA:g}, got "
                                     f"{getattr(self, field.name)!r}", field=field.name)

    @property
    def eta(self) -> float:
        """Assumption 1's eta = m11 / m22: d f_y^C / d vx = -eta * omega (dimensionless)."""
        return self.m11 / self.m22


@dataclasses.dataclass(frozen=True)
class LinearDamping:
    """Linear hydrodynamic damping (the paper's vessels 0 and 1)."""

    d11: float  # surge damping, kg/s
    d22: float  # sway damping, kg/s
    d33: float  # yaw damping, kg m^2/s

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            _require(field.name, getattr(self, field.name), positive=False)

    @property
    def exponents(self) -> tuple[float, float, float]:
        """Power-law exponents (alpha11, alpha22, alpha33): all one."""
        return (1.0, 1.0, 1.0)


@dataclasses.dataclass(frozen=True)
class PowerDamping:
    """Nonlinear damping ``d_k |v_k|^alpha_k sign(v_k)`` (the paper's vessel 2)."""

    d11: float  # surge damping, N / (m/s)^alpha11
    d22: float  # sway damping, N / (m/s)^alpha22
    d33: float  # yaw damping, N m / (rad/s)^alpha33
    alpha11: float  # surge exponent, >= 1 (locally Lipschitz), dimensionless
    alpha22: float  # sway exponent, >= 1
    alpha33: float  # yaw exponent, >= 1

    def __post_init__(self) -> None:
        for name in ("d11", "d22", "d33"):
            _require(name, getattr(self, name), positive=False)
        for name in ("alpha11", "alpha22", "alpha33"):
            value = getattr(self, name)
            _require(name, value, positive=True)
            if value < 1.0:
                raise ParameterError(f"must be >= 1 (the model must be locally Lipschitz), got {value!r}", field=name)

    @property
    def exponents(self) -> tuple[float, float, float]:
        return (self.alpha11, self.alpha22, self.alpha33)


Damping = LinearDamping | PowerDamping


@dataclasses.dataclass(frozen=True)
class VesselModel:
    """One vessel type: inertia and damping of model (1b) with the paper's Coriolis terms.

    Assumption 1 holds by construction and is checked here: ``f_y^C = -eta*vx*omega`` with
    ``eta = m11/m22 > 0``, and ``d f_y^D / d vy = -d22*alpha22*|vy|^(alpha22-1)/m22 <= 0``
    because ``d22 >= 0`` and ``alpha22 >= 1``.
    """

    inertia: Inertia
    damping: Damping

    def __post_init__(self) -> None:
        if not isinstance(self.inertia, Inertia):
            raise ParameterError(f"must be an Inertia, got {type(self.inertia).__name__}", field="inertia")
        if not isinstance(self.damping, (LinearDamping, PowerDamping)):
            raise ParameterError(f"must be LinearDamping or PowerDamping, got {type(self.damping).__name__}",
                                 field="damping")
        if not self.inertia.eta > 0:
            raise ParameterError("Assumption 1 violated: eta = m11/m22 must be positive")

    @property
    def eta(self) -> float:
        return self.inertia.eta

    def sway_damping(self, vy: float) -> float:
        """f_y^D(vy), the sway damping acceleration, m/s^2."""
        d, a = self.damping.d22, self.damping.exponents[1]
        return -d * abs(vy) ** a * math.copysign(1.0, vy) / self.inertia.m22 if vy else 0.0

    def sway_damping_slope(self, vy: float) -> float:
        """d f_y^D / d vy, 1/s (always <= 0: Assumption 1's condition (4))."""
        d, a = self.damping.d22, self.damping.exponents[1]
        return -d * a * abs(vy) ** (a - 1.0) / self.inertia.m22


@functools.lru_cache(maxsize=256)
def _single_coefficients(model: VesselModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    m, d, a = coefficients([model])
    for array in (m, d, a):
        array.flags.writeable = False  # shared by every caller
    return m[0], d[0], a[0]


def coefficients(models: list[VesselModel] | VesselModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stack inertias, damping coefficients and exponents into arrays.

    Returns:
        ``(m, d, alpha)``, each of shape (3,) for one model (cached, read-only) or (N, 3)
        for a list.
    """
    if isinstance(models, VesselModel):
        return _single_coefficients(models)
    m = np.array([[x.inertia.m11, x.inertia.m22, x.inertia.m33] for x in models], dtype=float)
    d = np.array([[x.damping.d11, x.damping.d22, x.damping.d33] for x in models], dtype=float)
    a = np.array([x.damping.exponents for x in models], dtype=float)
    return m, d, a


def _accel(m: np.ndarray, d: np.ndarray, alpha: np.ndarray, v: np.ndarray) -> np.ndarray:
    vx, vy, w = v[..., 0], v[..., 1], v[..., 2]
    m11, m22, m33 = m[..., 0], m[..., 1], m[..., 2]
    damp = d * np.copysign(np.abs(v) ** alpha, v) / m  # d |v|^alpha sign(v), per unit inertia
    out = np.empty(damp.shape)
    out[..., 0] = m22 / m11 * vy * w - damp[..., 0]
    out[..., 1] = -m11 / m22 * vx * w - damp[..., 1]
    out[..., 2] = (m11 - m22) / m33 * vx * vy - damp[..., 2]
    return out


def body_acceleration(model: VesselModel | tuple, v: np.ndarray) -> np.ndarray:
    """The paper's (f_x, f_y, f_omega): body-frame accelerations without inputs.

    Args:
        model: a VesselModel, or the ``(m, d, alpha)`` arrays of ``coefficients``.
        v: body velocity, shape (3,) or (N, 3) matching the coefficients.

    Returns:
        Accelerations (m/s^2, m/s^2, rad/s^2) with the shape of ``v``.
    """
    if isinstance(model, VesselModel) and len(v) == 3 and np.ndim(v) == 1:  # one vessel: plain floats
        return np.array(_accel_and_slope(_scalars(model), float(v[0]), float(v[1]), float(v[2]))[0])
    m, d, a = coefficients(model) if isinstance(model, VesselModel) else model
    return _accel(m, d, a, np.asarray(v, dtype=float))


def body_acceleration_jacobian(model: VesselModel, v: np.ndarray) -> np.ndarray:
    """d(f_x, f_y, f_omega)/d(vx, vy, omega), shape (3, 3), 1/s and mixed units."""
    c = _scalars(model)
    vx, vy, w = (float(x) for x in v)
    return np.array(_jacobian(c, vx, vy, w, _accel_and_slope(c, vx, vy, w)[1]))


_SCALARS: dict[int, tuple[VesselModel, tuple[float, ...]]] = {}  # by id: hashing a model costs more than the maths


def _scalars(model: VesselModel) -> tuple[float, ...]:
    """(m11, m22, m33, d11, d22, d33, alpha11, alpha22, alpha33) as floats."""
    entry = _SCALARS.get(id(model))
    if entry is None or entry[0] is not model:  # the model is kept in the entry, so its id is not reused
        m, d, a = coefficients(model)
        if len(_SCALARS) > 4096:
            _SCALARS.clear()
        entry = _SCALARS[id(model)] = (model, tuple(float(x) for x in (*m, *d, *a)))
    return entry[1]


def _accel_and_slope(c: tuple[float, ...], vx: float, vy: float, w: float) -> tuple[tuple, tuple]:
    """One vessel's (f_x, f_y, f_omega) and the damping slopes ``d alpha |v|^(alpha - 1)``
    of each axis, in plain floats (the ``_accel`` equations for a single vessel)."""
    m11, m22, m33, d11, d22, d33, a11, a22, a33 = c
    damp = [d * abs(x) ** a * math.copysign(1.0, x) if x else 0.0 for d, a, x in ((d11, a11, vx), (d22, a22, vy),
                                                                                      (d33, a33, w))]
    accel = (m22 / m11 * vy * w - damp[0] / m11, -m11 / m22 * vx * w - damp[1] / m22,
             (m11 - m22) / m33 * vx * vy - damp[2] / m33)
    slope = (d11 * a11 * abs(vx) ** (a11 - 1.0), d22 * a22 * abs(vy) ** (a22 - 1.0), d33 * a33 * abs(w) ** (a33 - 1.0))
    return accel, slope


def _jacobian(c: tuple[float, ...], vx: float, vy: float, w: float, slope: tuple) -> tuple:
    m11, m22, m33 = c[:3]
    k = (m11 - m22) / m33
    return ((-slope[0] / m11, m22 / m11 * w, m22 / m11 * vy),
            (-m11 / m22 * w, -slope[1] / m22, -m11 / m22 * vx),
            (k * vy, k * vx, -slope[2] / m33))


def nominal_motion(model: VesselModel, v: np.ndarray, tau: np.ndarray) -> tuple[tuple, tuple]:
    """``(v_dot, v_ddot)`` of model (1b) at body velocity ``v`` with ``tau`` held, floats:
    ``v_dot = f(v) + (tau1, 0, tau2)``, ``v_ddot = (df/dv) v_dot``."""
    c = _scalars(model)
    vx, vy, w = float(v[0]), float(v[1]), float(v[2])
    accel, slope = _accel_and_slope(c, vx, vy, w)
    vdot = (accel[0] + float(tau[0]), accel[1], accel[2] + float(tau[1]))
    rows = _jacobian(c, vx, vy, w, slope)
    return vdot, tuple(r[0] * vdot[0] + r[1] * vdot[1] + r[2] * vdot[2] for r in rows)


def nominal_motion_rows(m: np.ndarray, d: np.ndarray, alpha: np.ndarray, v: np.ndarray,
                        tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``nominal_motion`` of many vessels at once: ``(v_dot, v_ddot)``, each (B, 3), from
    the ``coefficients`` arrays (B, 3), body velocities ``v`` (B, 3) and held inputs ``tau`` (B, 2)."""
    vx, vy, w = v[:, 0], v[:, 1], v[:, 2]
    m11, m22, m33 = m[:, 0], m[:, 1], m[:, 2]
    vdot = _accel(m, d, alpha, v)
    vdot[:, 0] += tau[:, 0]
    vdot[:, 2] += tau[:, 1]
    slope = d * alpha * np.abs(v) ** (alpha - 1.0)
    k = (m11 - m22) / m33
    vddot = np.stack([
        -slope[:, 0] / m11 * vdot[:, 0] + m22 / m11 * w * vdot[:, 1] + m22 / m11 * vy * vdot[:, 2],
        -m11 / m22 * w * vdot[:, 0] - slope[:, 1] / m22 * vdot[:, 1] - m11 / m22 * vx * vdot[:, 2],
        k * vy * vdot[:, 0] + k * vx * vdot[:, 1] - slope[:, 2] / m33 * vdot[:, 2],
    ], axis=1)
    return vdot, vddot


def rotation(theta: float) -> np.ndarray:
    """R(theta), body to world, shape (2, 2); J(theta) of (15) is its transpose."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def kinematics(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(1a): q_dot = (x_dot, y_dot, theta_dot) from pose q and body velocity v."""
    c, s = math.cos(q[2]), math.sin(q[2])
    return np.array([v[0] * c - v[1] * s, v[0] * s + v[1] * c, v[2]])


def derivative(
    t: float,
    state: np.ndarray,
    tau: np.ndarray,
    model: VesselModel,
    delta: np.ndarray | None = None,
) -> np.ndarray:
    """Time derivative of one vessel's state under (1a)-(1b).

    Args:
        t: time, s (unused by the model itself; kept for the updfcn signature).
        state: ``(x, y, theta, vx, vy, omega)``, shape (6,).
        tau: scaled inputs ``(tau1, tau2)``, m/s^2 and rad/s^2.
        model: the vessel's parameters.
        delta: disturbance accelerations ``(dx, dy, domega)``; zero if None.

    Returns:
        ``d state / dt``, shape (6,).
    """
    del t
    q, v = state[:3], state[3:]
    vdot = body_acceleration(model, v)
    vdot[0] += tau[0]
    vdot[2] += tau[1]
    if delta is not None:
        vdot = vdot + delta
    return np.concatenate([kinematics(q, v), vdot])
