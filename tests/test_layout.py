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


def import_source(node: ast.ImportFrom, package: str) -> str:
    """The absolute module a ``from … import`` in ``package`` names (``from ..x import y`` resolved)."""
    if not node.level:
        return node.module or ""
    base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def import_edges(found: dict[str, Path]) -> set[tuple[str, str]]:
    """(importer, imported) pairs between the modules of ``found``, from every import statement."""
    edges = set()
    for name, path in found.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text("utf-8"), str(path))):
            if isinstance(node, ast.ImportFrom):
                source = import_source(node, package)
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
    """Only the entry point ``python -m preview`` reaches into preview.cli (the pytest plugin calls the library)."""
    library = {a for a, b in package_edges() if b.startswith("preview.cli") and not a.startswith("preview.cli")}
    assert library <= {"preview.__main__"}, library


def test_the_command_line_is_found_as_python_resolves_it():
    edges = package_edges()
    assert ("preview.cli.main", "preview.cli.parser") in edges              # from .parser import …
    assert ("preview.cli.commands.inspect", "preview.convert.dump") in edges  # lazy: from preview.convert import dump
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
    loaders = {"preview.skeletons.loader", "preview"}
    formats = {"preview.skeletons.limits", "preview.skeletons.skeleton", "preview.skeletons.schema",
               "preview.skeletons.bvh", "preview.skeletons.gltf", "preview.model", "preview.model.layout",
               "preview.model.bones", "preview.model.read", "preview.model.write"}
    assert formats <= set(modules())
    assert {(a, b) for a, b in edges if a in formats and b in loaders} == set()
    # the leaf: it reads files through preview.files.bounded, which itself imports only the errors
    assert {b for a, b in edges if a == "preview.skeletons.limits"} == {"preview.errors", "preview.files.bounded"}
    assert {b for a, b in edges if a == "preview.files.bounded"} == {"preview.errors"}


def test_the_gltf_export_imports_nothing_above_the_pose():
    edges = package_edges()
    above = {"preview", "preview.render.motion", "preview.cli", "preview.view.figure", "preview.render",
             "preview.skeletons.loader"}
    assert {b for a, b in edges if a == "preview.convert.gltf_document"} & above == set()


# ---------------------------------------------------------------------------- the house: packages in layers

#: Each package of preview/ (and the modules at its top) in the layer it sits in: an import may go to
#: its own layer or one below, never above. Within a layer the module graph is still a DAG
#: (test_imports_form_a_dag). docs/layout.md says the same in words.
LAYERS = [
    {"preview", "preview.errors", "preview.log", "preview.interrupt", "preview.files"},   # around everything
    {"preview.mot"},                                                                       # the motion format
    {"preview.posing"},                                                  # sample, pose, skin: numbers only
    {"preview.skeletons", "preview.model"},                              # rigs and game files
    {"preview.view"},                                                    # what is framed, and how
    {"preview.render"},                                                  # GL: pixels
    {"preview.output"},                                                  # pixels to files
    {"preview.convert", "preview.inputs", "preview.checks", "preview.batch", "preview.watch"},   # the workflows
    {"preview.cli"},                                                     # argv
    {"preview.__main__"},
]
LAYER = {package: i for i, layer in enumerate(LAYERS) for package in layer}

#: What may sit at the top of preview/ beside the packages: the facade, ``python -m preview``, the
#: errors, the library's logging, and the signal policy every layer's commit holds (docs/layout.md).
TOP_MODULES = {"preview", "preview.__main__", "preview.errors", "preview.log", "preview.interrupt"}

MAX_MODULE_LINES = 450



def package_of(module: str) -> str:
    """``preview.output.gif`` → ``preview.output``; a module at the top is its own package."""
    return ".".join(module.split(".")[:2])


def test_the_top_of_the_package_holds_only_the_facade_errors_logging_and_signals():
    top = {name for name, path in modules().items() if name.count(".") <= 1 and path.name != "__init__.py"}
    assert top - TOP_MODULES == set(), f"modules at the top of preview/ that belong in a package: {top - TOP_MODULES}"


def test_every_package_has_a_layer_and_imports_only_its_own_or_lower_ones():
    packages = {package_of(name) for name in modules()}
    assert packages - set(LAYER) == set(), f"packages without a layer in LAYERS: {packages - set(LAYER)}"
    upward = sorted((a, b) for a, b in package_edges()
                    if LAYER[package_of(b)] > LAYER[package_of(a)])
    assert not upward, "imports up the layers:\n" + "\n".join(f"    {a} → {b}" for a, b in upward)


