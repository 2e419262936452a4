"""The sea and wind of a scene acting on its vessels: one object the plants call at every RK stage.

``EnvironmentField.loads(t, q, nu)`` is a pure function of the scene's seed, the time and
the hulls' poses and body velocities (the components are drawn once, from the seed), so
the model plant and MuJoCo's callback apply the same forces, and a run's record can be
re-evaluated afterwards exactly (``record``). The loads are kept apart by kind: first-order
waves, drift (mean and slowly varying), wind; the current acts through the maneuvering
model's relative velocity, not here. A craft takes the loads as forces in its maneuvering
model; the paper's hulls as the disturbance accelerations ``delta = tau_env / (m11, m22, m33)``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np

from formation_mj.environment.spectra import GRAVITY
from formation_mj.environment.wave_loads import HullWaveModel, WaveLoads
from formation_mj.environment.waves import Sea
from formation_mj.environment.wind import Wind, WindGusts, blendermann_loads
from formation_mj.errors import ParameterError

if TYPE_CHECKING:
    from formation_mj.dynamics.craft import Craft
    from formation_mj.dynamics.vessel import VesselModel
    from formation_mj.environment.exposure import HullExposure

__all__ = ["EnvironmentField", "ExposedHull", "LOAD_KINDS", "hull_wave_model"]

LOAD_KINDS = ("waves", "drift", "wind")


@dataclasses.dataclass(frozen=True)
class ExposedHull:
    """One vessel as the sea and wind see it: its exposure (None: not given) and the total
    masses and linear damping its wave loads take from its model (``HullWaveModel``).

    Attributes:
        name: what an error names (the craft, or the paper hull's vessel type).
        length: waterline length, m.
        surge_mass, sway_mass: m11 and m22 including added mass, kg.
        surge_damping, sway_damping: linear damping, kg/s.
    """

    name: str
    exposure: HullExposure | None
    length: float
    surge_mass: float
    sway_mass: float
    surge_damping: float
    sway_damping: float

    @classmethod
    def of_craft(cls, craft: Craft) -> ExposedHull:
        """A craft: its own length, masses and linear damping (``wave_damping`` overrides the latter)."""
        damping = craft.model.linear_damping_matrix()
        own = (max(float(damping[0, 0]), 0.0), max(float(damping[1, 1]), 0.0))
        wave = craft.exposure.wave_damping if craft.exposure is not None else None
        m = craft.model.inertia
        return cls(f"craft {craft.name!r}", craft.exposure, craft.length, m.m11, m.m22, *(wave or own))

    @classmethod
    def of_paper_hull(cls, type_name: str, model: VesselModel, exposure: HullExposure | None) -> ExposedHull:
        """One of the paper's hulls: ``model``'s m11 and m22, its d11 and d22 where its damping is
        linear, else the exposure's ``wave_damping`` (a power law has no linear part to take)."""
        from formation_mj.dynamics.vessel import LinearDamping

        name = f"vessel type {type_name!r}"
        m = model.inertia
        if exposure is None:
            return cls(name, None, math.nan, m.m11, m.m22, 0.0, 0.0)
        damping = exposure.wave_damping
        if damping is None:
            if not isinstance(model.damping, LinearDamping):
                raise ParameterError("its damping is a power law, so its wave loads need "
                                     "wave_damping_surge_kg_s and wave_damping_sway_kg_s")
            damping = (model.damping.d11, model.damping.d22)
        return cls(name, exposure, exposure.wind.length, m.m11, m.m22, *damping)


def _exposed(hull: Craft | ExposedHull) -> ExposedHull:
    return hull if isinstance(hull, ExposedHull) else ExposedHull.of_craft(hull)


def _exposure(hull: ExposedHull) -> HullExposure:
    if hull.exposure is None:
        raise ParameterError(f"{hull.name} has no [environment] table (draft, areas above water)",
                             field="environment")
    return hull.exposure


def hull_wave_model(hull: Craft | ExposedHull, density: float = 1025.0) -> HullWaveModel:
    """A hull's ``HullWaveModel``: its waterline, its total surge and sway mass, its linear damping."""
    hull = _exposed(hull)
    exposure = _exposure(hull)
    return HullWaveModel(hull.length, exposure.waterline_beam, exposure.draft, hull.surge_mass, hull.sway_mass,
                         hull.surge_damping, hull.sway_damping, density)


class EnvironmentField:
    """The sea and wind on a fleet (one craft or ``ExposedHull`` per vessel, in the fleet's order)."""

    def __init__(self, hulls: tuple[Craft | ExposedHull, ...], sea: Sea | None, wind: Wind | None, seed: int):
        self.sea, self.wind, self.seed = sea, wind, seed
        exposed = tuple(_exposed(h) for h in hulls)
        exposures = tuple(_exposure(h) for h in exposed) if sea is not None or wind is not None else ()
        self.components = sea.draw(seed) if sea is not None else None
        self.waves = WaveLoads(self.components, tuple(hull_wave_model(h) for h in exposed)) if self.components else None
        self.gusts = WindGusts.draw(wind, seed) if wind is not None else None
        self.wind_hulls = tuple(e.wind for e in exposures)

    def loads(self, t: float, q: np.ndarray, nu: np.ndarray) -> dict[str, np.ndarray]:
        """Body-frame force and moment of each kind (``LOAD_KINDS``), (M, 3) N, N (to port), N m."""
        out = {kind: np.zeros((len(q), 3)) for kind in LOAD_KINDS}
        if self.waves is not None:
            out["waves"], out["drift"] = self.waves.first_order_and_drift(t, q)
        if self.gusts is not None:
            out["wind"] = self._wind(t, q, nu)
        return out

    def total(self, t: float, q: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """The sum of ``loads``, (M, 3)."""
        return sum(self.loads(t, q, nu).values())  # type: ignore[return-value]

    def _wind(self, t: float, q: np.ndarray, nu: np.ndarray) -> np.ndarray:
        assert self.gusts is not None
        speed = self.gusts.speed(t, q[:, :2])
        d = self.gusts.direction - q[:, 2]  # the wind's direction in each body frame
        u_rw = nu[:, 0] - speed * np.cos(d)
        v_rw = nu[:, 1] - speed * np.sin(d)
        return blendermann_loads(self.wind_hulls, u_rw, v_rw)

    def elevation(self, t: float, q: np.ndarray) -> np.ndarray:
        """Wave elevation at each hull's centre, m (zero without a sea), (M,)."""
        if self.components is None:
            return np.zeros(len(q))
        return self.components.elevation(t, q[:, :2])

    def record(self, times: np.ndarray, poses: np.ndarray, velocities: np.ndarray) -> dict[str, np.ndarray]:
        """What a trajectory keeps of the environment at its samples (K,) with poses and body
        velocities (K, M, 3): ``wave_elevation`` (K, M) m, ``wind_speed`` (K, M) m/s and a
        ``<kind>_force`` (K, M, 3) per load kind."""
        out: dict[str, np.ndarray] = {"wave_elevation": np.zeros(poses.shape[:2]), "wind_speed": np.zeros(poses.shape[:2])}
        for kind in LOAD_KINDS:
            out[f"{kind}_force"] = np.zeros(poses.shape)
        for k, t in enumerate(np.asarray(times, dtype=float)):
            q, nu = poses[k], velocities[k]
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(nu))):
                continue
            for kind, value in self.loads(float(t), q, nu).items():
                out[f"{kind}_force"][k] = value
            out["wave_elevation"][k] = self.elevation(float(t), q)
            if self.gusts is not None:
                out["wind_speed"][k] = self.gusts.speed(float(t), q[:, :2])
        return out

    def summary(self) -> dict:
        """The sea and wind as run, for summary.json: the scale they were simulated at, and
        the full-scale values they came from."""
        out: dict = {}
        if self.sea is not None and self.components is not None:
            s, full = self.sea.spectrum, self.sea.full_scale or self.sea.spectrum
            out["sea"] = {
                "spectrum": s.kind, "froude_scale": self.sea.froude_scale,
                "hs_m": s.hs if s.kind != "table" else 4.0 * math.sqrt(s.moment(0)),
                "tp_s": 2.0 * math.pi / s.peak_frequency,
                "full_scale_hs_m": full.hs if full.kind != "table" else 4.0 * math.sqrt(full.moment(0)),
                "full_scale_tp_s": 2.0 * math.pi / full.peak_frequency,
                "gamma": s.gamma if s.kind == "jonswap" else None,
                "from_deg": math.degrees(self.sea.from_direction), "spreading_s": self.sea.spreading,
                "components": self.sea.components,
                "drawn_hs_m": 4.0 * math.sqrt(self.components.variance),
                "band_rad_s": [float(self.components.frequency.min()), float(self.components.frequency.max())],
                "peak_wavelength_m": 2.0 * math.pi * GRAVITY / s.peak_frequency**2,
            }
        if self.wind is not None:
            out["wind"] = {"speed_m_s": self.wind.model_speed, "full_scale_speed_m_s": self.wind.speed,
                           "from_deg": math.degrees(self.wind.from_direction), "gusts": self.wind.gusts,
                           "components": self.wind.components, "froude_scale": self.wind.froude_scale}
        return out
