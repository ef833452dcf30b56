"""The shape of the house (docs/architecture.md), read from the import graph of absgen's source.

One package per stage of the pipeline, each importing only from the packages below it; no import
cycles between modules; no module over 500 lines; the runtime package imports nothing of absgen
outside itself, so a solver folder carries it whole. Imports are read with ``ast``, every import
statement counted wherever it stands (inside a function too): an import deferred to call time is
still an arrow, and so is one for annotations only (``if TYPE_CHECKING:``), except in the cycle check.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent / "absgen"

LAYERS = ["runtime", "model", "physics", "nlp", "codegen", "build", "view", "analysis", "sweep", "cli"]
"""The stage packages, lowest first: each may import only from itself and the packages before it.

The runtime is lowest although it runs last: a solver folder carries it and imports nothing else,
so every stage may use its rules (the Ipopt option checks, the mesh) without an arrow upwards."""

BASE = {"_version", "_callable"}
"""Modules at the package root beneath every layer: they import nothing of absgen."""

CONVENIENCES = {
    ("absgen.runtime.result", "absgen.view.plot"),
    ("absgen.runtime.result", "absgen.view.browser"),
    ("absgen.runtime.solver", "absgen.nlp.refine"),
    ("absgen.runtime.result", "absgen.physics.evaluate"),
}
"""The only arrows that point up: ``Result.plot`` / ``Result.animate`` / ``Result.view`` draw with the installed
absgen's view package, ``Result.samples(model=...)`` / ``to_frame`` evaluate the model's contact
points with its physics package, and ``Solver.refine`` runs the installed mesh refinement. All are imported
when called, so a solver folder's runtime imports without them; they say so when absgen is absent."""

MAX_LINES = 500


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path, typing_only: bool = True) -> set[str]:
    """Every absgen module or package ``path`` imports (``from X import name`` counts as X, and as
    X.name where that is a module); without ``typing_only``, not those under ``if TYPE_CHECKING:``
    (annotations only, never imported at run time)."""
    module = _module_name(path)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    tree = ast.parse(path.read_text(), filename=str(path))
    skipped: set[int] = set()
    if not typing_only:
        for node in ast.walk(tree):
            if isinstance(node, ast.If) and ast.unparse(node.test) in ("TYPE_CHECKING", "typing.TYPE_CHECKING"):
                skipped.update(id(n) for n in ast.walk(node))
    found: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                source = ".".join([*base, node.module] if node.module else base)
            else:
                source = node.module or ""
            found.add(source)
            found.update(f"{source}.{alias.name}" for alias in node.names)
    return {name for name in found if name.split(".")[0] == "absgen" and name in MODULES}


def _all_modules() -> dict[str, Path]:
    return {_module_name(path): path for path in sorted(ROOT.rglob("*.py"))}


MODULES = _all_modules()
GRAPH = {name: _imports(path) - {name} for name, path in MODULES.items()}
RUN_TIME_GRAPH = {name: _imports(path, typing_only=False) - {name} for name, path in MODULES.items()}


def _layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def test_every_module_belongs_to_a_stage_or_the_base() -> None:
    strays = [m for m in MODULES if m != "absgen" and _layer(m) not in LAYERS and _layer(m) not in BASE]
    assert not strays, f"modules outside every stage package: {strays}"


def test_the_base_imports_nothing_of_absgen() -> None:
    for name in BASE:
        assert not GRAPH[f"absgen.{name}"], f"absgen.{name} imports {GRAPH[f'absgen.{name}']}"


def test_no_module_imports_the_facade() -> None:
    """``absgen/__init__.py`` is the user's façade (it imports the runtime); a module that imported
    it would hide an arrow to whatever the façade pulls in."""
    users = sorted(m for m, deps in GRAPH.items() if "absgen" in deps and m != "absgen")
    assert not users, f"import absgen._version or the stage's own module instead: {users}"


@pytest.mark.parametrize("module", sorted(m for m in MODULES if _layer(m) in LAYERS))
def test_arrows_point_down(module: str) -> None:
    own = LAYERS.index(_layer(module))
    upward = sorted(dep for dep in GRAPH[module]
                    if _layer(dep) in LAYERS and LAYERS.index(_layer(dep)) > own
                    and (module, dep) not in CONVENIENCES)
    assert not upward, f"{module} ({LAYERS[own]}) imports from a later stage: {upward}"


def test_the_conveniences_are_still_there() -> None:
    """Each allowed upward arrow is real: a stale entry would allow a new one silently."""
    for module, dep in CONVENIENCES:
        assert dep in GRAPH[module], f"{module} no longer imports {dep}: drop it from CONVENIENCES"


def test_runtime_imports_only_itself() -> None:
    """A solver folder carries the runtime package whole, as ``_absgen_runtime``: it must not
    import any other part of absgen but the conveniences, and it must import itself relatively
    (an absolute ``absgen.runtime`` import would load the installed absgen, or fail)."""
    for module, path in MODULES.items():
        if _layer(module) != "runtime":
            continue
        outside = {d for d in GRAPH[module] if _layer(d) != "runtime" and (module, d) not in CONVENIENCES}
        assert not outside, f"{module} imports {outside}"
        text = path.read_text()
        assert "from absgen.runtime" not in text and "import absgen.runtime" not in text, \
            f"{module}: import the runtime's own modules relatively (from .x import y)"


def _cycles() -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in RUN_TIME_GRAPH[v] - _ancestors(v) - {dep for mod, dep in CONVENIENCES if mod == v}:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in GRAPH:
        if v not in index:
            visit(v)
    return found


def _ancestors(module: str) -> set[str]:
    parts = module.split(".")
    return {".".join(parts[:i]) for i in range(1, len(parts))}


def test_no_import_cycles() -> None:
    """A package's ``__init__`` re-exporting its own modules is not a cycle of concepts: arrows
    into a package's own ``__init__`` from inside it are left out, and so are the conveniences
    (imported at call time, from the top of the pipeline) and imports for annotations only."""
    assert not _cycles(), f"import cycles: {_cycles()}"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_module_over_500_lines(module: str) -> None:
    lines = MODULES[module].read_text().count("\n")
    assert lines <= MAX_LINES, f"{MODULES[module]} has {lines} lines: split it by concept"
