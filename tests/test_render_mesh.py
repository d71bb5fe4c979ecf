"""The skinned mesh in pixels: where its vertices project, how it moves with a bone, the figure over it."""

import dataclasses
import json

import numpy as np
import pytest

from conftest import assert_one_line_error, run_main
from preview.model.read import read_model
from preview.mot.write import write_mot
from preview.posing.pose import joint_positions, local_matrices, world_matrices
from preview.posing.skin import Skin, posed_skin_matrices, skin_vertices
from preview.render.mesh import MeshRenderer
from preview.render.motion import drawn_figure, model_renderer
from preview.view.options import RenderOptions
from preview.view.plan import SHADOW_COLOR
from support.creature import creature_model, creature_motions
from support.projection import perspective, project

SIZE = (160, 160)
BACKGROUND = np.round(np.asarray(RenderOptions().background) * 255)


def figure_mask(img):
    return np.abs(img.astype(int) - BACKGROUND).max(axis=2) > 10


TAIL = ("5", "6", "7")          # the creature's tail1..3 (MDB bones 5, 6, 7)


def creature_skin():
    """The project's synthetic creature read back from its MD: (skeleton, skin, model)."""
    model = read_model(creature_model(), file="creature.md")
    return model.skeleton, Skin.from_meshes(model.meshes, len(model.skeleton)), model


def tail_bent(skeleton, angle=np.pi / 2):
    """Two frames: the rest pose, then the tail's base turned by ``angle`` about Y."""
    pose = np.repeat(np.asarray(skeleton.rest)[None], 2, axis=0)
    pose[1, skeleton.names.index(TAIL[0]), 4] = angle
    return world_matrices(local_matrices(pose), skeleton.parents)


def pixels_of(points, renderer, frame=0):
    """Where world points (n, 3) land in the picture: (n, 2) column, row."""
    view = renderer.view
    projection = perspective(view.yfov, view.width / view.height, view.znear, view.zfar)
    ndc = project(points, view.poses[min(frame, len(view.poses) - 1)], projection)
    return np.column_stack([(ndc[:, 0] + 1) / 2 * view.width, (1 - ndc[:, 1]) / 2 * view.height])


def near(mask, xy, radius=2):
    """Is some pixel of ``mask`` within ``radius`` of each point (n, 2)?"""
    ys, xs = np.nonzero(mask)
    d = np.hypot(xs[None, :] - xy[:, :1], ys[None, :] - xy[:, 1:])
    return d.min(axis=1) <= radius


def dilate(mask, radius):
    out = mask.copy()
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            out |= np.roll(np.roll(mask, dy, axis=0), dx, axis=1)
    return out


def stamp(shape, xy, radius):
    """A mask of discs of ``radius`` pixels around points (n, 2)."""
    mask = np.zeros(shape, bool)
    cols, rows = np.round(xy).astype(int).T
    inside = (rows >= 0) & (rows < shape[0]) & (cols >= 0) & (cols < shape[1])
    mask[rows[inside], cols[inside]] = True
    return dilate(mask, radius)


def raster(xy, triangles, shape):
    """Pixels (by their centres) inside any of the projected triangles: xy (V, 2), triangles (T, 3)."""
    mask = np.zeros(shape, bool)
    for a, b, c in xy[triangles]:
        lo = np.maximum(np.floor(np.minimum(np.minimum(a, b), c)).astype(int), 0)
        hi = np.minimum(np.ceil(np.maximum(np.maximum(a, b), c)).astype(int), (shape[1] - 1, shape[0] - 1))
        if np.any(hi < lo):
            continue
        px, py = np.meshgrid(np.arange(lo[0], hi[0] + 1) + 0.5, np.arange(lo[1], hi[1] + 1) + 0.5)
        area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        if area == 0:
            continue
        w0 = ((b[0] - px) * (c[1] - py) - (b[1] - py) * (c[0] - px)) / area
        w1 = ((c[0] - px) * (a[1] - py) - (c[1] - py) * (a[0] - px)) / area
        inside = (w0 >= 0) & (w1 >= 0) & (w0 + w1 <= 1)
        mask[lo[1]:hi[1] + 1, lo[0]:hi[0] + 1] |= inside
    return mask


