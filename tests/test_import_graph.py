"""The package's import graph: no circles between modules, no import from a higher package.

Every ``import`` and ``from ... import`` statement of every module counts,
at module level and inside functions (a function-level import is still a
dependency); only imports under ``if TYPE_CHECKING:`` (annotations) are left
out. Registries that name their implementations as ``"module"`` strings and
import them when one runs (the map kinds, the paper's sections) are a
plugin mechanism, not a static import, and are not edges here.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import pytest

import mhrtrajopt

ROOT = Path(mhrtrajopt.__file__).resolve().parent

#: The floors, lowest first: a module may import from its own floor and the floors below it only.
#: ``mhrtrajopt`` itself (``__version__``) is the ground floor.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("errors",),
    ("options", "io", "display", "plotting", "_lazy", "roots", "piecewise"),
    ("sweep",),
    ("model",),
    ("sim",),
    ("steady",),
    ("ocp",),
    ("control",),
    ("design",),
    ("studies",),
    ("paper",),
    ("cli",),
    ("__main__",),
)
FLOOR = {name: i for i, names in enumerate(LAYERS) for name in names}


def _modules() -> dict[str, Path]:
    out = {}
    for path in ROOT.rglob("*.py"):
        parts = ("mhrtrajopt",) + path.relative_to(ROOT).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


MODULES = _modules()


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for stmt in node.body:
                skip.update(id(n) for n in ast.walk(stmt))
    return skip


def _resolve(name: str) -> str | None:
    """The module ``name`` refers to (a name imported from a module resolves to that module)."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def imports_of(module: str) -> set[str]:
    """The mhrtrajopt modules ``module`` imports (outside ``TYPE_CHECKING``)."""
    path = MODULES[module]
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip = _type_checking_nodes(tree)
    targets: list[str] = []
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1] + ([node.module] if node.module else []))
            if base == "mhrtrajopt" or base.startswith("mhrtrajopt."):
                targets += [f"{base}.{alias.name}" for alias in node.names]
        elif isinstance(node, ast.Import):
            targets += [a.name for a in node.names if a.name == "mhrtrajopt" or a.name.startswith("mhrtrajopt.")]
    return {r for r in map(_resolve, targets) if r is not None and r != module}


GRAPH = {m: imports_of(m) for m in MODULES}


def floor(module: str) -> int:
    """The floor of a module (its top-level package or module under mhrtrajopt)."""
    if module == "mhrtrajopt":
        return -1
    top = module.split(".")[1]
    assert top in FLOOR, f"{module}: the package {top!r} has no floor in LAYERS; add it"
    return FLOOR[top]


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_every_package_has_a_floor():
    tops = {m.split(".")[1] for m in MODULES if m != "mhrtrajopt"}
    assert tops <= set(FLOOR), f"packages without a floor: {sorted(tops - set(FLOOR))}"


def test_no_import_circles():
    cycles = _cycles(GRAPH)
    detail = ["{" + ", ".join(c) + "}: " + "; ".join(f"{a} -> {', '.join(sorted(GRAPH[a] & set(c)))}" for a in c)
              for c in cycles]
    assert not cycles, "import circles:\n" + "\n".join(detail)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_import_from_a_higher_floor(module):
    upward = sorted(t for t in GRAPH[module] if floor(t) > floor(module))
    assert not upward, (f"{module} (floor {floor(module)}) imports from higher floors: "
                        + ", ".join(f"{t} (floor {floor(t)})" for t in upward))


def test_the_checker_sees_circles_and_upward_imports():
    """The check itself: a made-up graph with a circle and an upward edge is caught."""
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}
    assert _cycles(graph) == [["a", "b", "c"]]
    assert imports_of("mhrtrajopt.cli.map") and floor("mhrtrajopt.cli.map") > floor("mhrtrajopt.studies.maps")
    # a real downward edge is in the graph (so an upward one would be too)
    assert "mhrtrajopt.steady.steady_state" in GRAPH["mhrtrajopt.ocp.compare"]
