"""Decentralised follower controller (Section III): (14), (18), (19), (21), (22), (23).

One ``FollowerController`` per follower. Its inputs are the follower's own heading and
body velocity, the relative positions of its neighbours and their broadcasts: it has no
way to read its global position. The error coordinates are computed directly from (14)
for a general diagonal Lambda (``J Lambda != Lambda J`` when lambda1 != lambda2), with
``g = J(theta) Lambda_xy (p_dot - p_bar_dot)`` taking the place of the paper's
``lambda1 [...]`` and ``lambda2 [...]`` brackets in (18) and (21). (21) is used with the
derivatives ``vx_bar_dot``, ``vy_bar_dot`` (its typo, docs/math-notes.md).

Yaw laws (``Gains.yaw_law``; docs/yaw-law.md):

``"literal"``: (23) as printed, ``u2 = -k3 z3 - k2 z2 Psi / z3``. It divides by z3 and
raises ``ControllerSingularity`` instead of producing inf/NaN when z3 == 0.

``"bounded"``: the first version's regularisation of (23),

    u2 = -k3 z3 - k2 z2 * Psi z3 / (z3^2 + epsilon^2 + (Psi / M)^2 + k2 |Psi z2| / G)

with ``epsilon = Gains.epsilon`` (rad/s), ``M = Gains.psi_ratio_bound`` (m/(rad s)) and
``G = Gains.yaw_gain_bound`` (1/s); 0 switches a term off (all three 0: the literal law).
Every bounded form of the division stalls on ``{z3 = 0, Psi = 0, z2 != 0}``.

``"backstepping"`` (the default): Psi is affine in z3, ``Psi = Psi0 + b z3`` with
``b = (1 - eta) vx`` (f_y^C = -eta vx omega, Assumption 1), so z3 is a virtual input of
the z2 equation of (20). Its target

    alpha = -A tanh(b (Psi0 + c z2) / ((b^2 + beta^2) A))

(``c = Gains.sway_gain`` 1/s, ``beta = Gains.slope_scale`` m/(rad s), ``A =
Gains.target_bound`` rad/s) gives ``Psi0 + b alpha = -c z2`` where ``|b| >> beta`` and the
bound is not reached. The target passes through a first-order filter (dynamic surface
control): ``alpha_f' = (alpha - alpha_f) / T`` (``T = Gains.target_filter`` s, alpha_f(0)
= alpha(0)), and with ``z3~ = z3 - alpha_f``

    u2 = alpha_f' - k3 z3~ - k2 b z2,

so that along (20) without disturbances ``V = (z1^2 + z2^2 + z3~^2 / k2) / 2`` has

    V' = -k1 z1^2 - (k3 / k2) z3~^2 + z2 (Psi0 + b alpha_f)

exactly. Every term is a smooth bounded function of the state: no division can reach zero
(``b^2 + beta^2 >= beta^2``), and ``|alpha_f| <= A``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from formation_mj.control.broadcast import Broadcast, make_broadcast
from formation_mj.control.interface import FollowerLaw, FollowerSetup, Observation
from formation_mj.control.reference import Reference, ReferenceGenerator, ReferenceOptions
from formation_mj.control.topology import Link
from formation_mj.dynamics.vessel import ParameterError, VesselModel, body_acceleration
from formation_mj.errors import ControllerSingularity

__all__ = ["Gains", "ControlOutput", "ControllerSingularity", "FollowerController", "PaperLaw", "error_terms",
           "yaw_target", "YAW_LAWS"]

YAW_LAWS = ("literal", "bounded", "backstepping")
_REGULARISERS = ("epsilon", "psi_ratio_bound", "yaw_gain_bound")


def singularity_message(cross: float) -> str:
    """What a ControllerSingularity says, given Psi * z2."""
    return (f"literal law (23) divides by z3 = 0 with Psi*z2 = {cross:.3g} "
            "(use yaw_law = 'backstepping', or 'bounded' with epsilon, psi_ratio_bound or yaw_gain_bound > 0)")


@dataclasses.dataclass(frozen=True)
class Gains:
    """Gains of (14), (22) and the yaw law (Section IV: lambda = 2, k1 = 3, k2 = k3 = 1)."""

    lambda1: float = 2.0  # 1/s
    lambda2: float = 2.0  # 1/s
    lambda3: float = 2.0  # 1/s
    k1: float = 3.0  # 1/s
    k2: float = 1.0  # rad^2/m^2 (V = (z1^2 + z2^2 + z3^2/k2)/2 has units m^2/s^2)
    k3: float = 1.0  # 1/s
    yaw_law: str = "backstepping"  # one of YAW_LAWS
    # "bounded": regularisers of 1/z3 (module docstring); 0 switches one off
    epsilon: float = 0.0  # rad/s
    psi_ratio_bound: float = 0.5  # M, m/(rad s)
    yaw_gain_bound: float = 50.0  # G, 1/s
    # "backstepping": target of z3 (module docstring)
    sway_gain: float = 1.0  # c, rate at which the target drives z2 to zero, 1/s
    slope_scale: float = 0.05  # beta, regularises 1/b, m/(rad s)
    target_bound: float = 1.0  # A, bound on the target of z3, rad/s
    target_filter: float = 0.3  # T, time constant of the target's filter, s

    def __post_init__(self) -> None:
        if self.yaw_law not in YAW_LAWS:
            raise ParameterError(f"must be one of {', '.join(map(repr, YAW_LAWS))}, got {self.yaw_law!r}", field="yaw_law")
        for field in dataclasses.fields(self):
            if field.name == "yaw_law":
                continue
            value = getattr(self, field.name)
            if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ParameterError(f"must be a finite number, got {value!r}", field=field.name)
            if field.name in _REGULARISERS:
                if value < 0:
                    raise ParameterError(f"must be >= 0, got {value!r}", field=field.name)
            elif value <= 0:
                raise ParameterError(f"must be positive, got {value!r}", field=field.name)

    @property
    def law_parameters(self) -> dict[str, float]:
        """The parameters of the chosen yaw law beyond k2 and k3 (for summaries)."""
        names = {"literal": (), "bounded": _REGULARISERS,
                 "backstepping": ("sway_gain", "slope_scale", "target_bound", "target_filter")}[self.yaw_law]
        return {name: getattr(self, name) for name in names}

    @property
    def satisfies_theorem_1(self) -> bool:
        """Theorem 1's gain condition k1 >= k3 / k2."""
        return self.k1 >= self.k3 / self.k2


