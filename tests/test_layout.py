"""The package's import graph: every import between modules of ``preview/`` forms a DAG.

Edges are read from the source with ``ast`` (lazy imports inside functions included), so a cycle
cannot hide behind a function-level import. ``from .x import y`` is an edge to ``preview.x.y`` when
that is a module and to ``preview.x`` otherwise; a package's ``__init__`` counts as the package.
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "preview"

#: Edges allowed to close a cycle: none. Every import in preview/ goes one way.
ALLOWED: set[tuple[str, str]] = set()


def modules(root: Path = PACKAGE) -> dict[str, Path]:
    """Dotted module name → source file, for every ``.py`` under ``root``."""
    found = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        found[".".join(parts)] = path
    return found


def import_edges(found: dict[str, Path]) -> set[tuple[str, str]]:
    """(importer, imported) pairs between the modules of ``found``, from every import statement."""
    edges = set()
    for name, path in found.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text("utf-8"), str(path))):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                    source = ".".join(base + ([node.module] if node.module else []))
                else:
                    source = node.module or ""
                targets = [f"{source}.{a.name}" if f"{source}.{a.name}" in found else source for a in node.names]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                continue
            for target in targets:
                while target and target not in found:  # import a.b.c where only a.b is ours
                    target = target.rpartition(".")[0]
                if target and target != name:
                    edges.add((name, target))
    return edges


@functools.cache
def package_edges() -> frozenset[tuple[str, str]]:
    """:func:`import_edges` of the installed ``preview`` package, read once for every test here."""
    return frozenset(import_edges(modules()))


def cycles(edges: set[tuple[str, str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    graph: dict[str, set[str]] = {}
    for a, b in edges:
        graph.setdefault(a, set()).add(b)
        graph.setdefault(b, set())
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_imports_form_a_dag():
    edges = package_edges()
    loops = cycles(edges - ALLOWED)
    report = "\n".join(
        " ↔ ".join(c) + "\n    " + ", ".join(f"{a} → {b}" for a, b in sorted(edges) if a in c and b in c)
        for c in loops)
    assert not loops, f"import cycles in preview/:\n{report}"


def test_no_library_module_imports_the_command_line():
    """Only the two entry points (``python -m preview`` and the pytest plugin) reach into preview.cli."""
    library = {a for a, b in package_edges() if b.startswith("preview.cli") and not a.startswith("preview.cli")}
    assert library <= {"preview.__main__", "preview.checks.pytest_plugin"}, library


def test_the_command_line_is_found_as_python_resolves_it():
    edges = package_edges()
    assert ("preview.cli.main", "preview.cli.parser") in edges              # from .parser import …
    assert ("preview.cli.commands.inspect", "preview.convert.dump_stream") in edges  # lazy: from ... import dumpstream
    assert ("preview.cli.batch", "preview.batch.jobs") in edges                  # from ..batch import …


@pytest.mark.parametrize("source, expected", [
    ("from . import b", {("p.a", "p.b")}),
    ("def f():\n    from .b import c\n", {("p.a", "p.b")}),
    ("from .sub.c import x", {("p.a", "p.sub.c")}),
    ("from .sub import c", {("p.a", "p.sub.c")}),
    ("from .sub import thing", {("p.a", "p.sub")}),
    ("from . import thing", {("p.a", "p")}),
    ("import p.b", {("p.a", "p.b")}),
    ("from p.b import x", {("p.a", "p.b")}),
    ("import numpy", set()),
])
def test_edges_are_read_from_every_import_form(tmp_path, source, expected):
    root = tmp_path / "p"
    (root / "sub").mkdir(parents=True)
    for rel in ("__init__.py", "b.py", "sub/__init__.py", "sub/c.py"):
        (root / rel).write_text("")
    (root / "a.py").write_text(source)
    assert {e for e in import_edges(modules(root)) if e[0] == "p.a"} == expected


def test_a_lazy_import_cycle_is_found(tmp_path):
    root = tmp_path / "p"
    root.mkdir()
    (root / "__init__.py").write_text("")
    (root / "a.py").write_text("from .b import x\n")
    (root / "b.py").write_text("def f():\n    from .c import y\n")
    (root / "c.py").write_text("def g():\n    from . import a\n")
    assert cycles(import_edges(modules(root))) == [["p.a", "p.b", "p.c"]]


def test_no_skeleton_format_imports_the_loader():
    """Formats sit below the loader (its suffix table imports them), never the other way."""
    edges = package_edges()
    loaders = {"preview.skeletons.loader", "preview.skeleton", "preview"}
    formats = {"preview.skeletons.limits", "preview.skeletons.skeleton", "preview.skeletons.schema",
               "preview.skeletons.bvh", "preview.skeletons.gltf", "preview.model", "preview.model.layout",
               "preview.model.bones", "preview.model.read", "preview.model.write"}
    assert formats <= set(modules())
    assert {(a, b) for a, b in edges if a in formats and b in loaders} == set()
    # the leaf: it reads files through preview.inputs.bounded, which itself imports only the errors
    assert {b for a, b in edges if a == "preview.skeletons.limits"} == {"preview.errors", "preview.inputs.bounded"}
    assert {b for a, b in edges if a == "preview.inputs.bounded"} == {"preview.errors"}


def test_the_gltf_export_imports_nothing_above_the_pose():
    edges = package_edges()
    above = {"preview", "preview.render.motion", "preview.cli", "preview.view.figure", "preview.render",
             "preview.skeleton", "preview.skeletons.loader"}
    assert {b for a, b in edges if a == "preview.convert.gltf_document"} & above == set()
