"""The contract with pyrender's and PyOpenGL's private names (preview.render.compat), on the installed
versions: each name the package relies on is there, and a missing one is one message naming it."""

from __future__ import annotations

import types

import pytest

from preview.errors import RenderError
from preview.render import compat
from preview.render.stick import FigureRenderer
from preview.view.options import RenderOptions
from support.synthetic import walker


def test_every_private_name_relied_on_is_there():
    with FigureRenderer(*walker(2, 21), options=RenderOptions(size=(16, 16))) as r:
        r._gl.platform.make_current()
        renderer = r._gl.renderer
        nodes = compat.sorted_mesh_nodes(renderer, r.scene)
        primitive = next(p for node in nodes for p in node.mesh.primitives
                         if p.material.baseColorTexture is None)
        floor = next(p for node in nodes for p in node.mesh.primitives
                     if p.material.baseColorTexture is not None)
        problems = compat.broken_contract(renderer, primitive, floor.material.baseColorTexture,
                                          r._gl.platform)
    assert not problems, "\n".join(problems)


def test_a_name_that_moved_is_named_with_what_relies_on_it():
    with FigureRenderer(*walker(2, 21), options=RenderOptions(size=(16, 16))) as r:
        r._gl.platform.make_current()
        renderer = r._gl.renderer
        primitive = compat.sorted_mesh_nodes(renderer, r.scene)[0].mesh.primitives[0]
        moved = types.SimpleNamespace(**{k: v for k, v in vars(primitive).items() if k != "_vaid"})
        problems = compat.broken_contract(renderer, moved, None)
    assert any(p.startswith("pyrender/PyOpenGL changed: Primitive has no _vaid any more, which the replay's "
                            "vertex arrays relies on") for p in problems), problems
    assert any("Texture has no _texid" in p for p in problems), problems


def test_loading_a_pyrender_whose_classes_moved_is_one_error(monkeypatch):
    pyrender = __import__("preview.render.platform", fromlist=["load_pyrender"]).load_pyrender("osmesa")
    compat.check_classes(pyrender)                       # the installed one holds
    renamed = type("Renderer", (), {k: v for k, v in vars(pyrender.Renderer).items() if k != "_sorted_mesh_nodes"})
    monkeypatch.setattr(pyrender, "Renderer", renamed)
    with pytest.raises(RenderError, match=r"Renderer has no _sorted_mesh_nodes any more, which the replay's "
                                          r"drawing order relies on \(checked against pyrender2"):
        compat.check_classes(pyrender)


def test_no_module_but_compat_reaches_into_those_names():
    """The private names of :data:`compat.CONTRACT` are read or set nowhere else in the package or the
    benchmark, so an upstream change is mended in one place."""
    import ast

    from conftest import ROOT

    private = {name for _, name, _ in compat.CONTRACT if name.startswith("_")}
    found = []
    for path in sorted([*(ROOT / "preview").rglob("*.py"), *(ROOT / "bench").glob("*.py")]):
        if path.name == "compat.py" and path.parent.name == "render":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Attribute) and node.attr in private:
                found.append(f"{path.relative_to(ROOT)}:{node.lineno}: .{node.attr}")
    assert not found, "\n".join(found)


def test_gl_errors_are_checked_with_glgeterror_not_a_callback_the_driver_calls():
    """A Python debug callback run inside a GL call is where ctypes would print and drop a Ctrl-C
    (PyOpenGL 4.0's default); the same errors are raised by glGetError checks."""
    import OpenGL

    with FigureRenderer(*walker(2, 21), options=RenderOptions(size=(16, 16))) as r:
        r._gl.platform.make_current()
        assert getattr(OpenGL, "ERROR_DEBUG_OUTPUT", False) is False
        if int(OpenGL.__version__.split(".")[0]) >= 4:      # 3.1 has only glGetError; ask 4 how it checks
            from OpenGL import dispatch
            assert dispatch.error_checking_mode() == "get-error"


def test_a_shader_cache_keyed_otherwise_is_named_before_any_context(monkeypatch):
    pyrender = __import__("preview.render.platform", fromlist=["load_pyrender"]).load_pyrender("osmesa")

    def get_program(self, vertex_shader, fragment_shader, geometry_shader=None, defines=None):
        return None                                       # keyed on nothing the mend can reach

    monkeypatch.setattr(pyrender.shader_program.ShaderProgramCache, "get_program", get_program)
    with pytest.raises(RenderError, match=r"ShaderProgramCache.get_program has no "
                                          r"OpenGL.contextdata.getContext\(\) key"):
        compat.check_classes(pyrender)


def test_a_context_that_cannot_start_gives_back_what_was_made(monkeypatch):
    """A failed init_context still releases the platform object (for EGL: its count of live contexts
    on the shared display), and the failure is one RenderError naming the backend."""
    from preview.render import platform

    released = []

    class Unstartable:
        def init_context(self):
            raise RuntimeError("no context today")

    class Fake(platform.Platform):
        name = "osmesa"

        def offscreen(self, width, height):
            return Unstartable()

        def release(self, made):
            released.append(made)

    pyrender = platform.load_pyrender("osmesa")
    monkeypatch.setitem(platform.PLATFORMS, "osmesa", Fake())
    with pytest.raises(RenderError, match=r"cannot create a osmesa GL context \(RuntimeError: no context today\)"):
        platform.GLContext(pyrender, "osmesa", 8, 8, multisample=False)
    assert len(released) == 1 and isinstance(released[0], Unstartable)
