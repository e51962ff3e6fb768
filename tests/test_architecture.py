"""The package's import structure: no import cycles of any length, and imports point down only.

The imports are read from the source with `ast`: module-level ones, function-level ones and
those under ``if TYPE_CHECKING:`` alike, so that neither a lazy import inside a function nor
a type-only import can hide a cycle or an upward edge. Cycles are the strongly connected
components of the import graph (Tarjan's algorithm). The layers, bottom to top, are
`LAYERS`; a module may import its own layer and the ones below, never one above.
"""

from __future__ import annotations

import ast
import pkgutil
import re
from pathlib import Path

import pytest

import ocpkit

ROOT = Path(ocpkit.__file__).parent

#: The layers of the package, bottom to top: dotted-name prefixes (a prefix covers the
#: module of that name and everything under it). The first layer that a module's name falls
#: under is its layer; a module under none is on top (bench, cli, plotting, the package
#: itself), except inside `ocpkit.ocp`, where every module must be placed: the prefix
#: ``ocpkit.ocp`` stands for the package's ``__init__`` only (`PACKAGE_ONLY`).
LAYERS: tuple[tuple[str, ...], ...] = (
    ("ocpkit.errors", "ocpkit._validation", "ocpkit._repr", "ocpkit._casadi", "ocpkit._proctree",
     "ocpkit._resources"),
    ("ocpkit._parallel",),
    ("ocpkit._forked",),
    ("ocpkit.dynamics",),
    ("ocpkit.ocp.statement",),
    ("ocpkit.ocp.solvers",),
    ("ocpkit.ocp.nlp",),
    ("ocpkit.ocp.transcriptions",),
    ("ocpkit.ocp.solution",),
    ("ocpkit.ocp.session",),
    ("ocpkit.ocp.refine_shooting",),
    ("ocpkit.ocp.refine", "ocpkit.ocp.export"),
    ("ocpkit.ocp.problem",),
    ("ocpkit.ocp.phases",),
    ("ocpkit.ocp.multistart",),
    ("ocpkit.ocp",),  # the package's __init__: the public names of all the layers above
    ("ocpkit.controllers",),
)
PACKAGE_ONLY = frozenset({"ocpkit.ocp"})
TOP = len(LAYERS)

#: Files outside the repository that a docstring or comment in ocpkit/ must not cite: the
#: package says what it means in its own words.
OUTSIDE = re.compile(
    r"\b(DESIGN|PERFORMANCE|STYLE)\.md\b|\.\./shared\b|\bshared/(spec|design|checks)/")


def _modules(root: Path, package: str) -> dict[str, tuple[Path, bool]]:
    """Dotted module name -> (file, whether it is a package's ``__init__``)."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        if is_pkg:
            parts = parts[:-1]
        out[".".join([package, *parts])] = (path, is_pkg)
    return out


def _imports(name: str, path: Path, is_pkg: bool, known: set[str]) -> set[str]:
    """The package's modules that module `name` imports anywhere in its source.

    A ``from a import b`` counts as importing ``a.b`` when that is a module, else ``a``;
    an import of a module's own ancestor package (``from ocpkit.ocp import x`` inside
    `ocpkit.ocp.problem`) counts too, since it runs that package's ``__init__``.
    """
    package = name if is_pkg else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                target = alias.name
                while target not in known and "." in target:
                    target = target.rpartition(".")[0]
                if target in known:
                    found.add(target)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            for alias in node.names:
                sub = f"{module}.{alias.name}"
                if sub in known:
                    found.add(sub)
                elif module in known:
                    found.add(module)
    found.discard(name)
    return found


def import_graph(root: Path, package: str) -> dict[str, set[str]]:
    """Module -> the package's modules it imports (TYPE_CHECKING and lazy imports included)."""
    mods = _modules(root, package)
    known = set(mods)
    return {m: _imports(m, p, is_pkg, known) for m, (p, is_pkg) in mods.items()}


