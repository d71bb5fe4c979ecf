"""The model reader on bytes built by hand from docs/model-format.md's tables, and its writer."""

from __future__ import annotations

import struct
import tracemalloc
import warnings

import numpy as np
import pytest

from preview.errors import ModelFormatError, UsageError
from preview.model.bones import rest_positions
from preview.model.layout import BONE, MD_VERTEX, WEIGHT
from preview.model.read import read_model
from preview.model.write import MeshTables, strip_flags, write_container, write_mdb
from support.gamefiles import RESTART, hand_container, hand_mdb

BONES = [(0.0, 1.0, 0.0, -1), (0.3, 0.5, 0.0, 0), (-0.3, 0.5, 0.0, 0), (0.0, 0.0, 0.4, 2)]
QUAD = [(0, 0, 0, RESTART), (1, 0, 0, RESTART), (0, 1, 0, 0), (1, 1, 0, 1)]


def test_hand_built_mdb_skeleton():
    model = read_model(hand_mdb(BONES, QUAD), file="x.mdb")
    s = model.skeleton
    assert s.names == ["root", "0", "1", "2", "3"]
    assert [s.names[p] if p >= 0 else None for p in s.parents] == [None, "root", "0", "0", "2"]
    assert s.indices.tolist() == [-1, 0, 1, 2, 3]
    # the shortest decimals of the stored float32s: the same float32s, written as an author would
    np.testing.assert_array_equal(s.rest[1:, :3].astype(np.float32), np.array([b[:3] for b in BONES], np.float32))
    assert s.rest[2, 0] == 0.3
    assert not s.drawn[0] and s.drawn[1:].all()
    # bone 1 sits at x = +0.3 (left, the model faces +Z), bone 2 and its child at -0.3 (right)
    assert s.sides == ["centre", "centre", "left", "right", "right"]
    assert model.name == "x"


def test_hand_built_mdb_mesh():
    colors = [(128, 64, 0, 128), (0, 0, 128, 128), (32, 32, 32, 128), (128, 128, 128, 0)]
    weights = [((0, 0, 0), (255, 0, 0)), ((1, 2, 0), (128, 127, 0)), ((3, 0, 0), (255, 0, 0)),
               ((0, 0, 0), (0, 0, 0))]
    model = read_model(hand_mdb(BONES, QUAD, colors=colors, weights=weights), file="x.mdb")
    (mesh,) = model.meshes
    np.testing.assert_array_equal(mesh.positions, np.array([v[:3] for v in QUAD], dtype=float))
    # flag 0 closes (k-2, k-1, k), flag 1 closes (k-1, k-2, k): one facing for both triangles
    assert mesh.triangles.tolist() == [[0, 1, 2], [2, 1, 3]]
    np.testing.assert_allclose(mesh.colors, np.array(colors, dtype=np.float32) / 128)
    s = model.skeleton
    pos = {n: i for i, n in enumerate(s.names)}
    assert mesh.joints.tolist() == [[pos["0"], -1, -1], [pos["1"], pos["2"], -1], [pos["3"], -1, -1],
                                    [-1, -1, -1]]
    np.testing.assert_allclose(mesh.weights, [[1, 0, 0], [128 / 255, 127 / 255, 0], [1, 0, 0], [0, 0, 0]],
                               rtol=1e-6)
    assert mesh.texture == 7
    assert mesh.positions.dtype == np.float64 and mesh.triangles.dtype == np.int64
    assert mesh.colors.dtype == np.float32 and mesh.weights.dtype == np.float32 and mesh.joints.dtype == np.int64
    assert not model.warnings


def test_mdb_without_colours_or_weights():
    (mesh,) = read_model(hand_mdb(BONES, QUAD), file="x.mdb").meshes
    assert mesh.colors is None and mesh.joints is None and mesh.weights is None


def test_ps2_weights_store_index_times_four_and_hundredths():
    weights = [((4, 8, 0), (60, 40, 0))] * 4
    (mesh,) = read_model(hand_mdb(BONES, QUAD, weights=weights), file="x.mdb", ps2=True).meshes
    names = read_model(hand_mdb(BONES, QUAD), file="x.mdb").skeleton.names
    assert [names[j] for j in mesh.joints[0, :2]] == ["1", "2"]
    np.testing.assert_allclose(mesh.weights[0], [0.6, 0.4, 0], rtol=1e-6)


