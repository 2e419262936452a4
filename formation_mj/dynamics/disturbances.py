"""Bounded disturbance accelerations delta(t) of (1b), deterministic and seeded.

Every disturbance is a sum ``c + sum_k a_k sin(w_k t + phi_k)`` per vessel and axis, fixed
from the scene (and its seed) before the run, so evaluating it is a pure function of time
that any plant can call at any RK stage. Its bound ``|c| + sum_k |a_k|`` never exceeds
the Delta the scene gives.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from formation_mj.dynamics.vessel import ParameterError

__all__ = ["DisturbanceSpec", "DisturbanceField", "AXES"]

AXES = ("x", "y", "yaw")
KINDS = ("constant", "sinusoid", "random", "step", "gust")
RANDOM_COMPONENTS = 16


@dataclasses.dataclass(frozen=True)
class DisturbanceSpec:
    """One disturbance on one axis of one vessel.

    ``bound`` is Delta (m/s^2 on x and y, rad/s^2 on yaw). ``constant``: delta = bound
    (signed). ``sinusoid``: bound * sin(2 pi f t + phase). ``random``: a seeded sum of
    RANDOM_COMPONENTS sinusoids with frequencies up to ``frequency_hz`` whose amplitudes
    add up to |bound|. ``step``: bound (signed) from ``start`` on. ``gust``: a smooth
    pulse bound * (1 - cos(2 pi (t - start) / duration)) / 2 between start and
    start + duration.
    """

    vessel: str
    axis: str  # "x", "y" or "yaw"
    kind: str  # "constant", "sinusoid" or "random"
    bound: float  # Delta, m/s^2 or rad/s^2 (signed for constant)
    frequency_hz: float = 0.0  # sinusoid frequency, or random bandwidth, Hz
    phase: float = 0.0  # sinusoid phase, rad
    start: float = 0.0  # step and gust onset, s
    duration: float = 0.0  # gust length, s

    def __post_init__(self) -> None:
        if self.axis not in AXES:
            raise ParameterError(f"must be one of {', '.join(AXES)}, got {self.axis!r}", field="axis")
        if self.kind not in KINDS:
            raise ParameterError(f"must be one of {', '.join(KINDS)}, got {self.kind!r}", field="kind")
        for name in ("bound", "frequency_hz", "phase", "start", "duration"):
            if not math.isfinite(getattr(self, name)):
                raise ParameterError("must be finite", field=name)
        if self.kind in ("sinusoid", "random") and self.bound < 0:
            raise ParameterError(f"must be >= 0 for a {self.kind}, got {self.bound!r}", field="bound")
        if self.kind in ("sinusoid", "random") and self.frequency_hz <= 0:
            raise ParameterError(f"must be positive for a {self.kind}", field="frequency_hz")
        if self.kind == "gust" and self.duration <= 0:
            raise ParameterError("must be positive for a gust", field="duration_s")


class DisturbanceField:
    """All disturbances of a scene as arrays, evaluated for every vessel at once."""

    def __init__(self, vessels: tuple[str, ...], specs: tuple[DisturbanceSpec, ...], seed: int):
        index = {name: i for i, name in enumerate(vessels)}
        self.constant = np.zeros((len(vessels), 3))
        terms: list[tuple[int, int, float, float, float]] = []
        pulses: list[tuple[int, int, float, float, float]] = []  # (vessel, axis, amplitude, start, length; 0 = step)
        for n, spec in enumerate(specs):
            i, a = index[spec.vessel], AXES.index(spec.axis)
            if spec.kind == "constant":
                self.constant[i, a] += spec.bound
            elif spec.kind in ("step", "gust"):
                pulses.append((i, a, spec.bound, spec.start, spec.duration if spec.kind == "gust" else 0.0))
            elif spec.kind == "sinusoid":
                terms.append((i, a, spec.bound, 2 * math.pi * spec.frequency_hz, spec.phase))
            else:
                rng = np.random.default_rng([seed, n])
                amplitude = rng.uniform(0.1, 1.0, RANDOM_COMPONENTS)
                amplitude *= spec.bound / amplitude.sum()
                omega = 2 * math.pi * spec.frequency_hz * rng.uniform(0.05, 1.0, RANDOM_COMPONENTS)
                phase = rng.uniform(0.0, 2 * math.pi, RANDOM_COMPONENTS)
                terms.extend((i, a, *k) for k in zip(amplitude, omega, phase))
        self.empty = not terms and not pulses and not self.constant.any()
        self._pulses = np.array(pulses, dtype=float).reshape(-1, 5)
        self._index = np.array([(i, a) for i, a, *_ in terms], dtype=int).reshape(-1, 2)
        self._amp, self._omega, self._phase = (np.array([t[k] for t in terms]) for k in (2, 3, 4))
        self.bounds = np.abs(self.constant)
        np.add.at(self.bounds, (self._index[:, 0], self._index[:, 1]), np.abs(self._amp))
        pulse_index = self._pulses[:, :2].astype(int)
        np.add.at(self.bounds, (pulse_index[:, 0], pulse_index[:, 1]), np.abs(self._pulses[:, 2]))

    def __call__(self, t: float) -> np.ndarray:
        """delta(t) for every vessel, shape (N, 3): (m/s^2, m/s^2, rad/s^2)."""
        out = self.constant.copy()
        if len(self._amp):
            np.add.at(out, (self._index[:, 0], self._index[:, 1]), self._amp * np.sin(self._omega * t + self._phase))
        for i, a, amplitude, start, length in self._pulses:
            if t < start:
                continue
            if length == 0.0:
                out[int(i), int(a)] += amplitude
            elif t < start + length:
                out[int(i), int(a)] += amplitude * 0.5 * (1.0 - np.cos(2.0 * np.pi * (t - start) / length))
        return out
