"""Plants the formation controller can drive."""

from formation_mj.plants.base import Plant, PlantDiverged
from formation_mj.plants.model import ModelPlant

__all__ = ["Plant", "PlantDiverged", "ModelPlant"]
