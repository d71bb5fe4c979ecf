"""Skinning numerics, checked against per-vertex loops written out here, not against the vectorised code."""

from types import SimpleNamespace

import numpy as np
import pytest

from preview.model.read import read_model
from preview.posing.pose import local_matrices, world_matrices
from preview.posing.posed import motion_pose
from preview.posing.skin import (
    ROOT,
    Skin,
    bind_matrices,
    box_corners,
    joint_map,
    posed_skin_matrices,
    skin_matrices,
    skin_vertices,
    skinned_bounds,
    vertex_normals,
)
from preview.skeletons.schema import parse_skeleton
from support.creature import creature_model, creature_motions


def creature():
    """The project's synthetic creature (an MD read back) and its walk."""
    return read_model(creature_model(), file="creature.md"), creature_motions()["walk"]


def mesh(positions, triangles=((0, 1, 2),), joints=None, weights=None, colors=None):
    """A mesh with the attributes preview.model.read.ModelMesh has."""
    return SimpleNamespace(positions=np.asarray(positions, float), triangles=np.asarray(triangles),
                           colors=colors, joints=None if joints is None else np.asarray(joints),
                           weights=None if weights is None else np.asarray(weights, float), texture=0)


def random_world(rng, frames, joints):
    """World matrices with random rotation, translation and (positive) scale."""
    pose = np.zeros((frames, joints, 9))
    pose[..., 0:3] = rng.normal(size=(frames, joints, 3))
    pose[..., 3:6] = rng.uniform(-np.pi, np.pi, size=(frames, joints, 3))
    pose[..., 6:9] = rng.uniform(0.5, 2.0, size=(frames, joints, 3))
    return local_matrices(pose)


def loop_skin(positions, joints, weights, matrices):
    """Blender's linear armature deform, one vertex at a time: the offsets Σ w_k (M_{j_k} v − v) divided by
    the total weight and added to v; a vertex whose total is not above 1e-4 left as it is."""
    out = np.zeros_like(positions)
    for v, p in enumerate(positions):
        total = 0.0
        offset = np.zeros(3)
        for j, w in zip(joints[v], weights[v]):
            if j >= 0 and w > 0:
                offset += w * ((matrices[j] @ np.append(p, 1.0))[:3] - p)
                total += w
        out[v] = p + offset / total if total > 1e-4 else p
    return out


