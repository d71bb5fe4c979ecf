"""Model files as the Okami HD add-on's importer reads them: UV and normal tables read from bytes built by hand
from its layout, and our writer's files (the bundled creature's included) walked the way the importer walks them
(support.addon, written from md.py's layout with struct, not with preview.model)."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import ROOT
from preview.model.layout import BONE, MD_VERTEX, WEIGHT
from preview.model.read import read_model
from preview.model.write import MeshTables, strip_flags, write_container, write_mdb
from support.addon import ImportFailure, addon_import
from support.gamefiles import RESTART, hand_container, hand_mdb

BONES = [(0.0, 1.0, 0.0, -1), (0.3, 0.5, 0.0, 0), (-0.3, 0.5, 0.0, 0), (0.0, 0.0, 0.4, 2)]
QUAD = [(0, 0, 0, RESTART), (1, 0, 0, RESTART), (0, 1, 0, 0), (1, 1, 0, 1)]


def test_uvs_and_normals_read_from_hand_built_bytes():
    uvs = [(0, 0), (4096, 0), (0, -4096), (2048, 12288)]              # i16 / 4096: past 1 is a repeat
    normals = [(127, -128, 0), (0, 0, 127), (-128, 0, 0), (63, 63, -128)]
    (mesh,) = read_model(hand_mdb(BONES, QUAD, uvs=uvs, normals=normals), file="x.mdb").meshes
    np.testing.assert_array_equal(mesh.uvs, [[0, 0], [1, 0], [0, -1], [0.5, 3]])
    # By hand: each byte b maps to (b + 128) / 127.5 - 1, then the vector is made unit length.
    expected = []
    for n in normals:
        v = [(b + 128) / 127.5 - 1 for b in n]
        length = sum(c * c for c in v) ** 0.5
        expected.append([c / length for c in v])
    np.testing.assert_allclose(mesh.normals, expected, atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1, rtol=1e-6)
    bare = read_model(hand_mdb(BONES, QUAD), file="x.mdb").meshes[0]
    assert bare.uvs is None and bare.normals is None


def test_an_scr_normal_table_is_not_read_and_says_so():
    scr = [(0, 0, 0, RESTART), (100, 0, 0, RESTART), (0, 100, 0, 0)]
    model = read_model(hand_container([hand_mdb(BONES, scr, scr=True, normals=[(1, 2, 3)] * 3, uvs=[(1, 2)] * 3)],
                                      version=1), file="x.scr")
    assert model.meshes[0].normals is None and model.meshes[0].uvs.shape == (3, 2)
    assert any("normal table is not read" in w for w in model.warnings)


def test_a_uv_table_past_the_end_is_one_error_at_its_field():
    data = bytearray(hand_mdb(BONES, QUAD, uvs=[(0, 0)] * 4))
    mesh_at = 48 + 16 * len(BONES)
    data[mesh_at + 8:mesh_at + 12] = (10_000).to_bytes(4, "little")
    from preview.errors import ModelFormatError

    with pytest.raises(ModelFormatError, match="UVs") as err:
        read_model(bytes(data), file="x.mdb")
    assert err.value.offset == mesh_at + 8


def test_the_importer_walk_fails_where_the_add_on_does():
    # A file as our writer made them before: no UV table, so the importer's UV loop runs out.
    with pytest.raises(ImportFailure, match="IndexError: vertex 0 has no UV"):
        addon_import(hand_container([hand_mdb(BONES, QUAD, colors=[(128,) * 4] * 4)]))
    with pytest.raises(ImportFailure, match="no colour"):
        addon_import(hand_mdb(BONES, QUAD, uvs=[(0, 0)] * 4))
    with pytest.raises(ImportFailure, match="TypeError"):
        addon_import(hand_mdb(BONES, QUAD, uvs=[(0, 0)] * 4, colors=[(128,) * 4] * 4, normals=[(0, 0, 1)] * 4))
    with pytest.raises(ImportFailure, match="parent 1 is not made yet"):
        addon_import(hand_mdb([(0, 1, 0, 1), (0, 1, 0, -1)], QUAD, uvs=[(0, 0)] * 4, colors=[(128,) * 4] * 4))


def test_the_bundled_creature_imports_as_we_read_it():
    data = (ROOT / "assets" / "game" / "creature.md").read_bytes()
    (imported,) = addon_import(data)
    model = read_model(data, file="creature.md")
    vertices = np.concatenate([m.positions for m in model.meshes])
    # Blender's axes are the game's (x, -z, y); UVs go to Blender with v negated.
    np.testing.assert_allclose(imported["vertices"], vertices[:, [0, 2, 1]] * [1, -1, 1], atol=1e-6)
    np.testing.assert_allclose(imported["uvs"], np.concatenate([m.uvs for m in model.meshes]) * [1, -1])
    assert len(imported["colors"]) == len(imported["weights"]) == len(vertices)
    triangles, offset = [], 0
    for m in model.meshes:
        triangles += (m.triangles + offset).tolist()
        offset += len(m.positions)
    assert [list(f) for f in imported["faces"]] == triangles          # the same triangles, in the same winding
    uv = np.concatenate([m.uvs for m in model.meshes])
    assert np.ptp(uv[:, 0]) == 1 and np.ptp(uv[:, 1]) == 1                # around and along every tube
    # Bone heads: the implicit root and MDB bone i as Blender bone "i+1", at our rest positions.
    from preview.posing.pose import Pose

    rest = Pose.rest(model.skeleton).joints()[0]
    for b, name in enumerate(model.skeleton.names):
        blender = "root" if name == "root" else str(int(name) + 1)
        np.testing.assert_allclose(imported["bones"][blender], rest[b, [0, 2, 1]] * [1, -1, 1], atol=1e-6)


def test_our_writer_gives_every_mesh_what_the_importer_needs():
    bones = np.zeros(3, BONE)
    bones["y"], bones["parent"] = 0.5, [-1, 0, 1]
    vertices = np.zeros(4, MD_VERTEX)
    vertices["x"], vertices["y"] = [0, 1, 0, 1], [0, 0, 1, 1]
    vertices["flag"] = strip_flags([4])
    weights = np.zeros(4, WEIGHT)
    weights["bones"][:, 0], weights["weights"][:, 0] = 2, 255
    # One mesh with weights and nothing else, one with nothing at all: both get UVs and colours, the
    # second unweighted records, so no weight lands on the first mesh's vertices by mistake.
    data = write_container([write_mdb(bones, [MeshTables(vertices, weights=weights), MeshTables(vertices)])])
    (imported,) = addon_import(data)
    assert len(imported["uvs"]) == len(imported["colors"]) == len(imported["weights"]) == 8
    assert imported["colors"] == [(1.0, 1.0, 1.0, 1.0)] * 8
    assert [w[1][0] for w in imported["weights"]] == [1.0] * 4 + [0.0] * 4
    model = read_model(data, file="a.md")
    assert [m.weights is not None for m in model.meshes] == [True, True]
    np.testing.assert_array_equal(model.meshes[1].weights, 0)
    with pytest.raises(ValueError, match="bone 0's parent 1 does not come before it"):
        write_mdb(np.array([(0, 1, 0, 1), (0, 1, 0, -1)], BONE), [MeshTables(vertices)])
