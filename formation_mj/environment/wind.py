"""Wind: a mean speed and direction with NORSOK gusts, and its loads by Blendermann's coefficients.

**Gusts.** The longitudinal gust is a seeded sum of sinusoids drawn from the NORSOK
(N-003, 2007; Andersen and Lovseth 2006) spectrum about the 1-hour mean speed U0 at 10 m:
``S(f) = 320 (U0/10)^2 (z/10)^0.45 / (1 + f~^n)^(5/(3n))``, ``f~ = 172 f (z/10)^(2/3)
(U0/10)^(-3/4)``, ``n = 0.468`` (S in (m/s)^2/Hz, f in Hz), over 1/3600 to 0.5 Hz in
log-spaced bins, one component at a random frequency inside each (seeded:
``default_rng([seed, 24])``). The gust field is frozen turbulence carried with the mean
wind: ``U(p, t) = U0 + u(t - d.p / U0)``, so vessels downwind feel a gust later.

**Loads** (Blendermann 1994, as in Fossen 2021, 10.1.2), in Fossen's body frame (y to
starboard) from the wind relative to the hull, ``q = rho_a V_rw^2 / 2`` with ``rho_a =
1.224 kg/m^3``, the angle of attack ``gamma = -atan2(v_rw, u_rw)`` (0: wind from ahead,
positive: from port):
``X = -q A_F CD_l cos(gamma) / den``, ``Y = q A_L CD_t sin(gamma) / den``,
``N = q A_L L (s_L / L - 0.18 (|gamma| - pi/2)) CY`` with ``den = 1 - delta/2 (1 - CD_l
A_F / (CD_t A_L)) sin^2(2 gamma)`` and ``CD_l`` the head-wind coefficient for |gamma| <=
pi/2, the stern one beyond. (The moment's bracket uses |gamma| so that it is odd in
gamma, as a port-starboard symmetric hull's must be.) The testbed's body y points to port:
the sway force and yaw moment change sign (``dynamics.ned``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from formation_mj.environment.waves import direction_toward
from formation_mj.errors import ParameterError

__all__ = ["Wind", "WindGusts", "HullWindModel", "norsok_spectrum", "blendermann_loads", "AIR_DENSITY", "GUSTS",
           "BLENDERMANN_TYPES", "fully_developed_wind_speed"]

AIR_DENSITY = 1.224  # kg/m^3, as Fossen's Blendermann implementation takes it
SEED_TAG = 24
GUSTS = ("norsok", "none")
NORSOK_BAND_HZ = (1.0 / 3600.0, 0.5)

# Blendermann's (1994) coefficients per ship type, as tabulated by Fossen (2021, table 10.1):
# (CD_t, CD_l at 0 deg, CD_l at 180 deg, delta), CD_l referred to the frontal area.
BLENDERMANN_TYPES: dict[str, tuple[float, float, float, float]] = {
    "car-carrier": (0.95, 0.55, 0.60, 0.80),
    "cargo-vessel-loaded": (0.85, 0.65, 0.55, 0.40),
    "cargo-vessel-container-on-deck": (0.85, 0.55, 0.50, 0.40),
    "container-ship-loaded": (0.90, 0.55, 0.55, 0.40),
    "destroyer": (0.85, 0.60, 0.65, 0.65),
    "diving-support-vessel": (0.90, 0.60, 0.80, 0.55),
    "drilling-vessel": (1.00, 0.85, 0.925, 0.10),
    "ferry": (0.90, 0.45, 0.50, 0.80),
    "fishing-vessel": (0.95, 0.70, 0.70, 0.40),
    "lng-tanker": (0.70, 0.60, 0.65, 0.50),
    "offshore-supply-vessel": (0.90, 0.55, 0.80, 0.55),
    "passenger-liner": (0.90, 0.40, 0.40, 0.80),
    "research-vessel": (0.85, 0.55, 0.65, 0.60),
    "speed-boat": (0.90, 0.55, 0.60, 0.60),
    "tanker-loaded": (0.70, 0.90, 0.55, 0.40),
    "tanker-in-ballast": (0.70, 0.75, 0.55, 0.40),
    "tender": (0.85, 0.55, 0.55, 0.65),
}


def norsok_spectrum(f, mean_speed: float, height: float = 10.0) -> np.ndarray:
    """NORSOK's gust spectrum (m/s)^2/Hz at frequencies ``f`` (Hz) for a 1-hour mean speed
    ``mean_speed`` (m/s) at 10 m, at ``height`` (m)."""
    f = np.asarray(f, dtype=float)
    if mean_speed <= 0:
        return np.zeros_like(f)
    n = 0.468
    scaled = 172.0 * f * (height / 10.0) ** (2.0 / 3.0) * (mean_speed / 10.0) ** -0.75
    return 320.0 * (mean_speed / 10.0) ** 2 * (height / 10.0) ** 0.45 / (1.0 + scaled**n) ** (5.0 / (3.0 * n))


def fully_developed_wind_speed(hs: float) -> float:
    """Mean wind speed at 10 m (m/s) that raises a fully developed sea of significant height
    ``hs`` (m): Pierson and Moskowitz's (1964) ``Hs = 0.21 U_19.5^2 / g``, carried to 10 m by
    the 1/7 power law of a neutral wind profile."""
    from formation_mj.environment.spectra import GRAVITY

    return math.sqrt(GRAVITY * max(hs, 0.0) / 0.21) * (10.0 / 19.5) ** (1.0 / 7.0)


@dataclasses.dataclass(frozen=True)
class Wind:
    """The wind of a scene, at full scale.

    Attributes:
        speed: U0, the 1-hour mean speed at 10 m, m/s (full scale).
        from_direction: where it blows from, rad clockwise from north.
        gusts: "norsok" or "none".
        components: the gust's sinusoids.
        froude_scale: lambda: the hulls are models at 1:lambda (speeds / sqrt(lambda),
            gust frequencies * sqrt(lambda)).
    """

    speed: float
    from_direction: float = 0.0
    gusts: str = "norsok"
    components: int = 50
    froude_scale: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed) and 0.0 <= self.speed <= 100.0):
            raise ParameterError(f"must be in [0, 100] m/s, got {self.speed!r}", field="speed")
        if not math.isfinite(self.from_direction):
            raise ParameterError("must be finite", field="from_direction")
        if self.gusts not in GUSTS:
            raise ParameterError(f"must be one of {', '.join(GUSTS)}, got {self.gusts!r}", field="gusts")
        if not (isinstance(self.components, int) and 1 <= self.components <= 10_000):
            raise ParameterError(f"must be an integer in [1, 10000], got {self.components!r}", field="components")
        if not (math.isfinite(self.froude_scale) and self.froude_scale > 0):
            raise ParameterError(f"must be positive, got {self.froude_scale!r}", field="froude_scale")

    @property
    def model_speed(self) -> float:
        """The mean speed at the hulls' scale, m/s."""
        return self.speed / math.sqrt(self.froude_scale)


