"""The package's layers: each folder imports only the folders below it (docs/development.md, "Layout")."""

import ast
from pathlib import Path

import formation_mj

PACKAGE = Path(formation_mj.__file__).parent
LAYERS = [  # lowest first; a module may import its own layer and those below
    {"errors"},
    {"dynamics", "environment"},  # the vessels and the sea they sail in: pure functions
    {"control"},
    {"baselines"},
    {"config"},
    {"native"},
    {"plants"},
    {"closed_loop"},
    {"simulation", "maneuver"},
    {"outputs"},
    {"campaigns"},
    {"rl"},  # the learning environments: a loop per environment, the renderer for rgb_array
    {"validation", "library", "gym", "cli", "__main__", "__init__"},
]


def _layer(module: str) -> int:
    """Layer of ``formation_mj.<module...>`` by its first part."""
    first = module.split(".")[0]
    return next(k for k, names in enumerate(LAYERS) if first in names)


def _imports(path: Path) -> set[str]:
    """Every formation_mj module a file imports, lazily inside functions too (relative to the package)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("formation_mj"):
            parts = node.module.split(".")[1:]
            found.update(".".join(parts + [a.name]) if not parts else ".".join(parts) for a in node.names)
        elif isinstance(node, ast.Import):
            found.update(a.name.split(".", 1)[1] for a in node.names if a.name.startswith("formation_mj."))
    return found


def test_every_module_has_a_layer_and_nothing_imports_upwards():
    modules = sorted(p for p in PACKAGE.rglob("*.py"))
    assert len(modules) > 30
    upward = []
    for path in modules:
        own = path.relative_to(PACKAGE).with_suffix("").as_posix().replace("/", ".")
        for imported in _imports(path):
            if _layer(imported) > _layer(own):
                upward.append(f"{own} imports {imported}")
    assert upward == []


def _module_graph() -> dict[str, set[str]]:
    """Each module's formation_mj imports, as module names (``from package import submodule``
    imports the submodule; ``from module import name`` the module)."""
    paths = {path.relative_to(PACKAGE).with_suffix("").as_posix().replace("/", ".").removesuffix(".__init__"): path
             for path in PACKAGE.rglob("*.py")}
    graph = {}
    for own, path in paths.items():
        targets = set()
        for imported in _imports(path):
            while imported not in paths and "." in imported:  # a name from a module: the module
                imported = imported.rsplit(".", 1)[0]
            if imported in paths and imported != own:
                targets.add(imported)
        graph[own] = targets
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v), on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_modules_import_each_other():
    assert _cycles(_module_graph()) == []
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]  # the check sees one


def test_the_layer_test_sees_an_upward_import(tmp_path):
    """A vessel model importing the scene parser would be caught."""
    bad = tmp_path / "vessel.py"
    bad.write_text("def f():\n    from formation_mj.config.scene import load_scene\n")
    assert _imports(bad) == {"config.scene"} and _layer("config.scene") > _layer("dynamics.vessel")


def test_the_public_names_are_importable_from_the_package():
    from formation_mj import FollowerController, Gains, RunResult, SceneError, Trajectory, VesselModel, load_scene, run

    assert callable(run) and callable(load_scene)
    assert {"Gains", "load_scene", "run", "VesselModel"} <= set(formation_mj.__all__)
    assert all(obj is not None for obj in (FollowerController, Gains, RunResult, SceneError, Trajectory, VesselModel))


def test_every_error_shares_one_base_and_a_parameter_error_names_its_field():
    from formation_mj import errors
    from formation_mj.control.controller import Gains
    from formation_mj.errors import FormationError, ParameterError

    classes = [getattr(errors, name) for name in errors.__all__]
    assert all(issubclass(c, FormationError) for c in classes) and len(classes) >= 9
    try:
        Gains(k2=-1.0)
    except FormationError as exc:
        assert isinstance(exc, (ParameterError, ValueError)) and exc.field == "k2"
        assert str(exc) == "k2 must be positive, got -1.0" and exc.problem == "must be positive, got -1.0"
    else:
        raise AssertionError("Gains(k2=-1) was accepted")