def test_mesh_pixels_are_where_its_vertices_project():
    skeleton, skin, _ = creature_skin()
    world = tail_bent(skeleton)
    matrices, _ = posed_skin_matrices(world, skeleton)
    options = RenderOptions(size=SIZE, azimuth=-70, ground=False)
    with MeshRenderer(skin, matrices, options) as r:
        assert r.two_sided                                   # the creature's tubes are open at their ends
        img = r.render(0)
        xy = pixels_of(skin_vertices(skin, matrices[0]), r)
    mask = figure_mask(img)
    assert mask.sum() > 500
    # The drawn pixels are the projected triangles, to within a pixel at their edges.
    expected = raster(xy, skin.triangles, mask.shape)
    assert (mask & ~dilate(expected, 1)).sum() == 0
    assert (expected & ~dilate(mask, 1)).sum() == 0
    assert (mask ^ expected).sum() < 0.15 * mask.sum()
    # The fitted camera keeps the mesh inside the picture.
    assert not (mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any())


def test_mesh_moves_with_its_bone_and_nowhere_else():
    skeleton, skin, _ = creature_skin()
    world = tail_bent(skeleton)
    matrices, _ = posed_skin_matrices(world, skeleton)
    tail_bones = [skeleton.names.index(n) for n in TAIL]
    tail = (np.isin(skin.joints, tail_bones) & (skin.weights > 0)).any(axis=1)        # what turning tail1 moves
    options = RenderOptions(size=SIZE, azimuth=-70, elevation=60, ground=False)
    with MeshRenderer(skin, matrices, options) as r:
        before, after = figure_mask(r.render(0)), figure_mask(r.render(1))
        tail_before = pixels_of(skin_vertices(skin, matrices[0])[tail], r)
        tail_after = pixels_of(skin_vertices(skin, matrices[1])[tail], r)
    changed = before ^ after
    assert changed.sum() > 50
    # What changed is the tail: where it was and where it is now; the body stayed put.
    tail_region = stamp(changed.shape, np.concatenate([tail_before, tail_after]), 4)
    assert (changed & ~tail_region).sum() <= 0.02 * changed.sum()
    assert near(after, tail_after).mean() > 0.99 and near(before, tail_before).mean() > 0.99
    # The bent tail points along +X or -X of the world now: it sits somewhere it did not before.
    assert (after & ~dilate(before, 2)).sum() > 20


def test_shadow_and_bones_overlay():
    skeleton, skin, _ = creature_skin()
    world = tail_bent(skeleton)
    matrices, _ = posed_skin_matrices(world, skeleton)
    # Unsmoothed: the test tells the overlay and the shadow apart from the plain mesh by the pixels that
    # change, and smoothing (whose box follows what is drawn) would change edge pixels of the mesh too.
    options = RenderOptions(size=SIZE, azimuth=-70, antialias="none")
    positions = joint_positions(world)
    with MeshRenderer(skin, matrices, options, root=positions[:, 0]) as plain:
        mesh_only = plain.render(0)
        programs = plain.program_count
        for f in (1, 0, 1):
            plain.render(f)
        assert plain.program_count == programs
    with MeshRenderer(skin, matrices, options, root=positions[:, 0],
                      figure=drawn_figure(positions, skeleton)) as boned:
        with_bones = boned.render(0)
        joints = pixels_of(positions[0], boned)
        along = np.linspace(0, 1, 20)[:, None, None]
        p = positions[0]
        has_parent = skeleton.parents >= 0
        segments = pixels_of((p[skeleton.parents[has_parent]] * (1 - along) + p[has_parent] * along).reshape(-1, 3),
                             boned)
    differs = np.abs(with_bones.astype(int) - mesh_only).max(axis=2) > 10
    # The figure shows over the mesh at its joints, inside the body, and the rest of the picture is the same.
    assert near(differs, joints, radius=1).mean() > 0.9
    assert (differs & ~stamp(differs.shape, segments, 4)).sum() == 0
    # The shadow: the mesh flattened onto the floor, darker than the floor, where the flattened vertices project.
    with MeshRenderer(skin, matrices, dataclasses.replace(options, shadow=False), root=positions[:, 0]) as r:
        no_shadow = r.render(0)
        flat = skin_vertices(skin, matrices[0])
        flat[:, 1] = r.view.ground_y
        under = pixels_of(flat, r)
    shadow = np.abs(mesh_only.astype(int) - no_shadow).max(axis=2) > 10
    assert shadow.sum() > 100
    assert (mesh_only[shadow].astype(int).sum(axis=1) < no_shadow[shadow].astype(int).sum(axis=1)).all()
    assert (shadow & ~dilate(raster(under, skin.triangles, shadow.shape), 1)).sum() == 0


