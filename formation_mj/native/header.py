"""The lists of ``fleet.h``, read by Python: struct fields and named codes.

``fleet.h`` is the one declaration of what ``fleet.c`` and Python share. This module
parses its ``FIELD(KIND, name)`` and ``CODE(NAME, value)`` lists (nested lists such as
``FM_GAIN_FIELDS(FIELD)`` inside ``FM_LOOP_FIELDS`` are expanded) without a C compiler,
so the ctypes mirrors and the Python names of the codes are built from it.
"""

from __future__ import annotations

import functools
import re
from pathlib import Path

__all__ = ["HEADER", "fields", "codes"]

HEADER = Path(__file__).with_name("fleet.h")
_DEFINE = re.compile(r"^#define\s+(FM_\w+)\((\w+)\)\s*(.*)$")
_ITEM = re.compile(r"\b(\w+)\((\w+)(?:,\s*(-?\w+))?\)")


@functools.cache
def _lists() -> dict[str, list[tuple[str, str | None, str | None]]]:
    """Every ``#define FM_X(ARG) ...`` list: its items as (macro, first, second)."""
    text = re.sub(r"/\*.*?\*/", "", HEADER.read_text(), flags=re.S)  # block comments
    text = re.sub(r"//[^\n]*", "", text).replace("\\\n", " ")  # line comments, continuations
    lists = {}
    for line in text.splitlines():
        match = _DEFINE.match(line.strip())
        if match:
            name, argument, body = match.groups()
            lists[name] = [(m.group(1), m.group(2), m.group(3)) for m in _ITEM.finditer(body)]
            lists[name] = [item for item in lists[name] if item[0] == argument or item[0].startswith("FM_")]
    return lists


def fields(name: str) -> list[tuple[str, str]]:  # noqa: D401
    """``(kind, field name)`` of list ``name`` (e.g. ``"FM_LOOP_FIELDS"``), in order."""
    out = []
    for macro, first, second in _lists()[name]:
        if macro.startswith("FM_"):  # a nested list: FM_GAIN_FIELDS(FIELD)
            out += fields(macro)
        else:
            out.append((str(first), str(second)))
    return out


def codes(name: str) -> dict[str, int]:
    """``{NAME: value}`` of code list ``name`` (e.g. ``"FM_STATUS"``), in order."""
    return {str(first): int(str(second)) for _, first, second in _lists()[name]}