@dataclasses.dataclass(frozen=True)
class WindGusts:
    """The drawn gust components at the hulls' scale: ``u(t) = sum a_i cos(w_i t + phi_i)``."""

    amplitude: np.ndarray  # m/s
    frequency: np.ndarray  # rad/s
    phase: np.ndarray  # rad
    mean_speed: float  # m/s
    direction: float  # rad, toward, world frame

    @classmethod
    def draw(cls, wind: Wind, seed: int) -> "WindGusts":
        toward = direction_toward(wind.from_direction)
        if wind.gusts == "none" or wind.speed == 0:
            empty = np.zeros(0)
            return cls(empty, empty, empty, wind.model_speed, toward)
        rng = np.random.default_rng([int(seed), SEED_TAG])
        edges = np.geomspace(*NORSOK_BAND_HZ, wind.components + 1)
        f = edges[:-1] + rng.uniform(0.0, 1.0, wind.components) * np.diff(edges)
        amplitude = np.sqrt(2.0 * norsok_spectrum(f, wind.speed) * np.diff(edges))
        root = math.sqrt(wind.froude_scale)
        return cls(amplitude / root, 2.0 * math.pi * f * root, rng.uniform(0.0, 2.0 * math.pi, wind.components),
                   wind.model_speed, toward)

    def speed(self, t: float, xy: np.ndarray) -> np.ndarray:
        """Wind speed (m/s) at world positions ``xy`` (M, 2) and time t, shape (M,)."""
        xy = np.asarray(xy, dtype=float)
        if not len(self.amplitude):
            return np.full(len(xy), self.mean_speed)
        along = xy[:, 0] * math.cos(self.direction) + xy[:, 1] * math.sin(self.direction)
        delay = along / self.mean_speed
        return self.mean_speed + np.cos(np.multiply.outer(t - delay, self.frequency) + self.phase) @ self.amplitude