def test_blend_matches_a_per_vertex_loop():
    rng = np.random.default_rng(0)
    V, J = 50, 7
    positions = rng.normal(size=(V, 3))
    joints = rng.integers(-1, J, size=(V, 3))
    weights = rng.uniform(0, 1, size=(V, 3)) * (rng.random((V, 3)) < 0.8)
    weights[joints < 0] = 0
    weights[:5] = 0                           # some vertices carry no weight at all
    skin = Skin.from_meshes([mesh(positions, joints=joints, weights=weights)], J)
    assert skin.unweighted == int((weights.sum(axis=1) == 0).sum())
    world = random_world(rng, 3, J)
    bind = random_world(rng, 1, J)[0]
    matrices = skin_matrices(world, bind)
    got = skin_vertices(skin, matrices)
    assert got.shape == (3, V, 3)
    for f in range(3):
        expect = loop_skin(positions, joints, weights, world[f] @ np.linalg.inv(bind))
        np.testing.assert_allclose(got[f], expect, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(skin_vertices(skin, matrices[1]), got[1])   # one frame alone


def test_a_rigid_mesh_moves_exactly_with_its_bone():
    model, walk = creature()
    skeleton = model.skeleton
    b = skeleton.names.index("9")                         # the left shin (MDB bone 9)
    rng = np.random.default_rng(1)
    positions = rng.normal(size=(20, 3))
    skin = Skin.from_meshes([mesh(positions, joints=np.tile([b, -1, -1], (20, 1)),
                                  weights=np.tile([1.0, 0, 0], (20, 1)))], len(skeleton))
    pose, _ = motion_pose(walk, skeleton, np.arange(0, 40, 4), warn=None)
    world = world_matrices(local_matrices(pose), skeleton.parents)
    matrices, unmapped = posed_skin_matrices(world, skeleton)
    assert unmapped == []
    got = skin_vertices(skin, matrices)
    rest = bind_matrices(skeleton)[b]
    local = (np.linalg.inv(rest) @ np.c_[positions, np.ones(20)].T).T        # in the bone's own frame
    for f in range(10):
        np.testing.assert_allclose(got[f], (world[f, b] @ local.T).T[:, :3], atol=1e-12)
    # The leg swings in this motion, so the check is not about a mesh that stands still.
    assert np.abs(got[0] - got[5]).max() > 0.05


def test_rest_pose_gives_back_the_bind_positions():
    model, _ = creature()
    skin = Skin.from_meshes(model.meshes, len(model.skeleton))
    assert skin.unweighted == 0 and len(model.meshes) == 2
    world = bind_matrices(model.skeleton)[None]
    np.testing.assert_allclose(skin_vertices(skin, skin_matrices(world, bind_matrices(model.skeleton))),
                               np.concatenate([m.positions for m in model.meshes])[None], atol=1e-12)


def test_unweighted_and_weightless_meshes_stay_at_rest():
    rng = np.random.default_rng(2)
    J = 4
    world = random_world(rng, 2, J)
    matrices = skin_matrices(world, np.broadcast_to(np.eye(4), (J, 4, 4)))
    positions = rng.normal(size=(6, 3))
    for m in (mesh(positions), mesh(positions, joints=np.full((6, 3), -1), weights=np.zeros((6, 3)))):
        skin = Skin.from_meshes([m], J)
        assert skin.unweighted == 6
        np.testing.assert_array_equal(skin_vertices(skin, matrices), np.broadcast_to(positions, (2, 6, 3)))
    # Joint 0 moves in this pose, so following it (the old reading) would not pass.
    assert np.abs(matrices[:, ROOT] - np.eye(4)).max() > 0.1


def test_weights_are_divided_by_their_sum():
    positions = np.zeros((4, 3))
    positions[:, 0] = 1.0
    joints = np.array([[0, 1, -1], [0, 1, -1], [1, -1, 0], [1, -1, -1]])
    # -1 slot: its weight counts for nothing; 200/255 alone is the whole of the vertex's weight.
    weights = np.array([[0.5, 0.5, 0], [0.25, 0.25, 0], [1.0, 0.7, 0], [200 / 255, 0, 0]])
    skin = Skin.from_meshes([mesh(positions, joints=joints, weights=weights)], 2)
    world = np.stack([np.eye(4), np.eye(4)])[None].copy()
    world[0, 1, :3, 3] = (0, 2, 0)
    got = skin_vertices(skin, world)[0]
    # Numbers by hand: joint 1 lifts by 2; each vertex moves by 2 × (its share of joint 1's weight).
    np.testing.assert_allclose(got, [[1, 1, 0], [1, 1, 0], [1, 2, 0], [1, 2, 0]], atol=1e-12)
    np.testing.assert_allclose(got, loop_skin(positions, joints, weights, world[0]), atol=1e-12)
    np.testing.assert_allclose(skin.weights.sum(axis=1), 1, atol=1e-12)


def test_meshes_are_joined_with_their_triangles_offset():
    a = mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], colors=np.full((3, 4), 0.5, np.float32))
    b = mesh([[0, 0, 1], [1, 0, 1], [0, 1, 1], [1, 1, 1]], triangles=[(0, 1, 2), (1, 3, 2)])
    skin = Skin.from_meshes([a, b], 1)
    assert skin.vertex_count == 7
    np.testing.assert_array_equal(skin.triangles, [[0, 1, 2], [3, 4, 5], [4, 6, 5]])
    np.testing.assert_allclose(skin.colors, [[0.5] * 3] * 3 + [[1.0] * 3] * 4)


