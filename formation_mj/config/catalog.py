"""The scenes shipped with formation-mj, found by name (``paper_triangle``)."""

from __future__ import annotations

from pathlib import Path

from formation_mj.errors import SceneError

__all__ = ["scenes_folder", "scene_names", "scene_path"]


def scenes_folder() -> Path:
    """The shipped ``scenes/`` folder: beside the package in a wheel (``formation_mj/_data``),
    else at the top of the repository it was installed from."""
    package = Path(__file__).resolve().parents[1]
    for candidate in (package / "_data" / "scenes", package.parent / "scenes"):
        if candidate.is_dir():
            return candidate
    raise SceneError(f"{package}: the shipped scenes are missing (expected {package / '_data' / 'scenes'})")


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