def test_the_shadow_of_an_open_mesh_has_no_cracks_at_its_joints():
    # The creature's open tubes, bent at their joints by the walk: the upper half of a bent open tube does
    # not cover its whole outline from above, so a shadow of only the triangles that face up shows hairline
    # cracks where the tubes bend. Every pixel the flattened mesh covers is shadow, unless the mesh is in front.
    model = read_model(creature_model(), file="creature.md")
    options = RenderOptions(size=(320, 320), azimuth=45, elevation=25, antialias="none")
    with model_renderer(creature_motions()["walk"], model, [0, 7], options, warn=None) as r:
        assert r.two_sided
        for frame in (0, 1):
            img = r.render(frame)
            skinned = skin_vertices(r.skin, r.matrices[frame])
            mesh = raster(pixels_of(skinned, r, frame), r.skin.triangles, img.shape[:2])
            flat = skinned.copy()
            flat[:, 1] = r.view.ground_y
            under = raster(pixels_of(flat, r, frame), r.skin.triangles, img.shape[:2])
            shadow = np.abs(img.astype(int) - np.round(np.asarray(SHADOW_COLOR) * 255)).max(axis=2) <= 2
            inner = under & ~dilate(~under, 1)                   # a pixel in from the outline's edge
            missing = inner & ~dilate(mesh, 1) & ~shadow
            assert inner.sum() > 1000 and missing.sum() == 0, f"frame {frame}: {missing.sum()} pixels"


def test_a_texture_is_drawn_on_its_meshes_the_right_way_up():
    # Top half red, bottom half blue: a triangle facing the camera shows the colour at its UVs' v (down from
    # the image's top row), the legs (texture 1, none given) keep their vertex colours.
    model = read_model(creature_model(), file="creature.md")
    image = np.zeros((8, 8, 4), np.uint8)
    image[..., 3], image[:4, :, 0], image[4:, :, 2] = 255, 255, 255
    options = RenderOptions(size=(240, 240), azimuth=45, elevation=25, antialias="none", ground=False)
    walk = creature_motions()["walk"]
    with model_renderer(walk, model, [0], options, warn=None) as r:
        plain = r.render(0)
    with model_renderer(walk, model, [0], options, warn=None, textures={0: image}) as r:
        img = r.render(0)
        body = model.meshes[0]
        skinned = skin_vertices(r.skin, r.matrices[0])[:len(body.positions)]
        centres = skinned[body.triangles].mean(axis=1)
        xy = np.round(pixels_of(centres, r)).astype(int).clip(0, 239)
        eye = r.view.poses[0][:3, 3]
    corners = skinned[body.triangles]
    facing = np.einsum("ij,ij->i", np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]),
                       eye - centres) > 0
    v = body.uvs[body.triangles].mean(axis=1)[:, 1] % 1
    clear = facing & (np.abs(v - 0.5) > 0.1) & (v > 0.1) & (v < 0.9)      # away from the colours' border
    seen = img[xy[:, 1], xy[:, 0]].astype(int)
    red, blue = seen[:, 0] > seen[:, 2] + 30, seen[:, 2] > seen[:, 0] + 30
    right, wrong = (red & (v < 0.5)) | (blue & (v > 0.5)), (red & (v > 0.5)) | (blue & (v < 0.5))
    assert clear.sum() > 50 and right[clear].mean() > 0.7 and wrong[clear].mean() < 0.2
    legs = figure_mask(plain) & (np.abs(img.astype(int) - plain).max(axis=2) == 0)
    assert legs.sum() > 500                     # what the image does not cover is drawn as before
    before = plain[xy[:, 1], xy[:, 0]].astype(int)
    assert (np.abs(seen - before).max(axis=1) > 30)[clear].mean() > 0.7     # the body's colours are the image's


def test_render_texture_errors_are_one_line_and_write_nothing(tmp_path):
    md, mot = write_inputs(tmp_path)
    text = tmp_path / "notes.txt"
    text.write_text("not an image")
    out = tmp_path / "walk.gif"
    assert_one_line_error(run_main(mot, "--model", md, "--texture", f"0={text}", "-o", out), str(text), "image")
    assert_one_line_error(run_main(mot, "--skeleton", md, "--texture", f"0={text}", "-o", out), "needs --model")
    assert not out.exists()


def test_model_renderer_poses_a_read_model(tmp_path):
    model = read_model(creature_model(), file="creature.md")
    with model_renderer(creature_motions()["walk"], model, [0, 10], RenderOptions(size=SIZE, ground=False),
                        warn=None) as r:
        a, b = figure_mask(r.render(0)), figure_mask(r.render(1))
    assert a.sum() > 300 and (a ^ b).sum() > 30          # the legs swing between frames 0 and 10


