"""Stick-figure geometry: counts, where the vertices are, in-place updates, the ground."""

import numpy as np
import pytest

from preview.view.figure import (
    BONE_WAIST,
    VERTEX,
    StickFigure,
    bone_template,
    bone_transforms,
    default_radii,
    figure_size,
    sphere_template,
)
from preview.view.ground import ground_grid, ground_y, nice_step
from support.synthetic import walker


def chain(frames=4, joints=5, seed=0):
    """A random-walk chain of joints, each the parent of the next."""
    rng = np.random.default_rng(seed)
    steps = rng.normal(size=(frames, joints, 3)) * 0.2
    steps[:, 0] = 0.0
    positions = np.cumsum(steps, axis=1) + np.array([0.0, 1.0, 0.0])
    parents = np.arange(joints) - 1
    colors = rng.random((joints, 3))
    return positions, parents, colors


def test_templates_have_expected_sizes_and_unit_normals():
    v, n, f = sphere_template(1)
    assert v.shape == (42, 3) and f.shape == (80, 3)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0)
    np.testing.assert_allclose(n, v)
    v, n, f = bone_template()
    assert v.shape == (24, 3) and n.shape == (24, 3) and f.shape == (8, 3)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0)


def test_bone_template_faces_point_outwards():
    v, n, f = bone_template()
    tri = v[f]                                               # (8, 3, 3)
    geometric = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    centre = np.array([0.0, BONE_WAIST, 0.0])                 # inside the octahedron
    outward = tri.mean(axis=1) - centre
    assert np.all(np.einsum("ij,ij->i", geometric, outward) > 0), "winding must be counter-clockwise from outside"
    assert np.all(np.einsum("ij,ij->i", n[f[:, 0]], outward) > 0)
    assert v[:, 1].min() == 0.0 and v[:, 1].max() == 1.0


def test_vertex_and_triangle_counts_per_joint_and_bone():
    positions, parents, colors = chain(joints=6)
    fig = StickFigure(positions, parents, colors, sphere_subdivisions=1)
    bones = 5
    assert fig.vertices.dtype == VERTEX
    assert len(fig.vertices) == 6 * 42 + bones * 24
    assert len(fig.faces) == 6 * 80 + bones * 8
    assert fig.faces.max() < len(fig.vertices)
    with_shadow = StickFigure(positions, parents, colors, sphere_subdivisions=0, shadow_y=0.0)
    assert len(with_shadow.vertices) == 2 * (6 * 12 + bones * 24)
    assert len(with_shadow.faces) == 2 * (6 * 20 + bones * 8)


def test_bone_vertices_lie_between_parent_and_child():
    positions, parents, colors = chain(frames=3, joints=7)
    fig = StickFigure(positions, parents, colors)
    for frame in range(3):
        fig.update(frame)
        p = positions[frame]
        pos = fig.vertices["position"][fig.bone_vertices].reshape(len(fig.bones), -1, 3)
        for k, child in enumerate(fig.bones):
            head, tail = p[parents[child]], p[child]
            axis = tail - head
            length = np.linalg.norm(axis)
            rel = pos[k] - head
            along = rel @ axis / length
            radial = np.linalg.norm(rel - np.outer(along, axis / length), axis=1)
            assert along.min() >= -1e-5 and along.max() <= length + 1e-5
            # the widest point is the waist; nothing sticks out further
            assert radial.max() <= fig.radii[child] * 1.0001 + 1e-7
            # the head and tail vertices sit on the joints
            assert np.min(np.linalg.norm(pos[k] - head, axis=1)) < 1e-5
            assert np.min(np.linalg.norm(pos[k] - tail, axis=1)) < 1e-5


def test_joint_spheres_are_centred_on_joints_with_their_radius():
    positions, parents, colors = chain()
    radii = np.array([0.05, np.nan, 0.02, np.nan, 0.03])
    fig = StickFigure(positions, parents, colors, radii=radii)
    fig.update(2)
    pos = fig.vertices["position"][fig.joint_vertices].reshape(5, -1, 3)
    dist = np.linalg.norm(pos - positions[2][:, None, :], axis=2)
    np.testing.assert_allclose(dist, np.broadcast_to(fig.radii[:, None], dist.shape), rtol=1e-5)
    assert fig.radii[0] == 0.05 and fig.radii[2] == 0.02
    assert np.isfinite(fig.radii).all() and (fig.radii > 0).all()


def test_colours_follow_bones():
    positions, parents, colors = chain()
    fig = StickFigure(positions, parents, colors)
    bone_rgba = fig.vertices["color"][fig.bone_vertices].reshape(len(fig.bones), -1, 4)
    np.testing.assert_allclose(bone_rgba[:, 0, :3], colors[fig.bones], rtol=1e-6)
    joint_rgba = fig.vertices["color"][fig.joint_vertices].reshape(5, -1, 4)
    np.testing.assert_allclose(joint_rgba[:, 0, :3], colors, rtol=1e-6)


def test_update_writes_in_place():
    positions, parents, colors = walker(20, 60)
    fig = StickFigure(positions, parents, colors, shadow_y=0.0)
    address = fig.vertices.ctypes.data
    before = fig.vertices.copy()
    returned = fig.update(10)
    assert returned is fig.vertices and fig.vertices.ctypes.data == address
    assert not np.array_equal(before["position"], fig.vertices["position"])
    np.testing.assert_array_equal(before["color"], fig.vertices["color"])   # colours never move


def test_update_is_a_function_of_the_frame_alone():
    positions, parents, colors = walker(10, 30)
    fig = StickFigure(positions, parents, colors)
    first = fig.update(3).copy()
    fig.update(7)
    np.testing.assert_array_equal(fig.update(3), first)