@dataclasses.dataclass(frozen=True)
class HullWindModel:
    """Blendermann's (1994) description of a hull above water.

    Attributes:
        frontal_area, lateral_area: A_F and A_L, the projected areas above water, m^2.
        length: L_oa, m.
        lateral_centroid: s_L, the centroid of A_L ahead of midships, m.
        cd_transverse: CD_t.
        cd_longitudinal_head, cd_longitudinal_stern: CD_l (referred to A_F) for wind from
            ahead and from astern.
        cross_force: delta, the cross-force parameter.
    """

    frontal_area: float
    lateral_area: float
    length: float
    lateral_centroid: float = 0.0
    cd_transverse: float = 0.9
    cd_longitudinal_head: float = 0.55
    cd_longitudinal_stern: float = 0.6
    cross_force: float = 0.6

    def __post_init__(self) -> None:
        for name in ("frontal_area", "lateral_area", "length", "cd_transverse", "cd_longitudinal_head",
                     "cd_longitudinal_stern"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ParameterError(f"must be positive, got {getattr(self, name)!r}", field=name)
        if not (math.isfinite(self.cross_force) and 0.0 <= self.cross_force <= 1.0):
            raise ParameterError(f"must be in [0, 1], got {self.cross_force!r}", field="cross_force")
        if not (math.isfinite(self.lateral_centroid) and abs(self.lateral_centroid) <= self.length / 2):
            raise ParameterError(f"must be within half the length, got {self.lateral_centroid!r}",
                                 field="lateral_centroid")


def blendermann_loads(hulls: tuple[HullWindModel, ...], u_rw: np.ndarray, v_rw: np.ndarray) -> np.ndarray:
    """(M, 3) wind force and moment in the testbed's body frame (surge N, sway N to port,
    yaw N m counter-clockwise) from the hull's velocity relative to the air (``u_rw``, and
    ``v_rw`` to port, m/s)."""
    column = lambda name: np.array([getattr(h, name) for h in hulls], dtype=float)  # noqa: E731
    gamma = np.arctan2(v_rw, u_rw)  # Fossen's -atan2(v_starboard, u): the same angle
    q = 0.5 * AIR_DENSITY * (u_rw**2 + v_rw**2)
    a_f, a_l, length = column("frontal_area"), column("lateral_area"), column("length")
    cd_t = column("cd_transverse")
    cd_l = np.where(np.abs(gamma) <= 0.5 * np.pi, column("cd_longitudinal_head"), column("cd_longitudinal_stern"))
    den = 1.0 - 0.5 * column("cross_force") * (1.0 - cd_l * a_f / (cd_t * a_l)) * np.sin(2.0 * gamma) ** 2
    cx = -cd_l * np.cos(gamma) / den
    cy = cd_t * np.sin(gamma) / den
    cn = (column("lateral_centroid") / length - 0.18 * (np.abs(gamma) - 0.5 * np.pi)) * cy
    return np.stack([q * cx * a_f, -q * cy * a_l, -q * cn * a_l * length], axis=1)
