"""What the sea and wind see of a hull: its draft and waterline, and its shape above water."""

from __future__ import annotations

import dataclasses
import math

from formation_mj.environment.wind import HullWindModel
from formation_mj.errors import ParameterError

__all__ = ["HullExposure"]


@dataclasses.dataclass(frozen=True)
class HullExposure:
    """A craft's exposure to waves and wind (a craft file's ``[environment]`` table).

    Attributes:
        draft: mean draft T, m (the depth the wave kinematics are averaged over, and the
            barrier depth of the drift's reflection coefficient).
        waterline_beam: the width of waterline that faces waves from ahead or astern, m
            (the beam; for a catamaran, the hulls' beams summed).
        wind: Blendermann's description of the hull above water (its ``length`` is the
            hull's waterline length the wave loads integrate over).
        source: where the numbers come from.
        wave_damping: the linear surge and sway damping the wave loads take, kg/s (None:
            the hull model's own linear damping; a hull whose damping is a power law has none
            and must give it).
    """

    draft: float
    waterline_beam: float
    wind: HullWindModel
    source: str = ""
    wave_damping: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        for name in ("draft", "waterline_beam"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ParameterError(f"must be positive, got {getattr(self, name)!r}", field=name)
        if self.wave_damping is not None and not all(math.isfinite(d) and d >= 0 for d in self.wave_damping):
            raise ParameterError(f"must be finite and >= 0, got {self.wave_damping!r}", field="wave_damping")
