"""Plants the formation controller can drive (imported lazily: scipy and MuJoCo load on use)."""

from formation_mj.plants.base import Plant, PlantDiverged

__all__ = ["Plant", "PlantDiverged", "ModelPlant"]


def __getattr__(name: str):
    if name == "ModelPlant":
        from formation_mj.plants.model import ModelPlant

        return ModelPlant
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