def test_hand_built_md_shares_one_skeleton_and_takes_every_entry():
    first = hand_mdb(BONES, QUAD)
    second = hand_mdb(BONES, QUAD[:3], texture=2)
    model = read_model(hand_container([first, second]), file="pl00.md")
    assert len(model.skeleton) == 5 and [m.texture for m in model.meshes] == [7, 2]
    only = read_model(hand_container([first, second]), file="pl00.md", entry=1)
    assert [m.texture for m in only.meshes] == [2]
    with pytest.raises(UsageError, match="holds 2 entries"):
        read_model(hand_container([first, second]), file="pl00.md", entry=2)


def test_md_entry_with_a_placement_is_read_in_model_space_with_a_warning():
    data = hand_container([hand_mdb(BONES, QUAD)], placements={0: ((2, 2, 2), (0, 0.5, 0), (1, 0, 0))})
    model = read_model(data, file="pl00.md")
    np.testing.assert_array_equal(model.meshes[0].positions, np.array([v[:3] for v in QUAD], dtype=float))
    assert len(model.warnings) == 1 and "not applied" in model.warnings[0]
    assert model.warnings[0].startswith("byte 20: ")          # the entry's offset


def test_hand_built_scr_positions_are_hundredths():
    vertices = [(0, 0, 0, RESTART), (150, 0, 0, RESTART), (0, -250, 100, 0)]
    data = hand_container([hand_mdb(BONES, vertices, scr=True), hand_mdb(BONES, vertices, scr=True)], version=1)
    model = read_model(data, file="stage.scr")
    (mesh,) = model.meshes                                     # entry 0 only: SCR entries are separate objects
    np.testing.assert_allclose(mesh.positions, [[0, 0, 0], [1.5, 0, 0], [0, -2.5, 1]])
    assert mesh.triangles.tolist() == [[0, 1, 2]]
    assert any("each its own object" in w for w in model.warnings)
    assert not any("placement" in w for w in model.warnings)   # 4096/4096 is the identity


def test_rest_positions_are_chains_of_offsets_in_any_order():
    offsets = np.array([[0, 1, 0], [1, 0, 0], [0, 0, 2], [5, 5, 5]], dtype=float)
    parents = np.array([2, 0, -1, 1])
    expected = np.array([[0, 1, 2], [1, 1, 2], [0, 0, 2], [6, 6, 7]], dtype=float)
    np.testing.assert_allclose(rest_positions(offsets, parents), expected)


# --------------------------------------------------------------------------
# Structural errors, each at its byte offset.

def _error(data: bytes, **kw) -> ModelFormatError:
    with pytest.raises(ModelFormatError) as info:
        read_model(data, file="bad.md", **kw)
    err = info.value
    assert 0 <= err.offset <= len(data) and "\n" not in str(err)
    return err


def test_wrong_magic():
    assert _error(b"abcd" + bytes(40)).offset == 0


def test_container_version_of_another_game():
    err = _error(b"scr\0" + struct.pack("<III", 3, 1, 0) + bytes(64))
    assert err.offset == 4 and "another game" in err.message


def test_container_without_entries():
    assert _error(b"scr\0" + struct.pack("<III", 0, 0, 0)).offset == 8


def test_entry_table_past_the_end():
    err = _error(b"scr\0" + struct.pack("<III", 0, 1000, 0) + bytes(16))
    assert err.offset == 8 and "1000 × 4 bytes" in err.message


def test_entry_pointing_outside_the_file():
    data = bytearray(hand_container([hand_mdb(BONES, QUAD)]))
    data[20:24] = struct.pack("<i", 10_000)
    assert _error(bytes(data)).offset == 20


def test_entry_pointing_at_something_else_than_an_mdb():
    data = bytearray(hand_container([hand_mdb(BONES, QUAD)]))
    mdb_at = 20 + struct.unpack_from("<i", data, 20)[0]
    data[mdb_at:mdb_at + 4] = b"mdc\0"
    assert _error(bytes(data)).offset == mdb_at


@pytest.mark.parametrize("parent", [4, -2, 1])
def test_bone_with_an_impossible_parent(parent):
    bones = [BONES[0], (0, 1, 0, parent)] + BONES[2:]
    err = _error(hand_mdb(bones, QUAD))
    assert err.offset == 48 + 16 * 1 + 12 and "parent" in err.message


def test_bones_in_a_cycle():
    bones = [(0, 1, 0, -1), (0, 1, 0, 2), (0, 1, 0, 1)]
    err = _error(hand_mdb(bones, QUAD))
    assert err.offset == 48 + 16 + 12 and "cycle" in err.message


def test_bone_offset_not_finite():
    bones = [BONES[0], (0, float("nan"), 0, 0)]
    assert _error(hand_mdb(bones, QUAD)).offset == 48 + 16


