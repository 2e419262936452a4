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
        wind: Blendermann's description of the hull above water.
        source: where the numbers come from.
    """

    draft: float
    waterline_beam: float
    wind: HullWindModel
    source: str = ""

    def __post_init__(self) -> None:
        for name in ("draft", "waterline_beam"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ParameterError(f"must be positive, got {getattr(self, name)!r}", field=name)
