"""A scene's ``[sea]`` and ``[wind]`` tables to ``Sea`` and ``Wind``, strictly (docs/sea.md).

``[sea]``: ``sea_state`` (WMO code 0-9, which sets ``hs_m`` and ``tp_s``) or ``hs_m`` and
``tp_s``; ``spectrum`` ("jonswap", "pierson-moskowitz" or "table" with
``table_frequency_hz`` and ``table_density_m2_hz``), ``gamma``, ``from_deg`` (compass, where
the waves come from), ``spreading_s`` (cos-2s; 0 long-crested), ``components``,
``froude_scale`` (the values are full scale; the hulls are models at 1:froude_scale).
``[wind]``: ``speed_m_s`` (1-hour mean at 10 m, full scale) or ``fully_developed = true``
(the wind of the sea's Hs, ``environment.wind.fully_developed_wind_speed``; 0 in sea state
0), ``from_deg``, ``gusts`` ("norsok" or "none"), ``components``, ``froude_scale``
(default: the sea's).
"""

from __future__ import annotations

import math

from formation_mj.config.toml_table import TomlTable
from formation_mj.environment.spectra import SPECTRA, WaveSpectrum, sea_state
from formation_mj.environment.waves import Sea
from formation_mj.environment.wind import Wind, fully_developed_wind_speed
from formation_mj.errors import ParameterError

__all__ = ["read_sea", "read_wind"]

_SEA_FIELDS = {"hs": "hs_m", "tp": "tp_s", "gamma": "gamma", "spectrum": "spectrum", "kind": "spectrum",
               "table_frequency": "table_frequency_hz", "table_density": "table_density_m2_hz",
               "from_direction": "from_deg", "spreading": "spreading_s", "components": "components",
               "froude_scale": "froude_scale", "sea_state": "sea_state"}


def _numbers(table: TomlTable, name: str) -> tuple[float, ...]:
    table.used.add(name)
    value = table.data.get(name)
    if not (isinstance(value, list) and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value)):
        raise table.error(f"expected a list of numbers, got {value!r}", name)
    return tuple(float(x) for x in value)


def _scale(table: TomlTable, default: float = 1.0) -> float:
    scale = table.get("froude_scale", "float", default)
    if not 1.0 <= scale <= 1000.0:
        raise table.error(f"must be in [1, 1000] (the ship over its model), got {scale!r}", "froude_scale")
    return scale


def read_sea(top: TomlTable) -> Sea | None:
    """The scene's sea, or None (no ``[sea]`` table, or sea state 0)."""
    if "sea" not in top.data:
        return None
    t = top.table("sea")
    kind = t.get("spectrum", "str", "jonswap")
    if kind not in SPECTRA:
        raise t.error(f"must be one of {', '.join(SPECTRA)}, got {kind!r}", "spectrum")
    code = t.get("sea_state", "int") if "sea_state" in t.data else None
    try:
        if kind == "table":
            for name in ("sea_state", "hs_m", "tp_s", "gamma"):
                if name in t.data:
                    raise t.error("does not apply to a table spectrum", name)
            spectrum = WaveSpectrum("table", table_frequency=_numbers(t, "table_frequency_hz"),
                                    table_density=_numbers(t, "table_density_m2_hz"))
        else:
            if code is not None:
                for name in ("hs_m", "tp_s"):
                    if name in t.data:
                        raise t.error("give sea_state or hs_m and tp_s, not both", name)
                hs, tp = sea_state(code)
                if hs == 0.0:
                    t.used.update(t.data)  # a calm sea: nothing else matters
                    return None
            else:
                hs, tp = t.get("hs_m", "float"), t.get("tp_s", "float")
            if kind != "jonswap" and "gamma" in t.data:
                raise t.error(f"applies to a JONSWAP spectrum only, not {kind}", "gamma")
            spectrum = WaveSpectrum(kind, hs=hs, tp=tp, gamma=t.get("gamma", "float", 3.3 if kind == "jonswap" else 1.0))
        scale = _scale(t)
        sea = Sea(spectrum.froude_scaled(scale), math.radians(t.get("from_deg", "float", 0.0)),
                  t.get("spreading_s", "float", 0.0), t.get("components", "int", 100), scale, spectrum)
    except ParameterError as exc:
        raise t.error(exc.problem, _SEA_FIELDS.get(exc.field or "", exc.field)) from None
    t.finish()
    return sea


def read_wind(top: TomlTable, sea: Sea | None) -> Wind | None:
    """The scene's wind, or None (no ``[wind]`` table)."""
    if "wind" not in top.data:
        return None
    t = top.table("wind")
    scale = _scale(t, sea.froude_scale if sea is not None else 1.0)
    if sea is not None and scale != sea.froude_scale:
        raise t.error(f"differs from sea.froude_scale ({sea.froude_scale:g}): one scale for both", "froude_scale")
    fields = {"speed": "speed_m_s", "from_direction": "from_deg", "gusts": "gusts", "components": "components"}
    if t.get("fully_developed", "bool", False):
        if "speed_m_s" in t.data:
            raise t.error("give speed_m_s or fully_developed, not both", "speed_m_s")
        if "sea" not in top.data:
            raise t.error("needs a [sea] whose height sets the wind", "fully_developed")
        full = sea.full_scale if sea is not None and sea.full_scale is not None else None
        hs = 0.0 if full is None else (full.hs if full.kind != "table" else 4.0 * math.sqrt(full.moment(0)))
        speed = fully_developed_wind_speed(hs)
    else:
        speed = t.get("speed_m_s", "float")
    try:
        wind = Wind(speed, math.radians(t.get("from_deg", "float", 0.0)),
                    t.get("gusts", "str", "norsok"), t.get("components", "int", 50), scale)
    except ParameterError as exc:
        raise t.error(exc.problem, fields.get(exc.field or "", exc.field)) from None
    t.finish()
    return wind
