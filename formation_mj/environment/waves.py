"""A seeded irregular sea: wave components drawn once, the elevation and fluid motion anywhere.

The sea is a sum of N linear deep-water waves (Airy waves, dispersion ``k = omega^2 / g``)
``zeta(x, y, t) = sum_i a_i cos(omega_i t - k_i (x cos beta_i + y sin beta_i) + phi_i)``,
the same field for every vessel, so hulls a few metres apart see one coherent sea.

Discretisation (``WaveComponents.draw``): the band holding 0.1 % to 99.7 % of the spectrum's
variance is cut into N equal bins; component i takes a frequency drawn uniformly inside bin
i (the random-frequency method: incommensurate frequencies, so the record never repeats,
unlike equal spacing, which repeats every 2 pi / d_omega), amplitude ``sqrt(2 S(omega_i)
d_omega)``, a uniform random phase and, in a short-crested sea, its own direction drawn
from the cos-2s spreading function around the mean (the single-summation method: one
direction per frequency, which keeps the field ergodic). Everything is drawn from
``numpy.random.default_rng([seed, 23])``: a pure function of the scene's seed.

Directions: ``beta`` is the direction the waves travel *toward*, in the testbed's world
frame (radians from +x, counter-clockwise). Scenes give the nautical direction the waves
come *from* (compass degrees, 0 = from north = from +y, 90 = from east = from +x):
``beta = -pi/2 - from`` (``direction_toward``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.special import gammaln

from formation_mj.environment.spectra import GRAVITY, WaveSpectrum
from formation_mj.errors import ParameterError

__all__ = ["Sea", "WaveComponents", "direction_toward", "spreading_density"]

SEED_TAG = 23  # the sea's stream of numpy's seeded generator, beside the scene's seed


def direction_toward(from_compass: float) -> float:
    """World-frame propagation direction (rad from +x) of waves or wind coming from the
    compass direction ``from_compass`` (rad, clockwise from north)."""
    return math.remainder(-0.5 * math.pi - from_compass, 2.0 * math.pi)


def spreading_density(theta, s: float) -> np.ndarray:
    """The cos-2s spreading function ``C(s) cos^(2s)(theta / 2)`` over ``theta`` (rad from the
    mean direction, in [-pi, pi]); ``C(s) = 2^(2s-1) Gamma(s+1)^2 / (pi Gamma(2s+1))``
    makes it integrate to 1."""
    theta = np.asarray(theta, dtype=float)
    log_c = (2 * s - 1) * math.log(2.0) + 2 * gammaln(s + 1) - math.log(math.pi) - gammaln(2 * s + 1)
    return np.where(np.abs(theta) <= math.pi, np.exp(log_c) * np.abs(np.cos(0.5 * theta)) ** (2 * s), 0.0)


@dataclasses.dataclass(frozen=True)
class Sea:
    """The sea of a scene.

    Attributes:
        spectrum: the wave spectrum at the scale the hulls are simulated at.
        from_direction: the mean direction the waves come from, rad clockwise from north.
        spreading: ``s`` of cos-2s spreading; 0 is a long-crested sea.
        components: N, the number of wave components.
        froude_scale: ``lambda`` of the model scale the full-scale sea was divided by (1: none).
        full_scale: the spectrum as the scene gave it, before Froude scaling.
    """

    spectrum: WaveSpectrum
    from_direction: float = 0.0
    spreading: float = 0.0
    components: int = 100
    froude_scale: float = 1.0
    full_scale: WaveSpectrum | None = None

    def __post_init__(self) -> None:
        if not math.isfinite(self.from_direction):
            raise ParameterError("must be finite", field="from_direction")
        if not (math.isfinite(self.spreading) and 0.0 <= self.spreading <= 100.0):
            raise ParameterError(f"must be in [0, 100] (0: long-crested), got {self.spreading!r}", field="spreading")
        if not (isinstance(self.components, int) and 1 <= self.components <= 10_000):
            raise ParameterError(f"must be an integer in [1, 10000], got {self.components!r}", field="components")

    def draw(self, seed: int) -> "WaveComponents":
        return WaveComponents.draw(self, seed)


@dataclasses.dataclass(frozen=True)
class WaveComponents:
    """The N drawn components of a sea (arrays of shape (N,)).

    Attributes:
        amplitude: a_i, m.
        frequency: omega_i, rad/s.
        wavenumber: k_i = omega_i^2 / g, rad/m.
        direction: beta_i, rad (world frame, toward).
        phase: phi_i, rad.
        bin_width: d_omega, rad/s.
    """

    amplitude: np.ndarray
    frequency: np.ndarray
    wavenumber: np.ndarray
    direction: np.ndarray
    phase: np.ndarray
    bin_width: float

    @classmethod
    def draw(cls, sea: Sea, seed: int) -> "WaveComponents":
        rng = np.random.default_rng([int(seed), SEED_TAG])
        n = sea.components
        low, high = sea.spectrum.energy_band()
        width = (high - low) / n
        omega = low + (np.arange(n) + rng.uniform(0.0, 1.0, n)) * width
        amplitude = np.sqrt(2.0 * sea.spectrum.density(omega) * width)
        phase = rng.uniform(0.0, 2.0 * math.pi, n)
        mean = direction_toward(sea.from_direction)
        if sea.spreading > 0:
            grid = np.linspace(-math.pi, math.pi, 4001)
            cdf = np.cumsum(spreading_density(grid, sea.spreading))
            cdf = (cdf - cdf[0]) / (cdf[-1] - cdf[0])
            direction = mean + np.interp(rng.uniform(0.0, 1.0, n), cdf, grid)
        else:
            direction = np.full(n, mean)
        return cls(amplitude, omega, omega**2 / GRAVITY, direction, phase, width)

    @property
    def variance(self) -> float:
        """``sum a_i^2 / 2``: the drawn sea's m0, m^2."""
        return float(0.5 * np.sum(self.amplitude**2))

    def phases(self, t: float, xy: np.ndarray) -> np.ndarray:
        """``omega_i t - k_i . p + phi_i`` at world positions ``xy`` (M, 2), shape (M, N), rad."""
        xy = np.asarray(xy, dtype=float)
        kx = self.wavenumber * np.cos(self.direction)
        ky = self.wavenumber * np.sin(self.direction)
        return self.frequency * t + self.phase - np.multiply.outer(xy[..., 0], kx) - np.multiply.outer(xy[..., 1], ky)

    def elevation(self, t: float, xy: np.ndarray) -> np.ndarray:
        """Surface elevation zeta, m, at world positions ``xy`` (M, 2): shape (M,)."""
        return np.cos(self.phases(t, xy)) @ self.amplitude

    def elevation_series(self, times: np.ndarray, xy: tuple[float, float]) -> np.ndarray:
        """zeta(t), m, at one fixed point over ``times`` (s)."""
        phase0 = self.phases(0.0, np.asarray(xy, dtype=float)[None])[0]
        return np.cos(np.multiply.outer(np.asarray(times, dtype=float), self.frequency) + phase0) @ self.amplitude