def test_bone_table_past_the_end():
    data = bytearray(hand_mdb(BONES, QUAD))
    data[8:10] = struct.pack("<H", 5000)
    err = _error(bytes(data))
    assert err.offset == 8 and "bone table" in err.message


def test_mesh_offset_table_past_the_end():
    data = bytearray(hand_mdb(BONES, QUAD))
    data[10:12] = struct.pack("<H", 60000)
    assert _error(bytes(data)).offset == 10


def test_mesh_header_outside_the_file():
    data = hand_mdb(BONES, QUAD)
    data = data[:32] + struct.pack("<I", 1 << 20) + data[36:]
    err = _error(data)
    assert err.offset == 32 and "mesh header" in err.message


def test_vertex_count_past_the_end():
    data = bytearray(hand_mdb(BONES, QUAD))
    header = 48 + 16 * len(BONES)
    data[header + 20:header + 22] = struct.pack("<H", 100)
    err = _error(bytes(data))
    assert err.offset == header + 20 and "vertices" in err.message


def test_weight_naming_a_bone_the_mdb_lacks():
    weights = [((0, 0, 0), (255, 0, 0))] * 3 + [((0, 9, 0), (128, 127, 0))]
    data = hand_mdb(BONES, QUAD, weights=weights)
    err = _error(data)
    weights_at = 48 + 16 * len(BONES) + 32 + 16 * len(QUAD)
    assert err.offset == weights_at + 8 * 3 + 1 + 1 and "bone 9" in err.message


def test_weight_of_zero_names_no_bone():
    weights = [((200, 0, 0), (0, 0, 0))] * 4           # an unused slot's index byte means nothing
    (mesh,) = read_model(hand_mdb(BONES, QUAD, weights=weights), file="x.mdb").meshes
    assert (mesh.joints == -1).all() and (mesh.weights == 0).all()


def test_a_model_without_bones_has_only_unused_weight_slots():
    weights = [((5, 0, 0), (0, 0, 0))] * 4
    model = read_model(hand_mdb([], QUAD, weights=weights), file="x.mdb")
    assert model.skeleton.names == ["root"] and (model.meshes[0].joints == -1).all()


def test_a_single_mdb_has_only_entry_zero():
    with pytest.raises(UsageError):
        read_model(hand_mdb(BONES, QUAD), file="x.mdb", entry=1)


def test_a_mesh_claiming_65535_vertices_in_100_bytes_fails_without_allocating_them():
    data = bytearray(hand_mdb([(0, 1, 0, -1)], QUAD[:1]))
    header = 48 + 16
    data[header + 20:header + 22] = struct.pack("<H", 0xFFFF)
    data = bytes(data[:100])
    tracemalloc.start()
    try:
        with pytest.raises(ModelFormatError) as info:
            read_model(data, file="big.mdb")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert info.value.offset == header + 20
    assert peak < 200_000, peak          # 65 535 vertices would be over 1.5 MB as float64 positions


# --------------------------------------------------------------------------
# Tolerated values: warnings with offsets.

def test_unknown_strip_flags_and_early_triangles_are_warnings():
    vertices = [(0, 0, 0, 0), (1, 0, 0, RESTART), (0, 1, 0, 0), (1, 1, 0, 7)]
    model = read_model(hand_mdb(BONES, vertices), file="x.mdb")
    assert model.meshes[0].triangles.tolist() == [[0, 1, 2]]
    assert len(model.warnings) == 2 and all(w.startswith("byte ") for w in model.warnings)


def test_over_bright_colours_are_clamped_with_a_warning():
    colors = [(255, 0, 0, 128)] * 4
    model = read_model(hand_mdb(BONES, QUAD, colors=colors), file="x.mdb")
    assert model.meshes[0].colors.max() == 1.0 and any("brighter" in w for w in model.warnings)


def test_weights_that_do_not_sum_to_one_are_kept_with_a_warning():
    weights = [((0, 1, 0), (100, 50, 0))] * 4
    model = read_model(hand_mdb(BONES, QUAD, weights=weights), file="x.mdb")
    np.testing.assert_allclose(model.meshes[0].weights[0], [100 / 255, 50 / 255, 0], rtol=1e-6)
    assert any("do not sum to 1" in w for w in model.warnings)


# --------------------------------------------------------------------------
# Our writer against the hand-built bytes.

