"""Print the package's structure: layers, modules, the imports between layers, and cycles.

``python scripts/structure.py [PACKAGE_DIR]`` (default: this checkout's ``formation_mj``).
A layer is a subpackage (``control``, ``plants``, ...) or a top-level module. An import is
an ``import``/``from ... import`` of a ``formation_mj`` module anywhere in a file
(module-level or inside a function: both make the dependency). It also names the modules
that own a control loop: those that build a ``NetworkController``, call a plant's
``advance`` or call the compiled loop's ``fm_run`` or ``fm_step_copies``.
"""

from __future__ import annotations

import ast
import collections
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def module_name(path: Path, package: Path) -> str:
    parts = path.relative_to(package.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(tree: ast.AST, name: str, is_package: bool, modules: set[str]) -> set[str]:
    """The formation_mj modules a module imports: ``from package import submodule`` is an
    import of the submodule, ``from module import name`` of the module."""
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("formation_mj"))
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = name.split(".") if is_package else name.split(".")[:-1]
                base = ".".join(parent[: len(parent) - node.level + 1] + ([base] if base else []))
            if base.startswith("formation_mj"):
                for a in node.names:
                    found.add(f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base)
    return found


def loop_roles(tree: ast.AST) -> set[str]:
    roles = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            if isinstance(f, ast.Name) and f.id == "NetworkController":
                roles.add("builds NetworkController")
            if isinstance(f, ast.Attribute) and f.attr == "advance" and len(node.args) == 2:
                roles.add("advances a plant")  # Plant.advance(tau, duration)
            if isinstance(f, ast.Attribute) and f.attr in ("fm_run", "fm_step_copies"):
                roles.add(f"calls {f.attr}")
    return roles


def layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "(package)"


def main(package: Path) -> None:
    files = sorted(p for p in package.rglob("*.py") if "_data" not in p.parts)
    modules = {module_name(path, package): path for path in files}
    lines, edges, roles = {}, {}, {}
    for name, path in modules.items():
        tree = ast.parse(path.read_text())
        lines[name] = len(path.read_text().splitlines())
        edges[name] = imports(tree, name, path.name == "__init__.py", set(modules))
        roles[name] = loop_roles(tree)
    for name in modules:  # keep only real modules, not names imported from them
        edges[name] = {m for m in edges[name] if m in modules and m != name}
    by_layer = collections.defaultdict(list)
    for name in modules:
        by_layer[layer(name)].append(name)
    print(f"{len(modules)} modules, {sum(lines.values())} lines of Python, in {len(by_layer)} layers")
    for key in sorted(by_layer):
        print(f"  {key:12s} {len(by_layer[key]):3d} modules {sum(lines[m] for m in by_layer[key]):6d} lines")
    between = collections.Counter((layer(a), layer(b)) for a in modules for b in edges[a] if layer(a) != layer(b))
    print(f"imports between layers: {sum(between.values())} module imports over {len(between)} layer pairs")
    for (a, b), count in sorted(between.items()):
        print(f"  {a:12s} -> {b:12s} {count:3d}")
    cycles = sorted({tuple(sorted((a, b))) for a in modules for b in edges[a] if a in edges[b]})
    print(f"modules importing each other: {len(cycles)}" + "".join(f"\n  {a} <-> {b}" for a, b in cycles))
    owners = {m: r for m, r in roles.items() if r}
    print(f"modules with a loop role: {len(owners)}")
    for m, r in sorted(owners.items()):
        print(f"  {m}: {', '.join(sorted(r))}")


if __name__ == "__main__":
    main(Path(sys.argv[1]).resolve() if len(sys.argv) > 1 else ROOT / "formation_mj")