def write_inputs(tmp_path):
    md = tmp_path / "creature.md"
    md.write_bytes(creature_model())
    mot = tmp_path / "walk.mot"
    mot.write_bytes(write_mot(creature_motions()["walk"]))
    return md, mot


def test_render_model_through_the_command_line(tmp_path):
    from PIL import Image

    md, mot = write_inputs(tmp_path)
    out = tmp_path / "walk.gif"
    proc = run_main(mot, "--model", md, "--bones", "-o", out, "--size", "96x96", "--end", "7")
    assert proc.returncode == 0, proc.stderr
    assert "wrote" in proc.stderr and "warning" not in proc.stderr
    with Image.open(out) as gif:
        assert gif.n_frames == 8 and gif.size == (96, 96)


def test_bones_without_a_model_and_a_broken_model_are_one_line_errors(tmp_path):
    md, mot = write_inputs(tmp_path)
    skeleton = tmp_path / "bones.json"
    skeleton.write_text(json.dumps(creature_skin()[0].to_json()))
    proc = run_main(mot, "--skeleton", skeleton, "--bones", "-o", tmp_path / "a.gif")
    assert proc.returncode == 2 and "--bones" in proc.stderr and len(proc.stderr.splitlines()) == 1
    broken = tmp_path / "broken.md"
    broken.write_bytes(md.read_bytes()[:40])
    proc = run_main(mot, "--model", broken, "-o", tmp_path / "b.gif")
    assert proc.returncode == 2 and "broken.md" in proc.stderr and len(proc.stderr.splitlines()) == 1
    assert not (tmp_path / "b.gif").exists()


def test_another_skeleton_drives_the_model_and_missing_bones_are_named(tmp_path):
    md, mot = write_inputs(tmp_path)
    doc = creature_skin()[0].to_json()
    doc["bones"] = [b for b in doc["bones"] if b["name"] != "7"]             # the tail's tip: no bone for .mot 7
    skeleton = tmp_path / "bones.json"
    skeleton.write_text(json.dumps(doc))
    proc = run_main(mot, "--model", md, "--skeleton", skeleton, "-o", tmp_path / "s.png", "--size", "64x64",
                    "--end", "0")
    assert proc.returncode == 0, proc.stderr
    assert "no bone with .mot index 7 of the model's bones" in proc.stderr


def test_check_records_the_model_and_renders_the_same_way(tmp_path):
    md, mot = write_inputs(tmp_path)
    golden = tmp_path / "golden"
    proc = run_main("check", mot, "--model", md, "--bones", "--golden", golden, "--update", "--size", "64x64",
                    "--frames", "0,4")
    assert proc.returncode == 0, proc.stderr
    meta = json.loads((golden / "golden.json").read_text())
    assert meta["model"] == {"file": "creature.md", "entry": None, "bones": True}
    assert run_main("check", mot, "--model", md, "--golden", golden).returncode == 0   # --bones from the set
    proc = run_main("check", mot, "--skeleton", md, "--golden", golden)
    assert proc.returncode == 2 and "--model" in proc.stderr
    proc = run_main("check", mot, "--model", md, "--bones", "--golden", golden)
    assert proc.returncode == 2 and "--bones" in proc.stderr
    proc = run_main("check", mot, "--model", md, "--entry", "0", "--golden", golden)
    assert proc.returncode == 2 and "without --entry" in proc.stderr


def test_a_closed_mesh_looks_the_same_with_its_back_faces_culled():
    from types import SimpleNamespace

    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=2)
    ball = SimpleNamespace(positions=np.asarray(sphere.vertices) * (1.0, 0.6, 0.8), triangles=sphere.faces,
                           colors=None, joints=None, weights=None, texture=0)
    skin = Skin.from_meshes([ball], 1)
    turn = np.eye(4)[None].repeat(2, axis=0)
    turn[1, :3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]                  # a quarter turn about Y
    pictures = []
    for two_sided in (None, True):
        with MeshRenderer(skin, turn[:, None], RenderOptions(size=SIZE), two_sided=two_sided) as r:
            assert r.two_sided == (two_sided is True)                      # closed: culled by default
            pictures.append([r.render(0), r.render(1)])
    np.testing.assert_array_equal(pictures[0], pictures[1])
    assert figure_mask(pictures[0][0]).sum() > 1000


@pytest.mark.parametrize("bad", [np.zeros((2, 3, 4, 4)), np.full((1, 21, 4, 4), np.nan)])
def test_bad_matrices_are_refused_before_any_gl(bad):
    from preview.errors import RenderError

    _, skin, _ = creature_skin()
    with pytest.raises(RenderError):
        MeshRenderer(skin, bad, RenderOptions(size=SIZE))
