"""scripts/mutation_check.py's planted bugs still find their code: each mutant's text occurs
exactly once in the file it edits (a rewrite of that code would otherwise leave a mutant that
refuses to run, found only when someone runs the slow check), and names are unique."""

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_mutant_edits_one_place_of_todays_code():
    spec = importlib.util.spec_from_file_location("mutation_check", ROOT / "scripts" / "mutation_check.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    names = [m.name for m in module.MUTANTS]
    assert len(names) == len(set(names)) and len(names) >= 50
    stale = {m.name: (ROOT / m.file).read_text().count(m.old) for m in module.MUTANTS
             if (ROOT / m.file).read_text().count(m.old) != 1}
    assert not stale, f"mutants whose text does not occur exactly once: {stale}"
    assert all(m.old != m.new for m in module.MUTANTS)
