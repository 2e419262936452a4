"""The sea and the wind: wave spectra and a seeded irregular sea, wave loads on slender hulls
(first order and drift), NORSOK gusts and Blendermann's wind loads; pure functions of the
seed, the time and the hulls' state, which the craft plants add to the thrusters' force."""

from formation_mj.environment.exposure import HullExposure
from formation_mj.environment.field import EnvironmentField
from formation_mj.environment.spectra import SEA_STATES, WaveSpectrum, sea_state
from formation_mj.environment.waves import Sea, WaveComponents
from formation_mj.environment.wind import Wind, WindGusts

__all__ = ["EnvironmentField", "HullExposure", "SEA_STATES", "Sea", "WaveComponents", "WaveSpectrum", "Wind",
           "WindGusts", "sea_state"]