def test_bone_normals_are_unit_and_face_outwards():
    positions, parents, colors = walker(5, 21)
    fig = StickFigure(positions, parents, colors)
    fig.update(4)
    n = fig.vertices["normal"][fig.bone_vertices]
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, rtol=1e-5)
    pos = fig.vertices["position"][fig.bone_vertices].reshape(len(fig.bones), -1, 3)
    centre = pos.mean(axis=1, keepdims=True)
    faces = pos.reshape(len(fig.bones), -1, 3, 3).mean(axis=2)               # face centres
    nf = n.reshape(len(fig.bones), -1, 3, 3)[:, :, 0]
    assert np.all(np.einsum("kfi,kfi->kf", nf, faces - centre) > 0)


def test_zero_length_bone_collapses_onto_its_joint():
    positions, parents, colors = chain(joints=4)
    positions[:, 2] = positions[:, 1]                        # a socket bone sitting on its parent
    fig = StickFigure(positions, parents, colors)
    pos = fig.vertices["position"][fig.bone_vertices].reshape(3, -1, 3)
    k = list(fig.bones).index(2)
    np.testing.assert_allclose(pos[k], np.broadcast_to(positions[0, 1], pos[k].shape), atol=1e-6)
    assert np.isfinite(fig.vertices["normal"]).all()


def test_roll_does_not_flip_between_close_poses():
    head = np.zeros((1, 3))
    tail = np.array([[0.3, 0.9, 0.1]])
    t0, _ = bone_transforms(head, tail, np.array([0.05]))
    t1, _ = bone_transforms(head, tail + 1e-4, np.array([0.05]))
    assert np.abs(t1 - t0).max() < 1e-3
    # a bone along the roll reference still gets a proper frame
    t, nt = bone_transforms(head, np.array([[0.0, 0.0, -1.0]]), np.array([0.05]))
    assert np.isfinite(t).all() and np.isfinite(nt).all()
    assert abs(np.linalg.det(t[0])) > 0


def test_shadow_is_the_figure_flattened():
    positions, parents, colors = chain()
    fig = StickFigure(positions, parents, colors, shadow_y=-0.25)
    fig.update(1)
    v = fig.vertices["position"]
    figure, shadow = v[: fig.bone_vertices.stop], v[fig.shadow_vertices]
    np.testing.assert_array_equal(shadow[:, [0, 2]], figure[:, [0, 2]])
    assert np.all(shadow[:, 1] == np.float32(-0.25))
    assert np.all(fig.vertices["normal"][fig.shadow_vertices] == (0, 1, 0))


def test_default_radii_scale_with_the_figure():
    positions, parents, colors = walker(5, 21)
    small = default_radii(positions * 0.1, parents)
    large = default_radii(positions, parents)
    np.testing.assert_allclose(small * 10, large, rtol=1e-9, atol=1e-12)
    assert 0.01 < large.max() < 0.06                       # a few centimetres on a 1.7 m figure
    assert figure_size(positions) == pytest.approx(figure_size(positions + 5.0))


def test_a_lone_joint_is_still_drawn():
    positions = np.array([[[0.0, 1.0, 0.0]]])
    fig = StickFigure(positions, np.array([-1]), np.array([[1.0, 0.0, 0.0]]))
    assert fig.radii[0] > 0 and len(fig.bones) == 0
    assert len(fig.vertices) == fig.vertices_per_joint


def test_ground_lies_under_the_lowest_point_and_covers_the_motion():
    positions, parents, colors = walker(60, 21)
    radii = default_radii(positions, parents)
    height = ground_y(positions, radii)
    assert height == pytest.approx((positions[..., 1] - radii).min())
    ground = ground_grid(positions, height, margin=0.5)
    p = ground.vertices["position"]
    assert np.all(p[:, 1] == np.float32(height))
    lo, hi = positions[..., [0, 2]].reshape(-1, 2).min(0), positions[..., [0, 2]].reshape(-1, 2).max(0)
    assert np.all(p[:, [0, 2]].min(0) <= lo - 0.5 + 1e-6) and np.all(p[:, [0, 2]].max(0) >= hi + 0.5 - 1e-6)
    tri = p[ground.faces]
    up = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])[:, 1]
    assert np.all(up > 0), "ground faces must face up so back-face culling keeps them"


def test_ground_tiles_sit_on_world_multiples_of_the_tile():
    positions, parents, colors = walker(30, 21)
    ground = ground_grid(positions, 0.0, tile=0.25)
    # one texture repeat is two tiles; corners fall on tile boundaries
    np.testing.assert_allclose(ground.uv * 2 * ground.tile, ground.vertices["position"][:, [0, 2]], rtol=1e-6)
    corners_in_tiles = ground.vertices["position"][:, [0, 2]] / ground.tile
    np.testing.assert_allclose(corners_in_tiles, np.round(corners_in_tiles), atol=1e-4)
    tex = ground.texture
    half = tex.shape[0] // 2
    assert tex.shape[0] == tex.shape[1] and tex.dtype == np.uint8
    assert len(np.unique(tex.reshape(-1, 3), axis=0)) == 2              # a checkerboard
    np.testing.assert_array_equal(tex[:half, :half], tex[half:, half:])
    assert not np.array_equal(tex[:half, :half], tex[:half, half:])


def test_nice_step():
    assert nice_step(0.43) == 0.25
    assert nice_step(1.0) == 1.0
    assert nice_step(7.0) == 5.0
    assert nice_step(0.021) == 0.02


def test_bad_positions_shape_is_refused():
    positions, parents, colors = chain()
    with pytest.raises(ValueError):
        StickFigure(positions[:, :3], parents, colors)
