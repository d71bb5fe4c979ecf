"""The pictures' parts composed: a view frames points, whatever draws them; a renderer is one frame loop
over layers (a stick figure, a skinned mesh, the floor, a figure drawn over the rest); and no module of
preview/render/ but compat reads another object's private names."""

from __future__ import annotations

import ast
import dataclasses

import numpy as np
import pytest

from conftest import ROOT
from preview.errors import RenderError
from preview.model.read import read_model
from preview.render.base import Floor, Renderer
from preview.render.mesh import MeshRenderer, Overlay, SkinnedMesh, framed_points
from preview.render.motion import model_renderer
from preview.render.stick import FigureRenderer, StickLayer
from preview.view.options import MODEL_AZIMUTH, RenderOptions
from preview.view.plan import frame_points, plan_view
from support.creature import creature_model, creature_motions
from support.synthetic import walker
from support.travelling import straight_walk

SIZE = (64, 48)


def same_view(a, b):
    for field in dataclasses.fields(a):
        x, y = getattr(a, field.name), getattr(b, field.name)
        if field.name == "ground":
            assert (x is None) == (y is None)
            if x is not None:
                assert np.array_equal(x.vertices, y.vertices) and np.array_equal(x.texture, y.texture)
        elif field.name == "horizon":
            assert (x is None) == (y is None)
            if x is not None:
                assert all(np.array_equal(p, q) for p, q in zip(x, y))
        else:
            assert np.array_equal(x, y), field.name


@pytest.mark.parametrize("options", [RenderOptions(size=SIZE), RenderOptions(size=SIZE, follow=True, azimuth=70),
                                     RenderOptions(size=SIZE, ground=False, zoom=1.5),
                                     RenderOptions(size=SIZE, horizon=False, follow=False, distance=0.4)],
                         ids=["default", "follow", "no-ground", "inside"])
def test_a_figure_is_planned_as_its_joints_framed_as_large_as_it_draws_them(options):
    positions, parents, colors = straight_walk(40)
    view = plan_view(positions, parents, colors, None, options)
    same_view(frame_points(positions, view.radii, options), view)


def test_points_framed_are_refused_in_words_before_anything_is_drawn():
    positions = walker(4, 21)[0]
    radii = np.zeros(21)
    bad_points = positions.copy()
    bad_points[2, 5, 1] = np.inf
    for points, sizes, options, words in [
            (positions[:, :, :2], radii, RenderOptions(), "positions must be"),
            (positions[:0], radii, RenderOptions(), "F >= 1"),
            (positions, radii[:20], RenderOptions(), r"radii must be \(21,\)"),
            (positions, np.full(21, np.nan), RenderOptions(), "finite"),
            (bad_points, radii, RenderOptions(), "NaN or infinity"),
            (positions, radii, RenderOptions(root=21, follow=True), "root joint 21"),
            (positions, radii, RenderOptions(size=(0, 5)), "picture width 0 px")]:
        with pytest.raises(RenderError, match=words):
            frame_points(points, sizes, options)


def creature():
    return read_model(creature_model(), file="creature.md"), creature_motions()["walk"]


def test_the_renderers_are_one_frame_loop_over_layers():
    assert issubclass(FigureRenderer, Renderer) and issubclass(MeshRenderer, Renderer)
    assert not issubclass(MeshRenderer, FigureRenderer)
    with FigureRenderer(*walker(3, 21), options=RenderOptions(size=SIZE)) as stick:
        assert [type(layer) for layer in stick.layers] == [StickLayer, Floor]
        assert stick._static_meshes == list(stick.layers[1].meshes)
    model, motion = creature()
    options = RenderOptions(size=SIZE, azimuth=MODEL_AZIMUTH)
    with model_renderer(motion, model, None, options, bones=True, warn=None) as mesh:
        assert [type(layer) for layer in mesh.layers] == [SkinnedMesh, Floor, Overlay]
        over = mesh.layers[2]
        assert isinstance(over.layer, StickLayer) and over.meshes == over.layer.meshes  # the stick figure's own
        background = mesh.scene.bg_color.copy()
        mesh.render(1)
        # Its pass over the picture leaves the scene as it found it: only its own meshes hidden.
        assert [m.is_visible for m in mesh.scene.meshes if m not in over.meshes] == [True, True]
        assert not any(m.is_visible for m in over.meshes)
        assert np.array_equal(mesh.scene.bg_color, background)


def test_a_mesh_is_framed_by_its_boxes_corners_and_the_figure_over_it_without_a_figure_of_its_own():
    model, motion = creature()
    options = RenderOptions(size=SIZE, azimuth=MODEL_AZIMUTH, follow=True)
    with model_renderer(motion, model, None, options, bones=True, warn=None) as r:
        points = framed_points(r.skin, r.matrices, r.positions[:, 0], r.overlaid.positions)
        assert np.array_equal(points, r.positions)
        assert points.shape[1] == 1 + 8 + len(r.overlaid.parents)        # the root, the box, the joints
        same_view(frame_points(points, np.zeros(points.shape[1]), dataclasses.replace(options, root=0)),
                  r.fitted_view)


#: What a module of preview/render/ may read of another object that starts with an underscore:
#: a named tuple's own public method.
PUBLIC_UNDERSCORED = {"_replace"}


def test_no_render_module_but_compat_reads_another_objects_private_names():
    """Layers reach each other and pyrender through public names only; what must reach into pyrender's
    or PyOpenGL's privates is one function of compat.py (test_compat)."""
    found = []
    for path in sorted((ROOT / "preview" / "render").glob("*.py")):
        if path.name == "compat.py":
            continue
        for node in ast.walk(ast.parse(path.read_text("utf-8"))):
            if (isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")
                    and node.attr not in PUBLIC_UNDERSCORED
                    and not (isinstance(node.value, ast.Name) and node.value.id == "self")):
                found.append(f"{path.relative_to(ROOT)}:{node.lineno}: {ast.unparse(node)}")
    assert not found, "private names of other objects read in preview/render/:\n" + "\n".join(found)
