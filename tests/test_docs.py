"""The docs stay true: every page is linked from the README, every link resolves, and
every command they show still parses (formation-mj) or names a script that exists."""

from __future__ import annotations

import re
import shlex

import pytest

from formation_mj.cli import build_parser
from helpers import ROOT

PAGES = sorted((ROOT / "docs").glob("*.md"))
DOCUMENTS = [ROOT / "README.md", ROOT / "BENCHMARKS.md", *PAGES]
PLACEHOLDER = re.compile(r"\b[A-Z][A-Z_]{2,}\b|\[|\\\||\.\.\.")  # SCENE, DIR, [--opt], a|b, ...


def _commands(text: str) -> list[str]:
    """Commands shown: lines of code blocks (fenced or indented) and inline code spans
    that start with formation-mj, python -m formation_mj or python scripts/."""
    found, fence = [], None
    for line in text.splitlines():
        if line.startswith("```"):
            fence = None if fence is not None else line[3:].strip()
        elif fence in ("", "bash", "sh", "console"):
            found.append(line)
        elif fence is None and line.startswith("    "):
            found.append(line[4:])
    found += re.findall(r"`([^`\n]+)`", text)
    commands = []
    for line in found:
        for part in line.split("&&"):
            part = part.split("  #")[0].split(" # ")[0].strip()
            if re.match(r"(formation-mj|python -m formation_mj|python scripts/)\b", part) and not PLACEHOLDER.search(part):
                commands.append(part)
    return commands


def test_every_docs_page_is_linked_from_the_readme():
    readme = (ROOT / "README.md").read_text()
    assert PAGES and [p.name for p in PAGES if f"docs/{p.name}" not in readme] == []


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda p: p.name)
def test_every_relative_link_resolves(document):
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", document.read_text()):
        if not re.match(r"[a-z]+://", target):
            assert (document.parent / target).exists(), f"{document.name}: {target}"


def test_the_docs_show_commands_and_each_one_parses():
    commands = [(d.name, c) for d in DOCUMENTS for c in _commands(d.read_text())]
    assert len(commands) > 15
    parser = build_parser()
    for where, command in commands:
        words = shlex.split(command)
        if words[0] == "python" and words[1].startswith("scripts/"):
            assert (ROOT / words[1]).is_file(), (where, command)
            continue
        argv = words[1:] if words[0] == "formation-mj" else words[3:]
        if argv in (["--version"], ["--help"]) or len(argv) == 1 and argv[0] in ("generate", "validate", "campaign", "maneuver"):
            continue  # a command named in prose, not shown with its arguments
        try:
            parser.parse_args(argv)
        except SystemExit as exc:
            pytest.fail(f"{where}: {command!r} does not parse ({exc})")