def _is_below(ancestor: str, module: str) -> bool:
    return module.startswith(ancestor + ".")


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The import cycles of `graph`: its strongly connected components of two or more modules.

    An edge from a module to one of its ancestor packages is left out: importing
    ``a.b.c`` runs ``a/__init__`` and ``a/b/__init__`` first whatever ``c`` says, so such
    an edge is part of every import and no cycle of the modules' own making (an upward
    edge of that kind is the layer test's business).

    Parameters
    ----------
    graph : dict of str to set of str
        Module -> the modules it imports.

    Returns
    -------
    list of list of str
        Each cycle's modules, sorted; the cycles sorted by their first module.
    """
    edges = {m: sorted(d for d in deps if d in graph and not _is_below(d, m))
             for m, deps in graph.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for start in sorted(edges):
        if start in index:
            continue
        # Tarjan's algorithm, iterative (no recursion limit on a deep package).
        work = [(start, iter(edges[start]))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            v, successors = work[-1]
            w = next(successors, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(edges[w])))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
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
    return sorted(found)


def layer(module: str) -> int:
    """The index in `LAYERS` of the layer `module` is in, `TOP` for bench, cli and the rest."""
    for i, prefixes in enumerate(LAYERS):
        if any(module == p or (_is_below(p, module) and p not in PACKAGE_ONLY)
               for p in prefixes):
            return i
    return TOP


GRAPH = import_graph(ROOT, "ocpkit")


def _write(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_the_scanner_reads_imports():
    """Known edges of every form are found: relative, absolute, function-level, submodule."""
    assert "ocpkit.dynamics.model" in GRAPH["ocpkit.ocp.problem"]
    assert "ocpkit.dynamics.named" in GRAPH["ocpkit.dynamics.model"]
    assert "ocpkit.dynamics.dae" in GRAPH["ocpkit.dynamics.model"]  # inside `_build`
    assert "ocpkit.bench._library" in GRAPH["ocpkit.bench.problems"]  # inside `problems()`
    walked = {m.name for m in pkgutil.walk_packages(ocpkit.__path__, "ocpkit.")}
    assert set(GRAPH) == walked | {"ocpkit"}  # every module is read


@pytest.mark.parametrize("files, expected", [
    # two files, one import inside a function
    ({"a.py": "from . import b\n", "b.py": "def f():\n    from .a import g\n"},
     [["pkg.a", "pkg.b"]]),
    # three files, absolute and relative imports, no pair importing each other
    ({"a.py": "import pkg.b\n", "b.py": "from .c import x\n", "c.py": "from pkg import a\n"},
     [["pkg.a", "pkg.b", "pkg.c"]]),
    # through a TYPE_CHECKING import, and across subpackages
    ({"s/__init__.py": "", "s/c.py": "from ..d import x\n",
      "d.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg.s.c import y\n"},
     [["pkg.d", "pkg.s.c"]]),
    # two separate cycles, and a chain that is none
    ({"a.py": "from . import b\n", "b.py": "from . import a\n", "c.py": "from . import d\n",
      "d.py": "import pkg.e\n", "e.py": "import pkg.c\n", "f.py": "from . import a, c\n"},
     [["pkg.a", "pkg.b"], ["pkg.c", "pkg.d", "pkg.e"]]),
    # a chain down a package, and a module importing its own package: no cycle
    ({"a.py": "from . import b\n", "b.py": "from .s import c\n",
      "s/__init__.py": "from . import c\n", "s/c.py": "import pkg.s\nimport numpy\n"},
     []),
])
def test_the_scanner_finds_cycles_of_any_length(tmp_path, files, expected):
    pkg = tmp_path / "pkg"
    _write(pkg, {"__init__.py": "", **files})
    assert cycles(import_graph(pkg, "pkg")) == expected


def test_no_import_cycles():
    found = cycles(GRAPH)
    assert not found, "import cycles: " + "; ".join(" -> ".join(c) for c in found)


def test_the_layers_are_ordered_as_documented():
    """The layer function itself: a few modules and where they sit."""
    assert layer("ocpkit.errors") < layer("ocpkit.dynamics.model") < layer("ocpkit.ocp.problem")
    assert layer("ocpkit.ocp.statement.terms") < layer("ocpkit.ocp.solvers.registry") \
        < layer("ocpkit.ocp.nlp.builder") < layer("ocpkit.ocp.transcriptions.base") \
        < layer("ocpkit.ocp.solution.solution") < layer("ocpkit.ocp.session.core") \
        < layer("ocpkit.ocp.refine") == layer("ocpkit.ocp.export") < layer("ocpkit.ocp.problem") \
        < layer("ocpkit.ocp.phases.trajectory") < layer("ocpkit.ocp.multistart") \
        < layer("ocpkit.ocp") < layer("ocpkit.controllers.mpc") < layer("ocpkit.bench.cli")
    assert layer("ocpkit.ocp.problem_extra") == TOP  # a prefix is a module name, not a string


def test_every_module_of_ocp_has_a_layer():
    """A new module at the root of `ocpkit.ocp` is placed in `LAYERS` (and so in the order)."""
    unplaced = sorted(m for m in GRAPH if _is_below("ocpkit.ocp", m) and layer(m) == TOP)
    assert not unplaced, f"modules of ocpkit.ocp in no layer of LAYERS: {unplaced}"


def test_imports_point_down():
    """No module imports a module of a higher layer, not even for type checking or lazily.

    An import of an ancestor package counts: ``from ocpkit.ocp import OCP`` inside a layer
    below `ocpkit.ocp.problem` reaches up through the package's ``__init__``.
    """
    up = sorted((m, d) for m, deps in GRAPH.items() for d in deps
                if layer(d) > layer(m))
    assert not up, "imports pointing up: " + "; ".join(
        f"{m} ({layer(m)}) -> {d} ({layer(d)})" for m, d in up)


def test_no_source_cites_a_file_outside_the_repository():
    cited = [f"{p.relative_to(ROOT.parent)}:{i}"
             for p in sorted(ROOT.rglob("*.py"))
             for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
             if OUTSIDE.search(line)]
    assert not cited, f"files outside the repository cited at: {cited}"


@pytest.mark.parametrize("line, cites", [
    ("see DESIGN.md for the contract", True),
    ("(PERFORMANCE.md's MPC)", True),
    ("`python ../shared/checks/house.py`", True),
    ("from shared/spec/homework-problems.md", True),
    ("the design in docs/index.md", False),
    ("README.md and CHANGELOG.md", False),
])
def test_the_citation_pattern(line, cites):
    assert bool(OUTSIDE.search(line)) is cites
