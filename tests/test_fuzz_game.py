"""Hostile and random input to the model and archive readers: a Model / Archive, or their error, nothing else.

Like tests/test_fuzz.py does for ``.mot``: random bytes, writer-made files
with bytes flipped, cut short, extended, or header fields set to extremes;
the oracles below check every outcome. The limits tests bound what the
readers allocate for files that claim far more than they hold.
"""

from __future__ import annotations

import os
import re
import struct
import tracemalloc
import warnings

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from preview.errors import ArchiveError, ModelFormatError
from preview.model.archive import Archive, read_archive, write_dat
from preview.model.layout import BONE, MD_VERTEX, SCR_VERTEX, WEIGHT
from preview.model.mesh import Model
from preview.model.read import read_model, read_model_skeleton
from preview.model.write import MeshTables, strip_flags, write_container, write_mdb
from preview.mot.motion import Curve, Motion
from preview.mot.write import write_mot
from preview.skeletons.schema import parse_skeleton
from support.gamefiles import hand_dat

FUZZ = settings(max_examples=int(os.environ.get("MOT_FUZZ_EXAMPLES", "200")), deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
_WARNING = re.compile(r"byte (\d+): ")


# --------------------------------------------------------------------------
# Oracles.

def check_model_outcome(data: bytes, ps2: bool = False) -> Model | ModelFormatError:
    """read_model(data) is a Model keeping ModelMesh's promises, or a ModelFormatError inside the file."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")              # a numpy RuntimeWarning is a bug too
        try:
            model = read_model(data, file="fuzz.md", ps2=ps2)
        except ModelFormatError as err:
            _check_error(err, data)
            return err
        skeleton = parse_skeleton(read_model_skeleton(data, file="fuzz.md"))
    assert isinstance(model, Model) and skeleton.names == model.skeleton.names
    bones = len(model.skeleton)
    assert model.skeleton.names[0] == "root" and int(model.skeleton.indices[0]) == -1
    for text in model.warnings:
        found = _WARNING.match(text)
        assert found and int(found[1]) <= len(data) and "\n" not in text, text
    for mesh in model.meshes:
        v = len(mesh.positions)
        assert mesh.positions.shape == (v, 3) and mesh.positions.dtype == np.float64
        assert np.isfinite(mesh.positions).all()
        assert mesh.triangles.dtype == np.int64 and mesh.triangles.shape[1:] == (3,)
        assert ((mesh.triangles >= 0) & (mesh.triangles < v)).all()
        if mesh.colors is not None:
            assert mesh.colors.shape == (v, 4) and mesh.colors.dtype == np.float32
            assert ((mesh.colors >= 0) & (mesh.colors <= 1)).all()
        if mesh.joints is not None:
            assert mesh.joints.shape == mesh.weights.shape == (v, 3)
            assert ((mesh.joints >= -1) & (mesh.joints < bones)).all()
            assert (mesh.weights[mesh.joints < 0] == 0).all()
            assert ((mesh.weights >= 0) & (mesh.weights <= (2.55 if ps2 else 1))).all()
            assert (mesh.joints != 0).all()         # position 0 is the root, which no weight can name
    return model


def check_archive_outcome(data: bytes) -> Archive | ArchiveError:
    """read_archive(data) is an Archive whose members lie in the file, apart, or an ArchiveError inside it."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            archive = read_archive(data, file="fuzz.dat")
        except ArchiveError as err:
            _check_error(err, data)
            return err
    spans = sorted((m.offset, m.offset + m.size) for m in archive.members)
    for (start, end), after in zip(spans, spans[1:] + [(len(data) + 32, None)]):
        assert 0 < start <= end <= len(data) and end + 32 <= after[0], (start, end, after)
    assert len({m.name for m in archive.members}) == len(archive.members)
    return archive


def _check_error(err, data: bytes) -> None:
    assert isinstance(err.offset, int) and 0 <= err.offset <= len(data), err
    assert "\n" not in str(err), str(err)


# --------------------------------------------------------------------------
# Seeds: small writer-made files of every variant.

def small_mdb(vertex=MD_VERTEX, bones=4) -> bytes:
    table = np.zeros(bones, BONE)
    table["y"], table["parent"] = 0.5, np.arange(bones) - 1
    vertices = np.zeros(8, vertex)
    vertices["x"], vertices["y"] = np.arange(8), np.arange(8) % 2
    vertices["flag"] = strip_flags([4, 4])
    weights = np.zeros(8, WEIGHT)
    weights["bones"] = np.arange(24).reshape(8, 3) % bones
    weights["weights"] = [200, 55, 0]
    colors = np.full((8, 4), 128, np.uint8)
    return write_mdb(table, [MeshTables(vertices, colors, weights, 1), MeshTables(vertices[:4], None, None, 2)])


def boneless_mdb() -> bytes:
    vertices = np.zeros(4, MD_VERTEX)
    vertices["flag"] = strip_flags([4])
    return write_mdb(np.zeros(0, BONE), [MeshTables(vertices, None, np.zeros(4, WEIGHT))])


SEEDS = [small_mdb(), boneless_mdb(), write_container([small_mdb(), small_mdb(bones=2)]),
         write_container([small_mdb(SCR_VERTEX), small_mdb(SCR_VERTEX)], version=1)]


def landmarks(data: bytes) -> list[int]:
    """Header fields of the container, its entries, the MDBs and their meshes, where a value matters."""
    marks = set(range(0, 40, 2))
    mdbs = [0]
    if data[:4] == b"scr\0":
        count = struct.unpack_from("<I", data, 8)[0]
        mdbs = []
        for i in range(count):
            entry = struct.unpack_from("<I", data, 16 + 4 * i)[0]
            marks |= {16 + 4 * i, entry}
            mdbs.append(entry + struct.unpack_from("<i", data, entry)[0])
    for mdb in mdbs:
        bones_at, bone_count, mesh_count = struct.unpack_from("<IHH", data, mdb + 4)
        marks |= {mdb + 4, mdb + 8, mdb + 10, mdb + bones_at + 12, mdb + bones_at + 28}
        for m in range(mesh_count):
            mesh = mdb + struct.unpack_from("<I", data, mdb + 32 + 4 * m)[0]
            marks |= {mdb + 32 + 4 * m} | {mesh + k for k in range(0, 24, 2)}
    return sorted(m for m in marks if m + 4 <= len(data))


@st.composite
def damaged(draw, seeds) -> bytes:
    data = bytearray(draw(st.sampled_from(seeds)))
    how = draw(st.sampled_from(["flip", "cut", "extend", "field"]))
    if how == "flip":
        for _ in range(draw(st.integers(1, 4))):
            data[draw(st.integers(0, len(data) - 1))] = draw(st.integers(0, 255))
    elif how == "cut":
        data = data[:draw(st.integers(0, len(data) - 1))]
    elif how == "extend":
        data += draw(st.binary(min_size=1, max_size=64))
    else:
        at = draw(st.sampled_from(landmarks(bytes(data)) if data[:4] in (b"mdb\0", b"scr\0") else [0]))
        value = draw(st.sampled_from([0, 1, 2, 3, 0x7FFF, 0x8000, 0xFFFF, 0xFFFFFFFF, 0x80000000,
                                      len(data), len(data) - 1]))
        size = draw(st.sampled_from([2, 4]))
        struct.pack_into("<I" if size == 4 else "<H", data, at, value & (0xFFFFFFFF if size == 4 else 0xFFFF))
    return bytes(data)


# --------------------------------------------------------------------------
# Properties.

def test_seeds_read_cleanly():
    for seed in SEEDS:
        assert isinstance(check_model_outcome(seed), Model)


@FUZZ
@given(st.one_of(st.binary(max_size=256),
                 st.tuples(st.sampled_from([b"mdb\0", b"scr\0\0\0\0\0", b"scr\0\1\0\0\0"]),
                           st.binary(max_size=256)).map(b"".join)))
def test_random_bytes_to_the_model_reader(data):
    check_model_outcome(data)


@FUZZ
@given(damaged(SEEDS), st.booleans())
def test_damaged_models(data, ps2):
    check_model_outcome(data, ps2)


MOT = write_mot(Motion(4, True, [Curve.make(0, "single", "rotation.x", [0], [0.5])]))
ARCHIVES = [hand_dat([(b"MD", SEEDS[1]), (b"MOT", MOT), (b"MOT", MOT)]), write_dat([("MOT", MOT), ("DDP", b"x")]),
            hand_dat([(b"MOT", MOT)], blank={0})]


@FUZZ
@given(st.one_of(st.binary(max_size=256), st.tuples(st.integers(1, 6).map(lambda n: struct.pack("<I", n)),
                                                    st.binary(max_size=256)).map(b"".join)))
def test_random_bytes_to_the_archive_reader(data):
    check_archive_outcome(data)


@st.composite
def damaged_archives(draw) -> bytes:
    data = bytearray(draw(st.sampled_from(ARCHIVES)))
    count = struct.unpack_from("<I", data)[0]
    how = draw(st.sampled_from(["flip", "cut", "offset"]))
    if how == "flip":
        data[draw(st.integers(0, min(len(data), 4 + 8 * count + 20) - 1))] = draw(st.integers(0, 255))
    elif how == "cut":
        data = data[:draw(st.integers(0, len(data) - 1))]
    else:
        value = draw(st.sampled_from([0, 1, 31, 32, 64, len(data) - 32, len(data), len(data) + 1, 0xFFFFFFFF]))
        struct.pack_into("<I", data, 4 + 4 * draw(st.integers(0, count - 1)), value)
    return bytes(data)


@FUZZ
@given(damaged_archives())
def test_damaged_archives(data):
    check_archive_outcome(data)


# --------------------------------------------------------------------------
# Limits: claims far beyond the file fail without being allocated.

def peak(read, data: bytes):
    tracemalloc.start()
    try:
        try:
            outcome = read(data)
        except (ModelFormatError, ArchiveError) as err:
            outcome = err
        return outcome, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_65535_meshes_naming_one_large_mesh_stop_at_the_decode_limit():
    vertices = np.zeros(2000, MD_VERTEX)
    vertices["flag"] = strip_flags([2000])
    one = write_mdb(np.zeros(0, BONE), [MeshTables(vertices)])
    # The mesh offset table claims 65 535 meshes, every one the same header.
    first_mesh = struct.unpack_from("<I", one, 32)[0]
    mesh_at = 32 + 4 * 0xFFFF
    data = one[:8] + struct.pack("<HH", 0, 0xFFFF) + one[12:32] + struct.pack("<I", mesh_at) * 0xFFFF
    data += one[first_mesh:]
    outcome, used = peak(lambda d: read_model(d, file="many.mdb"), data)
    assert isinstance(outcome, ModelFormatError) and "overlap" in outcome.message, outcome
    assert used < 16 * len(data) + (1 << 20), used


def test_an_archive_claiming_a_billion_entries_fails_without_allocating_them():
    data = struct.pack("<I", 1 << 30) + bytes(200)
    outcome, used = peak(read_archive, data)
    assert isinstance(outcome, ArchiveError) and outcome.offset == 0
    assert used < 100_000, used


def test_an_archive_of_200000_blank_slots_reads_in_memory_linear_in_its_size():
    count = 200_001
    tables = 4 + 8 * count
    offsets = np.zeros(count, "<u4")
    offsets[-1] = tables + 32
    data = struct.pack("<I", count) + offsets.tobytes() + b"MOT\0" * (count - 1) + b"ROF\0" + bytes(32)
    outcome, used = peak(read_archive, data)
    assert isinstance(outcome, Archive) and outcome.members == ()
    assert used < 8 * len(data), used