def test_bad_meshes_are_refused():
    with pytest.raises(ValueError, match="outside 0..2"):
        Skin.from_meshes([mesh(np.zeros((3, 3)), triangles=[(0, 1, 3)])], 1)
    with pytest.raises(ValueError, match="joint 5"):
        Skin.from_meshes([mesh(np.zeros((3, 3)), joints=[[5, -1, -1]] * 3, weights=[[1, 0, 0]] * 3)], 2)
    with pytest.raises(ValueError, match="no meshes"):
        Skin.from_meshes([], 1)
    with pytest.raises(ValueError, match="singular"):
        bind = np.stack([np.eye(4), np.diag([1.0, 0.0, 1.0, 1.0])])
        skin_matrices(np.broadcast_to(np.eye(4), (1, 2, 4, 4)), bind)


def loop_normals(positions, triangles):
    normals = np.zeros_like(positions)
    for a, b, c in triangles:
        n = np.cross(positions[b] - positions[a], positions[c] - positions[a])
        for v in (a, b, c):
            normals[v] += n
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return np.where(length > 0, normals / np.where(length > 0, length, 1), 0.0)


def test_vertex_normals_match_a_loop_and_point_outward():
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=2, radius=2.0)
    p, tri = np.asarray(sphere.vertices), np.asarray(sphere.faces)
    got = vertex_normals(p + (1.0, 2.0, 3.0), tri)
    np.testing.assert_allclose(got, loop_normals(p, tri), atol=1e-12)
    # Counter-clockwise seen from outside gives outward normals, close to the sphere's own.
    assert np.einsum("vi,vi->v", got, p / 2.0).min() > 0.99
    model, _ = creature()
    m = model.meshes[0]
    np.testing.assert_allclose(vertex_normals(m.positions, m.triangles), loop_normals(m.positions, m.triangles),
                               atol=1e-12)


def test_vertex_normals_of_many_frames_at_once():
    rng = np.random.default_rng(3)
    p = rng.normal(size=(4, 10, 3))
    tri = rng.integers(0, 10, size=(15, 3))
    got = vertex_normals(p, tri)
    for f in range(4):
        np.testing.assert_allclose(got[f], loop_normals(p[f], tri), atol=1e-12)
    lone = vertex_normals(np.eye(3) * [1, 1, 0] + [0, 0, 0], [(0, 1, 1)])   # degenerate: no area
    np.testing.assert_array_equal(lone, 0.0)


def test_bounds_are_the_extremes_of_every_frame(monkeypatch):
    import preview.posing.skin as skin_module

    rng = np.random.default_rng(4)
    J, V, F = 5, 40, 9
    skin = Skin.from_meshes([mesh(rng.normal(size=(V, 3)), joints=rng.integers(0, J, (V, 3)),
                                  weights=rng.random((V, 3)))], J)
    matrices = random_world(rng, F, J)
    monkeypatch.setattr(skin_module, "CHUNK_VERTICES", 2 * V)     # chunks of 2 frames, the last one short
    bounds = skinned_bounds(skin, matrices)
    full = skin_vertices(skin, matrices)
    np.testing.assert_allclose(bounds[:, 0], full.min(axis=1))
    np.testing.assert_allclose(bounds[:, 1], full.max(axis=1))
    corners = box_corners(bounds)
    assert corners.shape == (F, 8, 3)
    for f in range(F):
        expect = {(x, y, z) for x in bounds[f, :, 0] for y in bounds[f, :, 1] for z in bounds[f, :, 2]}
        assert {tuple(c) for c in corners[f]} == expect


