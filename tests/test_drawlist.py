"""The replayed forward pass (preview.render.drawlist) draws what pyrender's own pass draws, bit for bit."""

import numpy as np
import pytest

from preview.render.drawlist import DrawList
from preview.render.stick import FigureRenderer
from preview.view.options import RenderOptions
from support.synthetic import walker

SIZE = (96, 80)


def pyrender_pass(renderer):
    """The picture pyrender's own forward pass draws of the scene as it stands now."""
    context = renderer._gl
    context.platform.make_current()
    pixels = context.renderer.render(renderer.scene, context.flags)
    # pyrender's pass set uniforms and state behind the list's back (the model matrix of the
    # last node it drew, say): the list must set everything again.
    context._draw_list._held.clear()
    return pixels


@pytest.mark.parametrize("options", [
    RenderOptions(size=SIZE, antialias="none"),
    RenderOptions(size=SIZE, antialias="none", follow=False),                            # the camera stands
    RenderOptions(size=SIZE, antialias="none", follow=True, azimuth=60, elevation=40),   # the camera moves
    RenderOptions(size=SIZE, antialias="msaa"),
    RenderOptions(size=SIZE, antialias="none", ground=False),
])
def test_replayed_frames_are_pyrenders_frames(options):
    positions, parents, colors = walker(24, 21, speed=3.0)
    with FigureRenderer(positions, parents, colors, options=options) as renderer:
        assert isinstance(renderer._gl._draw_list, DrawList)       # made by the first frame
        for frame in (1, 5, 23, 0, 12):
            replayed = renderer.render(frame)
            assert np.array_equal(replayed, pyrender_pass(renderer)), frame
            # Not a blank picture that both passes would agree on.
            assert len(np.unique(replayed.reshape(-1, 3), axis=0)) > 20
        # A camera that stands still over a single-sampled floor starts the third frame on from the
        # backdrop (the floor drawn once): those frames above are pyrender's too.
        started = renderer._gl._draw_list.backdrop_frames
        if options.ground and len(renderer.view.poses) == 1 and options.antialias != "msaa":
            assert started == 3
        else:
            assert started == 0


def test_the_backdrop_is_drawn_again_when_what_it_holds_changes():
    positions, parents, colors = walker(8, 21, speed=3.0)
    options = RenderOptions(size=SIZE, antialias="none", follow=False)
    with FigureRenderer(positions, parents, colors, options=options) as r:
        for frame in range(4):
            r.render(frame)
        draw_list = r._gl._draw_list
        assert draw_list.backdrop_frames == 2
        # The background colour, the camera and the floor's own pose each make a new backdrop:
        # two full passes, then copies again; every picture is pyrender's.
        changes = [lambda: setattr(r.scene, "bg_color", np.array([0.2, 0.3, 0.4, 1.0])),
                   lambda: r.scene.set_pose(r._camera_node, r.view.poses[0] @ _shifted(0.05)),
                   lambda: r.scene.set_pose(next(iter(r.scene.get_nodes(obj=r._static_meshes[0]))), _shifted(0.01))]
        for change in changes:
            change()
            before = draw_list.backdrop_frames
            for frame in range(4, 8):
                assert np.array_equal(r.render(frame), pyrender_pass(r)), frame
            assert draw_list.backdrop_frames == before + 2


def _shifted(y):
    pose = np.eye(4)
    pose[1, 3] = y
    return pose


def test_replay_follows_visibility_and_background():
    positions, parents, colors = walker(4, 21)
    with FigureRenderer(positions, parents, colors, options=RenderOptions(size=SIZE, antialias="none")) as r:
        meshes = list(r.scene.meshes)
        shown = r.render(1)
        for mesh in meshes:
            mesh.is_visible = False
        r.scene.bg_color = np.array([0.0, 0.5, 0.25, 1.0])
        empty = r.render(1)
        assert np.array_equal(empty, pyrender_pass(r))
        assert (empty == np.round(np.array([0.0, 0.5, 0.25]) * 255)).all()
        for mesh in meshes:
            mesh.is_visible = True
        r.scene.bg_color = np.array([*r.options.background, 1.0])
        assert np.array_equal(r.render(1), shown)


def test_a_changed_scene_gets_a_new_list():
    positions, parents, colors = walker(4, 21)
    with FigureRenderer(positions, parents, colors, options=RenderOptions(size=SIZE, antialias="none")) as r:
        before = r._gl._draw_list
        r.render(1)
        assert r._gl._draw_list is before                  # the same scene: the same list
        pyrender = r._pyrender
        extra = pyrender.Mesh.from_points(np.zeros((1, 3)), colors=np.ones((1, 3)))
        r.scene.add(extra)
        picture = r.render(2)                               # pyrender draws it (and uploads the new mesh)
        assert r._gl._draw_list is not before and r._gl._draw_list.matches(r.scene)
        assert np.array_equal(r.render(2), picture)         # and the new list draws the same
