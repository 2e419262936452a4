"""A minimal TOML writer, enough for scene and campaign files (the standard library only reads TOML)."""

from __future__ import annotations

import json
import math
import re
from typing import Any

__all__ = ["dumps"]


def _toml_key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else json.dumps(key)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a valid TOML basic string
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(x) for x in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(value)


def dumps(data: dict, prefix: str = "") -> str:
    """TOML text for ``data``: scalars first, then [tables], then [[arrays of tables]]."""
    lines, tables, arrays = [], [], []
    for key, value in data.items():
        if isinstance(value, dict):
            tables.append((key, value))
        elif isinstance(value, list) and value and all(isinstance(x, dict) for x in value):
            arrays.append((key, value))
        else:
            lines.append(f"{_toml_key(key)} = {_toml_value(value)}")
    for key, value in tables:
        name = prefix + _toml_key(key)
        lines += [f"[{name}]", dumps(value, name + ".")]
    for key, items in arrays:
        name = prefix + _toml_key(key)
        for item in items:
            lines += [f"[[{name}]]", dumps(item, name + ".")]
    return "\n".join(lines) + "\n"