def test_writer_makes_what_the_reader_reads_as_the_hand_built_file():
    bones = np.zeros(len(BONES), BONE)
    bones["x"], bones["y"], bones["z"], bones["parent"] = zip(*BONES)
    vertices = np.zeros(len(QUAD), MD_VERTEX)
    vertices["x"], vertices["y"], vertices["z"], _ = zip(*QUAD)
    vertices["flag"] = strip_flags([4])
    weights = np.zeros(4, WEIGHT)
    weights["bones"][:, 0] = [0, 1, 2, 3]
    weights["weights"][:, 0] = 255
    colors = np.full((4, 4), 100, np.uint8)
    ours = read_model(write_container([write_mdb(bones, [MeshTables(vertices, colors, weights, 7)])]), file="a.md")
    hand = read_model(hand_container([hand_mdb(BONES, QUAD, colors=[(100,) * 4] * 4,
                                               weights=[((b, 0, 0), (255, 0, 0)) for b in range(4)])]), file="a.md")
    assert ours.skeleton.names == hand.skeleton.names
    np.testing.assert_array_equal(ours.skeleton.rest, hand.skeleton.rest)
    for a, b in zip(ours.meshes, hand.meshes):
        for key in ("positions", "triangles", "colors", "joints", "weights"):
            np.testing.assert_array_equal(getattr(a, key), getattr(b, key))
        assert a.texture == b.texture


# --------------------------------------------------------------------------
# Records are read up to their last known field: a file may end right there.

def test_a_bare_mdb_of_header_and_bones_reads():
    data = b"mdb\0" + struct.pack("<IHH", 12, 2, 0) + struct.pack("<fffi", 0, 1, 0, -1) + struct.pack(
        "<fffi", 0.5, 0, 0, 0)
    model = read_model(data, file="bare.mdb")
    assert model.skeleton.names == ["root", "0", "1"] and model.meshes == ()


def test_a_24_byte_mesh_header_with_its_vertices_right_after():
    bones = struct.pack("<fffi", 0, 1, 0, -1)
    mesh_at = 48 + len(bones)
    header = struct.pack("<IIIIIHH", 24, 0, 0, 0, 0, 3, 5)
    vertices = b"".join(struct.pack("<fffI", *v) for v in [(0, 0, 0, RESTART), (1, 0, 0, RESTART), (0, 1, 0, 0)])
    data = b"mdb\0" + struct.pack("<IHH", 48, 1, 1) + bytes(20) + struct.pack("<I", mesh_at) + bytes(12)
    (mesh,) = read_model(data + bones + header + vertices, file="tight.mdb").meshes
    assert mesh.triangles.tolist() == [[0, 1, 2]] and mesh.texture == 5


@pytest.mark.parametrize("version, entry", [(0, struct.pack("<iI9f", 0, 0, 1, 1, 1, 0, 0, 0, 0, 0, 0)),
                                            (1, struct.pack("<i", 0) + bytes(18) + struct.pack("<9h", *[0] * 6,
                                                                                             *[4096] * 3))])
def test_a_last_entry_without_its_trailing_unknown_bytes(version, entry):
    mdb = hand_mdb(BONES, QUAD, scr=version == 1)
    entry_at = 20 + len(mdb)
    entry = struct.pack("<i", -len(mdb)) + entry[4:]            # 44 (MD) or 40 (SCR) bytes, then the file ends
    data = b"scr\0" + struct.pack("<IIII", version, 1, 0, entry_at) + mdb + entry
    model = read_model(data, file="short.md")
    assert len(model.skeleton) == 5 and not model.warnings


# ----------------------------------------------------------------------------
# A signalling NaN in a model's float tables (a vertex position, a bone offset) is the reader's
# own error naming the byte, not a numpy warning on the way there.


SIGNALLING_NAN = struct.pack("<I", 0x7F800001)     # exponent all ones, quiet bit clear, payload 1
MARK = struct.pack("<f", 12345.0)


def with_signalling_nan(data: bytes) -> bytes:
    at = data.index(MARK)
    return data[:at] + SIGNALLING_NAN + data[at + 4:]


@pytest.mark.parametrize("where", ["vertex", "bone"])
def test_a_signalling_nan_is_the_readers_error(where):
    bones = [(0.0, 0.0, 0.0, -1), (12345.0 if where == "bone" else 0.0, 1.0, 0.0, 0)]
    vertices = [(12345.0 if where == "vertex" else 0.0, 0.0, 0.0, 0), (1.0, 0.0, 0.0, 0), (0.0, 1.0, 0.0, 0)]
    data = with_signalling_nan(hand_container([hand_mdb(bones, vertices)]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")               # a numpy RuntimeWarning here was the bug
        with pytest.raises(ModelFormatError, match="not finite") as caught:
            read_model(data, file="snan.md")
    assert caught.value.offset == data.index(SIGNALLING_NAN)            # the float itself