def test_another_skeleton_drives_the_mesh_by_mot_index():
    creature_model_, walk = creature()
    model = creature_model_.skeleton
    # The same bones in another order and with names of their own, one bone (.mot 9) missing,
    # its child re-hung on the bone above.
    bones = [{"name": "root", "index": -1, "parent": None, "translation": [0, 0, 0]}]
    names = {"root": "root"}
    for b in range(1, len(model)):
        if model.indices[b] == 9:
            continue
        parent = int(model.parents[b])
        if model.indices[parent] == 9:
            parent = int(model.parents[parent])
        names[model.names[b]] = f"bone_{model.indices[b]}"
        bones.append({"name": f"bone_{model.indices[b]}", "index": int(model.indices[b]),
                      "parent": names[model.names[parent]], "translation": model.rest[b, :3].tolist()})
    other = parse_skeleton({"name": "other", "bones": bones[::-1]})        # parents-first order is restored
    mapped, unmapped = joint_map(model, other)
    assert unmapped == ["9"]
    for j in range(len(model)):
        if mapped[j] >= 0:
            assert other.indices[mapped[j]] == model.indices[j]
    pose, _ = motion_pose(walk, other, [0, 10, 20], warn=None)
    world = world_matrices(local_matrices(pose), other.parents)
    matrices, unmapped = posed_skin_matrices(world, other, model)
    assert unmapped == ["9"]
    bind = bind_matrices(model)
    for j in range(len(model)):
        expect = world[:, mapped[j]] @ np.linalg.inv(bind[j]) if mapped[j] >= 0 else \
            world[:, 0] @ np.linalg.inv(bind_matrices(other)[0])
        np.testing.assert_allclose(matrices[:, j], expect, atol=1e-12)


def test_copies_of_a_point_share_one_normal():
    # Two triangles meeting at an edge whose two points are stored twice, as two strips would store them.
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0],                     # one strip: in the z = 0 plane
                  [1, 0, 0], [0, 1, 0], [1, 1, 1]], float)            # the other, tilted
    tri = np.array([[0, 1, 2], [3, 5, 4]])
    skin = Skin.from_meshes([mesh(p, triangles=tri)], 1)
    assert skin.groups[1] == skin.groups[3] and skin.groups[2] == skin.groups[4]
    assert len(set(skin.groups.tolist())) == 4
    welded = vertex_normals(p, tri, skin.groups)
    separate = vertex_normals(p, tri)
    shared = loop_normals(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 1]], float), [[0, 1, 2], [1, 3, 2]])
    np.testing.assert_allclose(welded, shared[[0, 1, 2, 1, 2, 3]], atol=1e-12)
    np.testing.assert_allclose(skin.normals(np.stack([p, 2 * p])), np.stack([welded, welded]), atol=1e-12)
    assert not np.allclose(separate[1], separate[3])
    # Same point, different weights: not the same vertex once skinned, so not welded.
    skin = Skin.from_meshes([mesh(p, triangles=tri, joints=[[0, -1, -1]] * 3 + [[1, -1, -1]] * 3,
                                  weights=[[1, 0, 0]] * 6)], 2)
    assert len(set(skin.groups.tolist())) == 6


def test_closed_surfaces_are_told_from_open_ones():
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=1)
    closed = Skin.from_meshes([mesh(sphere.vertices, triangles=sphere.faces)], 1)
    assert closed.closed
    assert not Skin.from_meshes([mesh(sphere.vertices, triangles=sphere.faces[1:])], 1).closed    # a hole
    assert not Skin.from_meshes([mesh(np.eye(3))], 1).closed                                      # one triangle
    # Strips store a point once per strip: a closed surface made of copies is still closed ...
    tet = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    faces = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    copies = mesh(tet[faces.ravel()], triangles=np.arange(12).reshape(4, 3))
    assert Skin.from_meshes([copies], 1).closed
    # Two closed surfaces touching along an edge are closed; a flipped triangle is not.
    apart = mesh(np.concatenate([tet, tet * (-1, 1, 1)]), triangles=np.concatenate([faces, faces[:, ::-1] + 4]))
    assert Skin.from_meshes([apart], 1).closed
    flipped = faces.copy()
    flipped[0] = flipped[0, ::-1]
    assert not Skin.from_meshes([mesh(tet, triangles=flipped)], 1).closed
    # ... and the project's creature, open tubes in strips, is not.
    model, _ = creature()
    assert not Skin.from_meshes(model.meshes, len(model.skeleton)).closed
