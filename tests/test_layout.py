"""The package layout: each package imports only downward, and the parameter pytree matches the table."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import numpy as np

from walkopt.model import params

SRC = Path(__file__).resolve().parents[1] / "src" / "walkopt"

# Levels: a module may import walkopt modules of its own level or below, never above.
LEVELS = {
    "files": 0,
    "manifest": 0,
    "yaml12": 0,
    "mesh": 0,
    "watchdog": 0,
    "objective": 0,
    "model": 0,
    "config": 1,
    "analysis": 2,
    "walking": 3,
    "opt": 4,
    "cli": 5,
    "problems": 5,
    "search": 5,
    "evaluate": 5,
    "report": 5,
    "body": 5,
    "sweep": 5,
}


def _home(module: str) -> str:
    """The layout unit of a dotted walkopt module name: its package or top-level module."""
    return module.split(".")[1] if "." in module else "__init__"


def _imports(path: Path) -> set[str]:
    """walkopt modules imported anywhere in a file (also inside functions)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("walkopt"):
            found.add(node.module)
            found.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("walkopt"))
    return {m for m in found if m != "walkopt"}


def _graph() -> dict[str, set[str]]:
    graph = {}
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC.parent).with_suffix("")
        name = ".".join(rel.parts).removesuffix(".__init__")
        graph[name] = {m for m in _imports(path) if _known(m)}
    return graph


def _known(module: str) -> bool:
    """A module of the package (not an attribute imported from one)."""
    parts = module.split(".")
    return (SRC.parent.joinpath(*parts).with_suffix(".py")).exists() or (
        SRC.parent.joinpath(*parts) / "__init__.py"
    ).exists()


def test_every_package_imports_only_downward():
    for module, deps in _graph().items():
        if module == "walkopt":
            continue
        level = LEVELS[_home(module)]
        for dep in deps:
            assert LEVELS[_home(dep)] <= level, f"{module} imports {dep} from above"


def test_model_imports_nothing_but_the_model_and_files():
    for module, deps in _graph().items():
        if _home(module) == "model":
            assert {_home(d) for d in deps} <= {"model", "files"}, (module, deps)


def test_the_optimizers_see_no_problem_but_the_objective_passed_to_them():
    """opt/ imports neither the model, nor analysis, nor the walking problem."""
    for module, deps in _graph().items():
        if _home(module) == "opt":
            assert not {_home(d) for d in deps} & {"model", "analysis", "walking"}, (module, deps)


def test_no_import_cycle():
    graph = _graph()
    state: dict[str, int] = {}

    def visit(node: str, path: tuple[str, ...]) -> None:
        if state.get(node) == 2:
            return
        assert state.get(node) != 1, f"import cycle: {' -> '.join((*path, node))}"
        state[node] = 1
        for dep in graph.get(node, ()):
            visit(dep, (*path, node))
        state[node] = 2

    for node in graph:
        visit(node, ())


MAX_FUNCTION_LINES = 60  # from `def` to its last line, docstring included


def test_no_function_is_over_60_lines():
    too_long = []
    for path in sorted(SRC.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    where = f"{path.relative_to(SRC.parent)}:{node.lineno} {node.name}"
                    too_long.append(f"{where} ({lines} lines)")
    assert not too_long, f"functions over {MAX_FUNCTION_LINES} lines: {', '.join(too_long)}"


def test_parameter_pytree_has_the_table_order():
    names = [f.name for f in params.Params.__dataclass_fields__.values()]
    assert tuple(names) == tuple(p.name for p in params.DECLARED)
    assert params.NAMES == tuple(n for n in names if params.space("paper").index.get(n) is not None)
    for sp in params.SPACES.values():
        x = sp.literature()
        p = sp.params(x)
        for i, name in enumerate(sp.names):
            assert float(getattr(p, name)) == np.float32(x[i])
        assert all(getattr(p, n) is None for n in names if n not in sp.index)


def test_the_model_record_lists_every_parameter_as_declared():
    """docs/model.md's parameter table: literature value, default, bounds and scale of the code."""
    doc = (SRC.parents[1] / "docs" / "model.md").read_text()
    for p in params.PARAMETERS:
        unit = re.escape(p.unit.replace("*", "·"))  # the record writes N·m for the code's N*m
        row = re.search(rf"^\| `{p.name}` \| {unit} \|(.*)$", doc, re.MULTILINE)
        assert row, p.name
        literature, default, bounds, scale = (c.strip() for c in row.group(1).split("|")[:4])
        lower, upper = (float(b) for b in bounds.split(".."))
        assert np.allclose(
            [float(literature), float(default), lower, upper],
            [p.literature, p.default, p.lower, p.upper],
            rtol=5e-3,
            atol=0.0,
        ), p.name
        assert scale == ("log" if p.log else "linear"), p.name
    for p in params.space("reflex").parameters:  # its own rows: no default column
        if p.hip != "reflex":
            continue
        unit = re.escape(p.unit)
        row = re.search(rf"^\| `{p.name}` \| {unit} \|(.*)$", doc, re.MULTILINE)
        assert row, p.name
        literature, bounds, scale = (c.strip() for c in row.group(1).split("|")[:3])
        lower, upper = (float(b) for b in bounds.split(".."))
        assert np.allclose(
            [float(literature.split()[0]), lower, upper], [p.literature, p.lower, p.upper]
        ), p.name
        assert scale == ("log" if p.log else "linear"), p.name
