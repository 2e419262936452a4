"""Craft parameter files (``models/NAME.toml``) to ``Craft`` objects, strictly.

A craft file names its source and holds its rigid body, added mass, damping terms and
thrusters, each key with its unit in its name (``docs/vessels.md`` lists them); the
shape is the MJCF file it names. Errors are one line: ``file: key: problem``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tomllib
from pathlib import Path

from formation_mj.config.catalog import shipped_folder
from formation_mj.config.toml_table import TomlTable
from formation_mj.dynamics.craft import Craft
from formation_mj.dynamics.maneuvering import (CrossFlowDrag, LinearDerivatives, ManeuveringModel, MassMatrix,
                                               ModulusDerivatives, hoerner_cd)
from formation_mj.dynamics.thrusters import Propeller, ThrusterSet
from formation_mj.environment.exposure import HullExposure
from formation_mj.environment.wind import BLENDERMANN_TYPES, HullWindModel
from formation_mj.errors import ParameterError, SceneError

__all__ = ["load_craft", "craft_names", "craft_path"]

_LINEAR = {"X_u": "X_u_kg_s", "Y_v": "Y_v_kg_s", "Y_r": "Y_r_kg_m_s", "N_v": "N_v_kg_m_s", "N_r": "N_r_kg_m2_s"}
_MODULUS = {"X_uu": "X_uu_kg_m", "X_uuu": "X_uuu_kg_s_m2", "Y_vv": "Y_vv_kg_m", "Y_rv": "Y_rv_kg", "Y_vr": "Y_vr_kg",
            "Y_rr": "Y_rr_kg_m", "N_vv": "N_vv_kg", "N_rv": "N_rv_kg_m", "N_vr": "N_vr_kg_m", "N_rr": "N_rr_kg_m2"}


def craft_names() -> list[str]:
    """The shipped crafts (``models/*.toml``), sorted."""
    return sorted(p.stem for p in shipped_folder("models").glob("*.toml"))


def craft_path(name: str) -> Path:
    """A shipped craft's file, or ``name`` itself where it is a path."""
    path = Path(name)
    if path.suffix == ".toml" or len(path.parts) > 1:
        return path
    found = shipped_folder("models") / f"{name}.toml"
    if not found.is_file():
        raise SceneError(f"{name}: no such craft file or shipped craft (shipped: {', '.join(craft_names())})")
    return found


def load_craft(name_or_path: str | Path) -> Craft:
    """Read a craft file (a path, or a shipped craft's name).

    Raises:
        SceneError: the file is unreadable or a key is missing, unknown or out of range.
    """
    path = craft_path(str(name_or_path))
    try:
        info = path.stat()
    except OSError as exc:
        raise SceneError(f"{path}: cannot read: {exc.strerror}") from None
    return _load(str(path.resolve()), info.st_mtime_ns)


@functools.lru_cache(maxsize=32)
def _load(file: str, mtime_ns: int) -> Craft:
    del mtime_ns  # part of the cache key only
    try:
        data = tomllib.loads(Path(file).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"{file}: cannot read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{file}: not valid TOML: {exc}") from None
    top = TomlTable(file, "", data)
    try:
        craft = _craft(top, Path(file).parent)
    except ParameterError as exc:
        raise SceneError(f"{file}: {exc}") from None
    top.finish()
    return craft


def _section(top: TomlTable, name: str, keys: dict[str, str], factory, *, required: bool = False):
    table = top.table(name, required=required)
    values = {field: table.get(key, "float", 0.0) for field, key in keys.items()}
    table.finish()
    try:
        return factory(**values)
    except ParameterError as exc:
        key = keys.get(exc.field or "", exc.field)
        raise table.error(exc.problem, key) from None


def _mass(top: TomlTable) -> MassMatrix:
    body, added = top.table("rigid_body"), top.table("added_mass")
    mass = body.get("mass_kg", "float")
    if not mass > 0:
        raise body.error(f"must be positive, got {mass!r}", "mass_kg")
    inertia = body.get("yaw_inertia_origin_kg_m2", "float")
    x_g = body.get("x_g_m", "float", 0.0)
    body.finish()
    values = {k: added.get(key, "float", 0.0) for k, key in (("X_udot", "X_udot_kg"), ("Y_vdot", "Y_vdot_kg"),
                                                             ("Y_rdot", "Y_rdot_kg_m"), ("N_rdot", "N_rdot_kg_m2"))}
    added.finish()
    try:
        return MassMatrix.from_rigid_body(mass=mass, yaw_inertia=inertia, x_g=x_g, **values)
    except ParameterError as exc:
        raise top.error(exc.problem, "rigid_body") from None


def _cross_flow(top: TomlTable, length: float, beam: float) -> CrossFlowDrag | None:
    if "cross_flow" not in top.data.get("damping", {}):
        return None
    table = top.table("damping").table("cross_flow")
    draft = table.get("draft_m", "float")
    section_beam = table.get("section_beam_m", "float", beam)
    cd = table.get("cd", "float") if "cd" in table.data else None
    strips = table.get("strips", "int", 20)
    density = table.get("density_kg_m3", "float", 1025.0)
    table.finish()
    if not (draft > 0 and section_beam > 0):
        raise table.error("draft_m and section_beam_m must be positive")
    try:
        return CrossFlowDrag(length, draft, hoerner_cd(section_beam, draft) if cd is None else cd, density, strips)
    except ParameterError as exc:
        raise table.error(exc.problem, exc.field) from None


# Propeller field -> its key in a craft file
_THRUSTER_KEYS = {"x": "x_m", "y": "y_port_m", "angle": "angle_deg", "k_forward": "k_forward_N_s2",
                  "k_reverse": "k_reverse_N_s2", "time_constant": "time_constant_s", "n_max": "n_max_rad_s",
                  "n_min": "n_min_rad_s"}


def _thrusters(top: TomlTable) -> ThrusterSet:
    propellers = []
    for table in top.tables("thrusters"):
        values = {"name": table.get("name", "str")}
        for field, key in _THRUSTER_KEYS.items():
            values[field] = table.get(key, "float", 0.0 if field == "angle" else dataclasses.MISSING)
        values["angle"] = math.radians(values["angle"])
        table.finish()
        try:
            propellers.append(Propeller(**values))
        except ParameterError as exc:
            raise table.error(exc.problem, _THRUSTER_KEYS.get(exc.field or "", exc.field)) from None
    try:
        return ThrusterSet(tuple(propellers))
    except ParameterError as exc:
        raise top.error(exc.problem, "thrusters") from None


# HullWindModel field -> its key in a craft's [environment] table (the areas and coefficients)
_WIND_KEYS = {"frontal_area": "frontal_area_m2", "lateral_area": "lateral_area_m2",
              "lateral_centroid": "lateral_centroid_m", "cd_transverse": "cd_transverse",
              "cd_longitudinal_head": "cd_longitudinal_head", "cd_longitudinal_stern": "cd_longitudinal_stern",
              "cross_force": "cross_force"}
_COEFFICIENTS = ("cd_transverse", "cd_longitudinal_head", "cd_longitudinal_stern", "cross_force")
_WAVE_DAMPING_KEYS = ("wave_damping_surge_kg_s", "wave_damping_sway_kg_s")


def read_exposure(top: TomlTable, length: float | None = None, beam: float | None = None) -> HullExposure | None:
    """The ``[environment]`` table (None where there is none): draft and waterline for the
    waves, areas and Blendermann's coefficients (a ``ship_type`` of his table, or each
    coefficient) for the wind, and optionally the linear damping the wave loads take
    (``wave_damping_surge_kg_s`` and ``wave_damping_sway_kg_s``, both or neither). A craft
    file passes its ``length`` and ``beam``; a paper hull's table (a scene's
    ``[vessel_types.NAME.environment]``) gives its own ``length_m`` and ``beam_m``."""
    if "environment" not in top.data:
        return None
    table = top.table("environment")
    if length is None or beam is None:
        length, beam = table.get("length_m", "float"), table.get("beam_m", "float")
        for key, value in (("length_m", length), ("beam_m", beam)):
            if not (math.isfinite(value) and value > 0):
                raise table.error(f"must be positive, got {value!r}", key)
    values: dict = {}
    ship_type = table.get("ship_type", "str", "")
    if ship_type:
        if ship_type not in BLENDERMANN_TYPES:
            raise table.error(f"unknown ship type {ship_type!r} (one of {', '.join(BLENDERMANN_TYPES)})", "ship_type")
        values.update(zip(_COEFFICIENTS, BLENDERMANN_TYPES[ship_type]))
    for field, key in _WIND_KEYS.items():
        required = field in ("frontal_area", "lateral_area") or (field in _COEFFICIENTS and not ship_type)
        if key in table.data or required:
            values[field] = table.get(key, "float")
    draft = table.get("draft_m", "float")
    waterline_beam = table.get("waterline_beam_m", "float", beam)
    source = table.get("source", "str", "")
    given = [k for k in _WAVE_DAMPING_KEYS if k in table.data]
    if len(given) == 1:
        missing = next(k for k in _WAVE_DAMPING_KEYS if k not in table.data)
        raise table.error(f"give both wave damping keys or neither ({given[0]} is given)", missing)
    wave_damping = tuple(table.get(k, "float") for k in _WAVE_DAMPING_KEYS) if given else None
    table.finish()
    try:
        return HullExposure(draft, waterline_beam, HullWindModel(length=length, **values), source,
                            wave_damping)
    except ParameterError as exc:
        keys = {"draft": "draft_m", "waterline_beam": "waterline_beam_m", "wave_damping": _WAVE_DAMPING_KEYS[0],
                **_WIND_KEYS}
        raise table.error(exc.problem, keys.get(exc.field or "", exc.field)) from None


def _craft(top: TomlTable, folder: Path) -> Craft:
    name = top.get("name", "str")
    source = top.get("source", "str")
    length, beam = top.get("length_m", "float"), top.get("beam_m", "float")
    if not (length > 0 and beam > 0):
        raise top.error("length_m and beam_m must be positive")
    mjcf = (folder / top.get("mjcf", "str")).resolve()
    if not mjcf.is_file():
        raise top.error(f"no such file {mjcf}", "mjcf")
    inertia = _mass(top)
    damping_table = top.table("damping", required=False)
    terms: list = []
    if "linear" in damping_table.data:
        terms.append(_section(damping_table, "linear", _LINEAR, LinearDerivatives))
    if "modulus" in damping_table.data:
        terms.append(_section(damping_table, "modulus", _MODULUS, ModulusDerivatives))
    cross = _cross_flow(top, length, beam)
    if cross is not None:
        damping_table.used.add("cross_flow")
        terms.append(cross)
    damping_table.finish()
    return Craft(name, ManeuveringModel(inertia, tuple(terms)), _thrusters(top), length, beam, mjcf, source,
                 read_exposure(top, length, beam))
