"""Wave spectra: JONSWAP, Pierson-Moskowitz and a user's table, sea-state presets, Froude scaling.

A spectrum is a one-sided variance density ``S(omega)`` of the sea surface elevation, in
m^2 s/rad over the wave frequency ``omega`` (rad/s), so that ``m0 = int S d omega`` and the
significant wave height is ``Hs = 4 sqrt(m0)``.

- Pierson-Moskowitz in terms of ``Hs`` and the peak period ``Tp`` (DNV-RP-C205, 2010, 3.5.5):
  ``S_PM = 5/16 Hs^2 wp^4 w^-5 exp(-5/4 (w / wp)^-4)``, ``wp = 2 pi / Tp``.
- JONSWAP: ``S_PM`` times the peak enhancement ``gamma ** exp(-(w - wp)^2 / (2 sigma^2 wp^2))``
  with ``sigma = 0.07`` below the peak and 0.09 above, normalised so that ``4 sqrt(m0) = Hs``
  exactly (DNV's ``1 - 0.287 ln gamma`` approximates this factor to within 1 % for
  1 <= gamma <= 7; the exact one is computed here by quadrature).
- ``table``: the user's ``(f Hz, S m^2/Hz)`` points, linear between them and zero outside.

Sea states are the WMO sea-state code (WMO No. 306, code table 3700): the middle of each
code's Hs range, and the peak period of a fully developed Pierson-Moskowitz sea of that
height, ``Tp = 2 pi (5 Hs^2 / (4 B))^(1/4)`` with ``B = 4 alpha g^2 / Hs^2``, ``alpha =
0.0081`` (Phillips' constant): ``Tp = 4.99 sqrt(Hs)`` (s, Hs in m), derived in
docs/sea.md. Froude scaling at scale ``lambda`` divides lengths by ``lambda`` and times and
speeds by ``sqrt(lambda)``.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from formation_mj.errors import ParameterError

__all__ = ["WaveSpectrum", "SEA_STATES", "sea_state", "fully_developed_peak_period", "GRAVITY", "SPECTRA"]

GRAVITY = 9.81  # m/s^2
PHILLIPS = 0.0081  # Phillips' constant alpha of the Pierson-Moskowitz spectrum
SPECTRA = ("jonswap", "pierson-moskowitz", "table")
# WMO code 3700: significant wave height range per code, m (code 9 has no upper end: its lower one is kept).
_WMO_HS_RANGE = ((0.0, 0.0), (0.0, 0.1), (0.1, 0.5), (0.5, 1.25), (1.25, 2.5), (2.5, 4.0), (4.0, 6.0), (6.0, 9.0),
                 (9.0, 14.0), (14.0, 14.0))


def fully_developed_peak_period(hs: float) -> float:
    """Peak period (s) of a fully developed Pierson-Moskowitz sea of significant height ``hs`` (m)."""
    if hs <= 0:
        return 0.0
    b = 4.0 * PHILLIPS * GRAVITY**2 / hs**2
    return 2.0 * math.pi * (5.0 / (4.0 * b)) ** 0.25


SEA_STATES = {code: ((lo + hi) / 2.0 if code < 9 else lo, fully_developed_peak_period((lo + hi) / 2.0 if code < 9 else lo))
              for code, (lo, hi) in enumerate(_WMO_HS_RANGE)}


def sea_state(code: int) -> tuple[float, float]:
    """``(Hs m, Tp s)`` of a WMO sea-state code 0-9 (``SEA_STATES``)."""
    if code not in SEA_STATES:
        raise ParameterError(f"must be a WMO sea-state code 0-9, got {code!r}", field="sea_state")
    return SEA_STATES[code]


@dataclasses.dataclass(frozen=True)
class WaveSpectrum:
    """A wave spectrum.

    Attributes:
        kind: "jonswap", "pierson-moskowitz" or "table".
        hs: significant wave height, m (jonswap, pierson-moskowitz).
        tp: peak period, s (jonswap, pierson-moskowitz).
        gamma: JONSWAP's peak enhancement factor, 1 to 10 (1 is Pierson-Moskowitz).
        table_frequency: the table's frequencies, Hz, increasing (table).
        table_density: the table's variance densities, m^2/Hz, >= 0 (table).
    """

    kind: str
    hs: float = 0.0
    tp: float = 0.0
    gamma: float = 3.3
    table_frequency: tuple[float, ...] = ()
    table_density: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in SPECTRA:
            raise ParameterError(f"must be one of {', '.join(SPECTRA)}, got {self.kind!r}", field="spectrum")
        if self.kind == "table":
            f, s = np.asarray(self.table_frequency, float), np.asarray(self.table_density, float)
            if f.size < 2 or f.shape != s.shape:
                raise ParameterError("needs at least two frequencies and as many densities", field="table_frequency")
            if not (np.all(np.isfinite(f)) and np.all(np.diff(f) > 0) and f[0] >= 0):
                raise ParameterError("must be finite, >= 0 and increasing", field="table_frequency")
            if not (np.all(np.isfinite(s)) and np.all(s >= 0) and s.any()):
                raise ParameterError("must be finite, >= 0 and not all zero", field="table_density")
            return
        for name in ("hs", "tp"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ParameterError(f"must be positive, got {value!r}", field=name)
        if not (math.isfinite(self.gamma) and 1.0 <= self.gamma <= 10.0):
            raise ParameterError(f"must be in [1, 10], got {self.gamma!r}", field="gamma")

    @property
    def peak_frequency(self) -> float:
        """Peak frequency, rad/s (the table's largest density)."""
        if self.kind == "table":
            return 2.0 * math.pi * float(self.table_frequency[int(np.argmax(self.table_density))])
        return 2.0 * math.pi / self.tp

    def density(self, omega) -> np.ndarray:
        """``S(omega)``, m^2 s/rad, at frequencies ``omega`` (rad/s)."""
        w = np.asarray(omega, dtype=float)
        if self.kind == "table":
            f = w / (2.0 * math.pi)
            s = np.interp(f, self.table_frequency, self.table_density, left=0.0, right=0.0)
            return s / (2.0 * math.pi)  # m^2/Hz -> m^2 s/rad
        return self._shape(w) * self._scale

    def _shape(self, w: np.ndarray) -> np.ndarray:
        wp = 2.0 * math.pi / self.tp
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
            pm = np.where(w > 0, 5.0 / 16.0 * self.hs**2 * wp**4 * w**-5.0 * np.exp(-1.25 * (w / wp) ** -4.0), 0.0)
            if self.kind == "pierson-moskowitz" or self.gamma == 1.0:
                return pm
            sigma = np.where(w <= wp, 0.07, 0.09)
            return pm * self.gamma ** np.exp(-((w - wp) ** 2) / (2.0 * sigma**2 * wp**2))

    @functools.cached_property
    def _scale(self) -> float:
        """The JONSWAP normalisation: makes m0 = Hs^2 / 16 exactly (1 for Pierson-Moskowitz)."""
        if self.kind == "pierson-moskowitz" or self.gamma == 1.0:
            return 1.0
        wp = 2.0 * math.pi / self.tp
        w = np.linspace(0.2 * wp, 12.0 * wp, 40001)
        m0 = float(np.sum(0.5 * (self._shape(w[1:]) + self._shape(w[:-1])) * np.diff(w)))
        tail = 5.0 / 16.0 * self.hs**2 * wp**4 * (12.0 * wp) ** -4 / 4.0  # the w^-5 tail beyond 12 wp (gamma^0 there)
        return self.hs**2 / 16.0 / (m0 + tail)

    def moment(self, order: int, low: float = 0.0, high: float = math.inf) -> float:
        """Spectral moment ``int w^order S dw`` over ``[low, high]`` rad/s, by quadrature."""
        grid = self.grid()
        grid = grid[(grid >= low) & (grid <= high)]
        values = grid**order * self.density(grid)
        return float(np.sum(0.5 * (values[1:] + values[:-1]) * np.diff(grid)))

    def grid(self) -> np.ndarray:
        """A fine frequency grid (rad/s) over which the spectrum's energy lies."""
        if self.kind == "table":
            f = np.asarray(self.table_frequency, float)
            return 2.0 * math.pi * np.unique(np.concatenate([f, np.linspace(f[0], f[-1], 20001)]))
        wp = self.peak_frequency
        return np.linspace(0.2 * wp, 12.0 * wp, 40001)

    def energy_band(self, low_fraction: float = 0.001, high_fraction: float = 0.997) -> tuple[float, float]:
        """Frequencies (rad/s) below which ``low_fraction`` and ``high_fraction`` of m0 lie."""
        grid = self.grid()
        s = self.density(grid)
        cumulative = np.concatenate([[0.0], np.cumsum(0.5 * (s[1:] + s[:-1]) * np.diff(grid))])
        cumulative /= cumulative[-1]
        return float(np.interp(low_fraction, cumulative, grid)), float(np.interp(high_fraction, cumulative, grid))

    def froude_scaled(self, scale: float) -> "WaveSpectrum":
        """This sea at model scale ``1:scale``: Hs / scale, Tp / sqrt(scale); a table's
        frequencies times sqrt(scale) and densities over scale^(5/2)."""
        if not (math.isfinite(scale) and scale > 0):
            raise ParameterError(f"must be positive, got {scale!r}", field="froude_scale")
        if self.kind == "table":
            root = math.sqrt(scale)
            return dataclasses.replace(self, table_frequency=tuple(f * root for f in self.table_frequency),
                                       table_density=tuple(s / scale**2.5 for s in self.table_density))
        return dataclasses.replace(self, hs=self.hs / scale, tp=self.tp / math.sqrt(scale))
