"""The package's import structure: no two-file import circles, and imports point down only.

DESIGN.md: `dynamics` knows nothing of `ocp` or `controllers`; `ocp` knows nothing of
`controllers`. The imports are read from the source with `ast` (module-level and
function-level ones; those under ``if TYPE_CHECKING:`` only for the layering, since they
never run), so a lazy import inside a function cannot hide a circle.
"""

from __future__ import annotations

import ast
import pkgutil
from pathlib import Path

import pytest

import ocpkit

ROOT = Path(ocpkit.__file__).parent

#: Two-file circles that remain only through files this refactor could not touch (none now).
KNOWN_CIRCLES: frozenset[tuple[str, str]] = frozenset()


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


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(name: str, path: Path, is_pkg: bool, known: set[str],
             type_checking: bool) -> set[str]:
    """The package's modules that module `name` imports (a submodule when the imported
    name is one, else the module it is imported from)."""
    package = name if is_pkg else name.rpartition(".")[0]
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child) and not type_checking:
                for stmt in child.orelse:
                    visit_one(stmt)
                continue
            visit_one(child)

    def visit_one(node: ast.AST) -> None:
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names if alias.name in known)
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
        visit(node)

    visit(ast.parse(path.read_text(encoding="utf-8")))
    found.discard(name)
    return found


def import_graph(root: Path, package: str, type_checking: bool = False) -> dict[str, set[str]]:
    """Module -> the package's modules it imports."""
    mods = _modules(root, package)
    known = set(mods)
    return {m: _imports(m, p, is_pkg, known, type_checking) for m, (p, is_pkg) in mods.items()}


def two_file_circles(graph: dict[str, set[str]]) -> set[tuple[str, str]]:
    """Pairs of modules that import each other, each pair sorted."""
    return {tuple(sorted((a, b))) for a, deps in graph.items() for b in deps
            if a in graph.get(b, ())}


GRAPH = import_graph(ROOT, "ocpkit")
GRAPH_ALL = import_graph(ROOT, "ocpkit", type_checking=True)


def test_the_scanner_reads_imports():
    """Known edges of every form are found: relative, absolute, function-level, submodule."""
    assert "ocpkit.dynamics.model" in GRAPH["ocpkit.ocp.problem"]
    assert "ocpkit.dynamics.named" in GRAPH["ocpkit.dynamics.model"]
    assert "ocpkit.dynamics.dae" in GRAPH["ocpkit.dynamics.model"]  # inside `_build`
    assert "ocpkit.bench._library" in GRAPH["ocpkit.bench.problems"]  # inside `problems()`
    walked = {m.name for m in pkgutil.walk_packages(ocpkit.__path__, "ocpkit.")}
    assert set(GRAPH) == walked | {"ocpkit"}  # every module is read


def test_the_scanner_finds_a_circle(tmp_path):
    """A circle through a function-level import is found; one under TYPE_CHECKING is not."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from . import b\n")
    (pkg / "b.py").write_text("def f():\n    from .a import g\n")
    (pkg / "c.py").write_text("from .d import x\n")
    (pkg / "d.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg.c import y\n")
    graph = import_graph(pkg, "pkg")
    assert two_file_circles(graph) == {("pkg.a", "pkg.b")}
    assert two_file_circles(import_graph(pkg, "pkg", type_checking=True)) == {
        ("pkg.a", "pkg.b"), ("pkg.c", "pkg.d")}


def test_no_two_file_import_circles():
    circles = two_file_circles(GRAPH) - KNOWN_CIRCLES
    assert not circles, f"modules that import each other: {sorted(circles)}"


@pytest.mark.parametrize("lower, upper", [
    ("ocpkit.dynamics", "ocpkit.ocp"),
    ("ocpkit.dynamics", "ocpkit.controllers"),
    ("ocpkit.ocp", "ocpkit.controllers"),
])
def test_imports_point_down(lower, upper):
    """No module of `lower` imports `upper`, not even for type checking."""
    up = [(m, sorted(d for d in deps if d == upper or d.startswith(upper + ".")))
          for m, deps in GRAPH_ALL.items() if m == lower or m.startswith(lower + ".")]
    wrong = [(m, d) for m, d in up if d]
    assert not wrong, f"`{lower}` imports `{upper}`: {wrong}"