@dataclasses.dataclass(frozen=True)
class ControlOutput:
    """What one follower computed at one control instant.

    Attributes:
        tau: scaled inputs (tau1 m/s^2, tau2 rad/s^2), shape (2,).
        z: formation error (z1, z2 m/s; z3 rad/s), shape (3,).
        psi: Psi of (21), m/s^2.
        u: (u1 m/s^2, u2 rad/s^2) of (22)-(23), shape (2,).
        error: q_i - q_bar_i (m, m, rad), shape (3,).
        reference: the reference used.
        broadcast: the follower's own message for this instant.
        target: the filtered target alpha_f of z3 that u2 used, rad/s ("backstepping";
            0 for the other laws).
    """

    tau: np.ndarray
    z: np.ndarray
    psi: float
    u: np.ndarray
    error: np.ndarray
    reference: Reference
    broadcast: Broadcast
    target: float = 0.0


def error_terms(
    model: VesselModel, gains: Gains, heading: float, v: np.ndarray, ref: Reference
) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
    """z (14), Psi (21) and the feedback-transformation offsets of (18)-(19).

    Returns:
        ``(z (3,), psi, f (3,), drift (2,))`` where ``tau = u + drift`` is (18)-(19):
        ``drift = (omega vy + c A + s B - g1 - f_x, omega_bar_dot - lambda3 (omega - omega_bar) - f_omega)``.
    """
    vx, vy, w = v
    cos_t, sin_t = math.cos(heading), math.sin(heading)
    p_dot = np.array([cos_t * vx - sin_t * vy, sin_t * vx + cos_t * vy])
    dv = p_dot - ref.world_velocity
    lam = np.array([gains.lambda1, gains.lambda2])
    rt = np.array([[cos_t, sin_t], [-sin_t, cos_t]])  # J(theta), world -> body
    e_theta = heading - ref.heading
    z_xy = rt @ (dv + lam * ref.position_error)
    z3 = w - ref.omega + gains.lambda3 * e_theta
    g = rt @ (lam * dv)
    c, s = math.cos(e_theta), math.sin(e_theta)
    (vxb, vyb), wb = ref.velocity, ref.omega
    a = ref.velocity_rate[0] - wb * vyb
    b = ref.velocity_rate[1] + wb * vxb
    f = body_acceleration(model, v)
    psi = w * vx + s * a - c * b + g[1] + f[1]
    drift = np.array(
        [w * vy + c * a + s * b - g[0] - f[0], ref.omega_rate - gains.lambda3 * (w - wb) - f[2]]
    )
    return np.array([z_xy[0], z_xy[1], z3]), psi, f, drift


