"""Planar wave loads on a slender hull: first order by strip theory, drift by reflection.

**First order** (wave frequency). Each strip ``dx`` of a slender hull at body position x
feels the undisturbed wave's horizontal fluid acceleration ``a_w`` and velocity ``v_w``
(Froude-Krylov plus diffraction in the long-wave limit of each section: Newman, *Marine
Hydrodynamics*, 1977, 7.8; Faltinsen, *Sea Loads on Ships and Offshore Structures*, 1990,
ch. 5) ``dF = (mu a_w + d v_w) dx`` per axis, with ``mu`` the displaced plus added mass
per length and ``d`` the linear damping per length: the damping of the maneuvering model
then acts on the hull's velocity relative to the water, and a hull at rest among long waves
moves with the water (a cork). The hull is taken uniform along its waterline length L:
``mu_x = (m - X_udot) / L``, ``mu_y = (m - Y_vdot) / L``, ``d_x = -X_u / L``, ``d_y = -Y_v / L``
(the craft's own coefficients, so the loads agree with its maneuvering model), and the
kinematics are averaged over the draft T (``(1 - exp(-k T)) / (k T)`` for deep water). The
strip integrals over ``[-L/2, L/2]`` are closed forms (``sinc``), so a component costs O(1)
per hull: surge and sway take ``int exp(-i kappa x) dx = L sinc(kappa L / 2)``, yaw the sway
force's ``int x exp(-i kappa x) dx``, with ``kappa = k cos(chi)`` and ``chi`` the wave's
direction relative to the bow.

**Second order** (drift). A regular wave of amplitude a pushes a wall-sided hull with the
part of its momentum flux the hull reflects: ``1/2 rho g a^2 R^2`` per length of waterline
facing it, times the squared cosine of the incidence (Maruo 1960; Longuet-Higgins 1977;
Faltinsen 1990, 5.2's short-wave limit R = 1), with R the reflection coefficient of a fixed
vertical barrier of the hull's draft in deep water (Ursell 1947:
``R = pi I1(kT) / sqrt(pi^2 I1(kT)^2 + K1(kT)^2)``, 0 for long waves, 1 for short ones).
On a rectangular waterline L x B: ``X = 1/2 rho g a^2 R^2 B cos(chi)|cos(chi)|``,
``Y = 1/2 rho g a^2 R^2 L sin(chi)|sin(chi)|``, no yaw moment. In an irregular sea the
slowly varying drift is Newman's (1974) approximation ``|sum a_i sqrt(c_i) exp(i theta_i)|^2``
(difference frequencies only; components pushing the other way subtract), whose mean is
the sum of the components' mean drifts.

Neglected: heave, roll and pitch and their coupling, the hull's forward speed in the
wave loads (encounter frequency enters only through the hull's moving position),
radiation memory effects, the sum-frequency part of second-order loads, and the mean
drift yaw moment. These matter when the waves are as short as the hull's beam or the
hull's motion at wave frequency is large enough to change its draft.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.special import i1e, k1e

from formation_mj.environment.spectra import GRAVITY
from formation_mj.environment.waves import WaveComponents
from formation_mj.errors import ParameterError

__all__ = ["HullWaveModel", "barrier_reflection", "WaveLoads"]


def barrier_reflection(kd) -> np.ndarray:
    """Ursell's (1947) reflection coefficient of a fixed vertical barrier reaching depth d
    in deep water, over ``kd`` (wavenumber times depth): ``pi I1 / sqrt(pi^2 I1^2 + K1^2)``."""
    x = np.maximum(np.asarray(kd, dtype=float), 1e-12)
    ratio = k1e(x) / i1e(x) * np.exp(-2.0 * x) / np.pi  # K1 / (pi I1), without overflow
    return 1.0 / np.sqrt(1.0 + ratio**2)


@dataclasses.dataclass(frozen=True)
class HullWaveModel:
    """What the wave loads need of one hull.

    Attributes:
        length, beam, draft: waterline length and beam, mean draft, m.
        surge_mass, sway_mass: m - X_udot and m - Y_vdot, kg.
        surge_damping, sway_damping: -X_u and -Y_v, kg/s (the linear damping).
        density: water density, kg/m^3.
    """

    length: float
    beam: float
    draft: float
    surge_mass: float
    sway_mass: float
    surge_damping: float = 0.0
    sway_damping: float = 0.0
    density: float = 1025.0

    def __post_init__(self) -> None:
        for name in ("length", "beam", "draft", "surge_mass", "sway_mass", "density"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ParameterError(f"must be positive, got {getattr(self, name)!r}", field=name)
        for name in ("surge_damping", "sway_damping"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ParameterError(f"must be >= 0, got {getattr(self, name)!r}", field=name)


def _sinc(s: np.ndarray) -> np.ndarray:
    return np.sinc(s / np.pi)


def _sinc_derivative(s: np.ndarray) -> np.ndarray:
    """d/ds (sin s / s), with its series near 0."""
    small = np.abs(s) < 1e-4
    safe = np.where(small, 1.0, s)
    return np.where(small, -s / 3.0, (safe * np.cos(safe) - np.sin(safe)) / safe**2)


class WaveLoads:
    """The wave loads of one sea on a fleet's hulls (one ``HullWaveModel`` per vessel)."""

    def __init__(self, components: WaveComponents, hulls: tuple[HullWaveModel, ...]):
        self.components = components
        k = components.wavenumber
        column = lambda name: np.array([getattr(h, name) for h in hulls], dtype=float)[:, None]  # noqa: E731
        self.length, self.beam = column("length"), column("beam")
        self.surge_mass, self.sway_mass = column("surge_mass"), column("sway_mass")
        self.surge_damping, self.sway_damping = column("surge_damping"), column("sway_damping")
        kt = k * column("draft")  # (M, N)
        self.depth_mean = -np.expm1(-kt) / kt  # (1 - exp(-kT)) / (kT)
        half_rho_g = 0.5 * column("density") * GRAVITY
        self._drift = half_rho_g * barrier_reflection(kt) ** 2 * components.amplitude**2  # a^2 rho g R^2 / 2 (M, N)
        self.root_amplitude = np.sqrt(self._drift)  # a sqrt(c)

    def _relative(self, theta_heading: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        chi = self.components.direction - theta_heading[:, None]
        return np.cos(chi), np.sin(chi)

    def first_order(self, t: float, q: np.ndarray) -> np.ndarray:
        """(M, 3) body-frame surge force N, sway force N (to port), yaw moment N m at poses q (M, 3)."""
        return self.first_order_and_drift(t, q)[0]

    def drift(self, t: float, q: np.ndarray) -> np.ndarray:
        """(M, 3) the slowly varying drift force (Newman's approximation) at poses q, N."""
        return self.first_order_and_drift(t, q)[1]

    def first_order_and_drift(self, t: float, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Both loads at poses q (M, 3) from one evaluation of the components' phases and headings."""
        c = self.components
        theta = c.phases(t, q[:, :2])
        cos_chi, sin_chi = self._relative(q[:, 2])
        cos_t, sin_t = np.cos(theta), np.sin(theta)
        half = 0.5 * c.wavenumber * cos_chi * self.length  # kappa L / 2
        speed = c.frequency * c.amplitude * self.depth_mean  # velocity amplitude, m/s (M, N)
        i0 = self.length * _sinc(half)
        j1 = 0.5 * self.length**2 * _sinc_derivative(half)
        w = c.frequency
        surge = cos_chi * i0 * speed * (self.surge_damping / self.length * cos_t - self.surge_mass / self.length * w * sin_t)
        sway_unit = sin_chi * speed
        sway = sway_unit * i0 * (self.sway_damping / self.length * cos_t - self.sway_mass / self.length * w * sin_t)
        yaw = sway_unit * j1 * (-self.sway_mass / self.length * w * cos_t - self.sway_damping / self.length * sin_t)
        first = np.stack([surge.sum(axis=1), sway.sum(axis=1), yaw.sum(axis=1)], axis=1)
        drift = np.zeros((len(q), 3))
        for axis, projection, size in ((0, cos_chi, self.beam), (1, sin_chi, self.length)):
            weight = self.root_amplitude * np.abs(projection) * np.sqrt(size)  # a sqrt(c) per component
            ahead, astern = np.where(projection > 0, weight, 0.0), np.where(projection < 0, weight, 0.0)
            drift[:, axis] = ((ahead * cos_t).sum(axis=1) ** 2 + (ahead * sin_t).sum(axis=1) ** 2
                              - (astern * cos_t).sum(axis=1) ** 2 - (astern * sin_t).sum(axis=1) ** 2)
        return first, drift

    def mean_drift(self, theta_heading: np.ndarray) -> np.ndarray:
        """(M, 3) the mean drift force of the whole sea at headings ``theta_heading`` (M,), N."""
        cos_chi, sin_chi = self._relative(np.asarray(theta_heading, dtype=float))
        surge = (self._drift * self.beam * cos_chi * np.abs(cos_chi)).sum(axis=1)
        sway = (self._drift * self.length * sin_chi * np.abs(sin_chi)).sum(axis=1)
        return np.stack([surge, sway, np.zeros_like(surge)], axis=1)