def test_no_module_is_longer_than_the_limit():
    long = {name: n for name, path in modules().items()
            if (n := len(path.read_text("utf-8").splitlines())) > MAX_MODULE_LINES}
    assert not long, f"modules over {MAX_MODULE_LINES} lines: {long}"


def bound_names(path: Path) -> set[str]:
    """The names a module defines itself at its top level (def, class, assignment), ``if``/``try``
    blocks included; a name it only imports is not among them."""
    names: set[str] = set()

    def walk(body):
        for node in body:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                names.add(node.name)
            elif isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
                for target in node.targets if isinstance(node, ast.Assign) else [node.target]:
                    names.update(n.id for n in ast.walk(target) if isinstance(n, ast.Name))
            elif isinstance(node, (ast.If, ast.Try)):
                for block in (node.body, node.orelse, *(h.body for h in getattr(node, "handlers", [])),
                              getattr(node, "finalbody", [])):
                    walk(block)

    walk(ast.parse(path.read_text("utf-8")).body)
    return names


def imports_of_names(path: Path, package: str, root: str = "preview") -> list[tuple[int, str, str]]:
    """(line, module, name) of every ``from <root>… import name`` in the file at ``path``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text("utf-8"))):
        if isinstance(node, ast.ImportFrom):
            source = import_source(node, package)
            if source == root or source.startswith(f"{root}."):
                found.extend((node.lineno, source, alias.name) for alias in node.names)
    return found


def misplaced_imports(files: dict[str, Path], found: dict[str, Path], root: str = "preview") -> list[str]:
    """Imports of a name from a module of ``found`` that does not define it (a re-export), in ``files``."""
    bound = {name: bound_names(path) for name, path in found.items()}
    wrong = []
    for name, path in files.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for line, source, imported in imports_of_names(path, package, root):
            if f"{source}.{imported}" in found:
                continue                                      # a module
            if source not in found or imported not in bound[source]:
                wrong.append(f"{name}:{line}: {imported} from {source}")
    return wrong


@pytest.mark.slow
def test_every_name_is_imported_from_the_module_that_defines_it():
    """No shims and no re-exports: inside the package, and in the tests and benchmarks, a name is
    imported from where it is defined (the facade ``preview`` is for users: the README, the docs)."""
    here = dict(modules())
    for folder in ("tests", "bench"):
        for path in sorted((PACKAGE.parent / folder).rglob("*.py")):
            if "node_modules" not in path.parts:
                here[f"{folder}.{path.stem}"] = path
    wrong = misplaced_imports(here, modules())
    assert not wrong, "names imported from a module that does not define them:\n" + "\n".join(wrong)


def test_no_private_name_is_imported_from_another_package():
    crossing = []
    for name, path in modules().items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for line, source, imported in imports_of_names(path, package):
            if imported.startswith("_") and not imported.startswith("__") and package_of(source) != package_of(name):
                crossing.append(f"{path.relative_to(PACKAGE.parent)}:{line}: {imported} from {source}")
    assert not crossing, "private names used by another package (make them public or move them):\n" + \
        "\n".join(crossing)


def test_the_house_rules_catch_what_they_are_for(tmp_path):
    """The checks above, on a package built to break each."""
    root = tmp_path / "p"
    (root / "a").mkdir(parents=True)
    (root / "__init__.py").write_text("")
    (root / "a" / "__init__.py").write_text("from .x import f\n")        # a facade re-exporting f
    (root / "a" / "x.py").write_text("def f():\n    pass\n\n\ndef _g():\n    pass\n")
    (root / "b.py").write_text("from p.a import f\nfrom p.a.x import _g\n" + "\n" * MAX_MODULE_LINES)
    found = modules(root)
    bound = {name: bound_names(path) for name, path in found.items()}
    assert "f" not in bound["p.a"] and {"f", "_g"} <= bound["p.a.x"]
    assert imports_of_names(found["p.b"], "p", root="p") == [(1, "p.a", "f"), (2, "p.a.x", "_g")]
    assert misplaced_imports({"p.b": found["p.b"]}, found, root="p") == ["p.b:1: f from p.a"]
    assert package_of("p.a.x") == "p.a" != package_of("p.b")
    assert len(found["p.b"].read_text().splitlines()) > MAX_MODULE_LINES