class FollowerController:
    """The controller on board one follower."""

    def __init__(
        self,
        model: VesselModel,
        links: tuple[Link, ...],
        gains: Gains,
        reference_options: ReferenceOptions,
        period: float,
    ):
        self.model = model
        self.gains = gains
        self.period = period  # control period, s
        self.reference = ReferenceGenerator(model, links, reference_options)
        self._target: float | None = None  # alpha_f of the "backstepping" law, rad/s

    def step(
        self,
        heading: float,
        v: np.ndarray,
        relative_positions: np.ndarray,
        messages: Sequence[Broadcast],
        offsets: np.ndarray | None = None,
    ) -> ControlOutput:
        """Compute the held input for the next control period.

        Args:
            heading: own theta_i, rad.
            v: own body velocity (vx, vy, omega), shape (3,).
            relative_positions: p_j - p_i per link, m, shape (n_links, 2).
            messages: neighbours' broadcasts in link order.
            offsets: time-varying d_ij(t) and derivatives (``ReferenceGenerator.update``).

        Raises:
            ControllerSingularity: literal law with z3 == 0 and Psi*z2 != 0.
        """
        ref = self.reference.update(heading, relative_positions, messages, offsets)
        z, psi, _, drift = error_terms(self.model, self.gains, heading, v, ref)
        target = 0.0
        if self.gains.yaw_law == "backstepping":
            alpha, slope = yaw_target(self.model, self.gains, v[0], z, psi)
            if self._target is None:
                self._target = alpha  # alpha_f(0) = alpha(0): no derivative kick at the start
            target = self._target
            target_rate = (alpha - target) / self.gains.target_filter
            u2 = target_rate - self.gains.k3 * (z[2] - target) - self.gains.k2 * slope * z[1]
            self._target = target + self.period * target_rate
        else:
            u2 = self.yaw_feedback(z, psi)
        u = np.array([-self.gains.k1 * z[0], u2])
        tau = u + drift
        self.reference.advance(self.period)
        error = np.array([ref.position_error[0], ref.position_error[1], heading - ref.heading])
        return ControlOutput(tau, z, psi, u, error, ref, make_broadcast(self.model, heading, v, tau), target)

    def yaw_feedback(self, z: np.ndarray, psi: float) -> float:
        """u2 of the "literal" or "bounded" law (module docstring), rad/s^2."""
        g = self.gains
        cross = psi * z[1]
        den = z[2] ** 2
        if g.yaw_law == "bounded":
            den += g.epsilon**2
            if g.psi_ratio_bound:
                den += (psi / g.psi_ratio_bound) ** 2
            if g.yaw_gain_bound:
                den += g.k2 * abs(cross) / g.yaw_gain_bound
        if den == 0.0:
            if cross == 0.0:
                return 0.0
            raise ControllerSingularity(singularity_message(cross))
        return -g.k3 * z[2] - g.k2 * cross * z[2] / den


def yaw_target(model: VesselModel, gains: Gains, vx: float, z: np.ndarray, psi: float) -> tuple[float, float]:
    """``(alpha, b)`` of the "backstepping" law: the unfiltered target of z3 (rad/s) and
    ``b = dPsi/dz3 = (1 - eta) vx`` (m/(rad s)); module docstring."""
    b = (1.0 - model.eta) * vx
    psi0 = psi - b * z[2]
    bound = gains.target_bound
    x = b * (psi0 + gains.sway_gain * z[1]) / ((b * b + gains.slope_scale * gains.slope_scale) * bound)
    return -bound * math.tanh(x), b


class PaperLaw(FollowerLaw):
    """The paper's controller (every yaw law) as a ``FollowerLaw``: the reference generator
    of Section II-D and the follower controller above, with gains ``gains``.

    Extras recorded per instant: ``z`` (14), ``errors`` (q_i - q_bar_i, m, m, rad), ``psi``
    (21), ``low_speed`` (whether the reference's low-speed treatment was active) and
    ``sway_residual`` (the residual of (12), m/s^2: the reference's infeasibility).
    """

    EXTRAS = {"z": (3,), "errors": (3,), "psi": (), "low_speed": (), "sway_residual": ()}
    EXTRA_TYPES = {"low_speed": bool}

    def __init__(self, setup: FollowerSetup, gains: Gains = Gains()):
        super().__init__(setup)
        if not isinstance(gains, Gains):
            raise ParameterError(f"must be a Gains, got {type(gains).__name__}", field="gains")
        if gains.yaw_law == "backstepping" and gains.target_filter < setup.period:
            raise ParameterError(f"must be at least the control period ({setup.period} s), got {gains.target_filter}",
                                 field="target_filter")
        self.gains = gains
        self.controller = FollowerController(setup.model, setup.links, gains, setup.reference, setup.period)
        self.last: ControlOutput | None = None

    def step(self, observation: Observation) -> np.ndarray:
        self.last = self.controller.step(observation.heading, observation.velocity,
                                         observation.relative_positions, observation.messages,
                                         self.offsets(observation))
        return self.last.tau

    def broadcast(self, observation: Observation, tau: np.ndarray) -> Broadcast:
        return self.last.broadcast if self.last is not None else super().broadcast(observation, tau)

    def extras(self) -> dict:
        o = self.last
        if o is None:
            return {}
        return {"z": o.z, "errors": o.error, "psi": o.psi, "low_speed": o.reference.low_speed_active,
                "sway_residual": o.reference.sway_residual}

    def parameters(self) -> dict:
        return paper_parameters(self.gains)


def paper_parameters(gains: Gains) -> dict:
    """The paper law's parameters as a summary lists them: the gains of (14) and (22) and
    the yaw law with its own parameters."""
    g = gains
    return {"lambda1": g.lambda1, "lambda2": g.lambda2, "lambda3": g.lambda3, "k1": g.k1, "k2": g.k2, "k3": g.k3,
            "yaw_law": g.yaw_law, **g.law_parameters}
