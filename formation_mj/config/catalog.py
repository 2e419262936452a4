"""The data shipped with formation-mj (``models/``, ``scenes/``) and the scenes by name (``paper_triangle``)."""

from __future__ import annotations

from pathlib import Path

from formation_mj.errors import SceneError

__all__ = ["shipped_folder", "scenes_folder", "scene_names", "scene_path"]


def shipped_folder(name: str) -> Path:
    """The shipped data folder ``name`` (``models`` or ``scenes``): inside the package in a
    wheel (``formation_mj/_data/NAME``, pyproject's force-include), else at the top of the
    repository it was installed from (editable).

    Raises:
        SceneError: in neither place.
    """
    package = Path(__file__).resolve().parents[1]
    for candidate in (package / "_data" / name, package.parent / name):
        if candidate.is_dir():
            return candidate
    raise SceneError(f"{package}: the shipped {name} are missing (expected {package / '_data' / name})")


def scenes_folder() -> Path:
    """The shipped ``scenes/`` folder."""
    return shipped_folder("scenes")


def scene_names() -> list[str]:
    """The shipped scenes' names (file stems), sorted."""
    return sorted(p.stem for p in scenes_folder().glob("*.toml"))


def scene_path(name: str) -> Path:
    """The file of a shipped scene, or ``name`` itself where it is a path to a file.

    Raises:
        SceneError: neither a file nor a shipped scene.
    """
    path = Path(name)
    if path.suffix == ".toml" or path.is_file() or len(path.parts) > 1:
        return path
    found = scenes_folder() / f"{name}.toml"
    if not found.is_file():
        raise SceneError(f"{name}: no such scene file or shipped scene (shipped: {', '.join(scene_names())})")
    return found
