"""Read a model file: .mdb / .md / .scr bytes ──read_model──▶ Model (Skeleton + ModelMesh …).

Strict about structure (every count against the bytes that remain, every
offset against the file, a :class:`ModelFormatError` with its byte offset),
tolerant of values, with a warning (``Model.warnings``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from preview.errors import ModelFormatError, UsageError
from preview.model.bones import skeleton_document
from preview.model.layout import (
    BONE,
    COLOR,
    COLOR_SCALE,
    CONTAINER_HEADER,
    CONTAINER_MAGIC,
    ENTRY_OFFSET,
    MDB_HEADER,
    MDB_MAGIC,
    MDB_VARIANT,
    MESH_HEADER,
    MESH_OFFSET,
    NORMAL,
    PS2_INDEX_SCALE,
    PS2_WEIGHT_SCALE,
    STRIP_BACK,
    STRIP_FRONT,
    STRIP_RESTART,
    UV,
    UV_SCALE,
    VARIANTS,
    WEIGHT,
    WEIGHT_SCALE,
    known_part,
)
from preview.model.mesh import Model, ModelMesh
from preview.skeletons.limits import MAX_REST
from preview.skeletons.schema import parse_skeleton

# Tables of one file may point at the same bytes; nothing forbids it, but a
# hostile file of 65 535 mesh offsets all naming one large mesh would decode it
# 65 535 times. Decoding stops once the tables read together exceed this many
# times the file's size [guess: real files do not share tables at all].
DECODE_LIMIT = 4.0

# Refused before reading: a character's MD is a few hundred kilobytes; this
# only stops /dev/zero or a mistaken disk image from being read into memory.
MAX_MODEL_BYTES = 256 * 1024 * 1024


# --------------------------------------------------------------------------
# The data model (the contract the skinned renderer builds on).


# --------------------------------------------------------------------------
# Reading.


def read_model(data: bytes, *, file: str | None = None, entry: int | None = None, ps2: bool = False) -> Model:
    """Decode an MDB, MD or SCR file (told apart by the magic) into a :class:`Model`.

    ``entry``: which entry of an MD/SCR to take; None takes entry 0's
    skeleton and, for an MD, the meshes of every entry (they share that
    skeleton), for an SCR entry 0 alone. ``ps2``: weights as the PS2 release
    stores them. Raises :class:`ModelFormatError` (byte offset) for damage,
    :class:`UsageError` for an ``entry`` the file does not have.
    """
    name = file or "<bytes>"
    reader = _Reader(bytes(data), name, ps2=ps2)
    parts = reader.entries(entry)
    bones, bones_at = parts[0][1], parts[0][2]
    doc = skeleton_document(bones, _stem(name), file=name, offset=bones_at, warnings=reader.warnings)
    skeleton = parse_skeleton(doc, file=name)
    position = {n: i for i, n in enumerate(skeleton.names)}
    to_skeleton = np.array([position[str(i)] for i in range(len(bones))], dtype=np.int64)
    meshes = []
    for _, own_bones, _, mdb in parts:
        for header_at, claim in reader.mesh_headers(mdb):
            meshes.append(reader.mesh(header_at, claim, len(own_bones), to_skeleton))
    return Model(skeleton=skeleton, meshes=tuple(meshes), name=_stem(name), warnings=tuple(reader.warnings))


def read_model_skeleton(data: bytes, *, file: str | None = None, entry: int | None = None,
                        warn: Callable[[str], None] | None = None) -> dict:
    """The skeleton of a model file as a skeleton-file dict (for ``parse_skeleton``), meshes unread.

    ``entry`` as for :func:`read_model`. Warnings go to ``warn``.
    """
    name = file or "<bytes>"
    reader = _Reader(bytes(data), name, ps2=False)
    _, bones, bones_at, _ = reader.entries(entry)[0]
    doc = skeleton_document(bones, _stem(name), file=name, offset=bones_at, warnings=reader.warnings)
    for line in reader.warnings:
        if warn:
            warn(f"{name}: {line}")
    return doc


def load_model(spec: str, *, entry: int | None = None, ps2: bool = False) -> Model:
    """Read a model from a path (``.md``/``.mdb``/``.scr``) or an archive member ``ARCHIVE.dat:MEMBER``.

    The model (and its skeleton) is named after the file, or for a member
    after the archive and the member: ``pl00_0000``.
    """
    data, name = read_model_bytes(spec)
    model = read_model(data, file=os.fspath(spec), entry=entry, ps2=ps2)
    return replace(model, name=name, skeleton=replace(model.skeleton, name=name))


def load_model_skeleton(spec: str, *, entry: int | None = None, warn: Callable[[str], None] | None = None) -> dict:
    """:func:`read_model_skeleton` of a path or ``ARCHIVE.dat:MEMBER``, named as by :func:`load_model`."""
    data, name = read_model_bytes(spec)
    doc = read_model_skeleton(data, file=os.fspath(spec), entry=entry, warn=warn)
    doc["name"] = name
    return doc


def read_model_bytes(spec) -> tuple[bytes, str]:
    """The bytes of a model file or archive member and the name it gives the model (the file's stem,
    ``<archive stem>_<member stem>`` for a member); an unreadable file is a ModelFormatError.
    A whole archive stands for its one model member (:func:`preview.model.archive.model_member`)."""
    from preview.model.archive import (
        is_archive_path,
        is_member_spec,
        load_archive,
        model_member,
        open_member,
        split_member_spec,
    )

    name = os.fspath(spec)
    if is_archive_path(name):
        archive = load_archive(name)                   # read once: the member's bytes come from it
        member = model_member(archive)
        return archive.member_bytes(member), f"{_stem(name)}_{_stem(member.name)}"
    if is_member_spec(name):
        member, data = open_member(name)
        return data, f"{_stem(split_member_spec(name)[0])}_{_stem(member.name)}"
    from preview.files.bounded import read_bounded

    data = read_bounded(name, MAX_MODEL_BYTES, ModelFormatError,
                        lambda: f"larger than {MAX_MODEL_BYTES // 2**20} MiB; is this a model file?")
    return data, _stem(name)


def _stem(name: str) -> str:
    if ".dat:" in name.lower():
        name = name.rpartition(":")[2]
    return os.path.splitext(os.path.basename(name))[0] or "model"


class _Reader:
    """Bounds-checked access to one file's bytes; every failure names its byte offset."""

    def __init__(self, buf: bytes, name: str, *, ps2: bool):
        self.buf = buf
        self.name = name
        self.ps2 = ps2
        self.variant = MDB_VARIANT
        self.warnings: list[str] = []
        self.decoded = 0

    def fail(self, offset: int, message: str):
        raise ModelFormatError(message, offset=min(max(offset, 0), len(self.buf)), file=self.name)

    def warn(self, offset: int, message: str) -> None:
        self.warnings.append(f"byte {offset}: {message}")

    def table(self, offset: int, dtype: np.dtype, count: int, what: str, claim: int) -> np.ndarray:
        """``count`` records of ``dtype`` at ``offset``, checked to lie in the file before anything is made.

        ``claim``: the offset of the field that gave ``offset`` or ``count``,
        where the error points.
        """
        size = count * dtype.itemsize
        if offset < 0 or offset > len(self.buf):
            self.fail(claim, f"{what} at byte {offset} lies outside the file ({len(self.buf)} bytes)")
        if size > len(self.buf) - offset:
            self.fail(claim, f"{what}: {count} × {dtype.itemsize} bytes from byte {offset} need "
                             f"{size} bytes, the file has {len(self.buf) - offset} left")
        self.decoded += size
        if self.decoded > DECODE_LIMIT * len(self.buf) + 4096:
            self.fail(claim, f"{what}: tables overlap so much that reading them would decode over "
                             f"{DECODE_LIMIT:g} times the file's {len(self.buf)} bytes")
        return np.frombuffer(self.buf, dtype=dtype, count=count, offset=offset)

    # -- containers -------------------------------------------------------

    def entries(self, entry: int | None) -> list[tuple[int, np.ndarray, int, int]]:
        """The entries to read: ``(entry number, bone table, its offset, MDB offset)``, first one's skeleton."""
        magic = self.buf[:4]
        if magic == MDB_MAGIC:
            if entry not in (None, 0):
                raise UsageError(f"--entry {entry}: {self.name} is a single model (an MDB); it has entry 0 only")
            bones, at = self.bones(0)
            return [(0, bones, at, 0)]
        if magic != CONTAINER_MAGIC:
            self.fail(0, f"expected the magic 'mdb\\0' (a model) or 'scr\\0' (an MD or SCR container), "
                         f"found {magic!r}")
        head = self.table(0, known_part(CONTAINER_HEADER), 1, "container header", 0)[0]
        version, count = int(head["version"]), int(head["entry_count"])
        if version not in VARIANTS:
            other = " (3 and up are another game's)" if version >= 3 else ""
            self.fail(4, f"container version {version}: expected 0 (MD) or 1 (SCR){other}")
        self.variant = VARIANTS[version]
        if count == 0:
            self.fail(8, f"the {self.variant.name} holds no entries")
        offsets = self.table(CONTAINER_HEADER.itemsize, ENTRY_OFFSET, count, "entry offset table", 8)
        if entry is not None and not 0 <= entry < count:
            raise UsageError(f"--entry {entry}: {self.name} holds {count} entries (0–{count - 1})")
        if entry is not None:
            chosen = [entry]
        elif self.variant.name == "MD":
            chosen = list(range(count))       # they share entry 0's skeleton; the others are checked
        else:
            chosen = [0]
            if self.variant.name == "SCR" and count > 1:
                self.warn(8, f"the SCR holds {count} entries, each its own object; reading entry 0 "
                             f"(--entry N picks another)")
        out = []
        for number in chosen:
            at = int(offsets[number])
            claim = CONTAINER_HEADER.itemsize + ENTRY_OFFSET.itemsize * number
            record = self.table(at, known_part(self.variant.entry), 1, f"entry {number}", claim)[0]
            mdb = at + int(record["mdb"])
            if not 0 <= mdb <= len(self.buf) - known_part(MDB_HEADER).itemsize:
                self.fail(at, f"entry {number}: its MDB at byte {mdb} (entry + {int(record['mdb'])}) lies "
                              f"outside the file ({len(self.buf)} bytes)")
            if self.buf[mdb:mdb + 4] != MDB_MAGIC:
                self.fail(mdb, f"entry {number}: expected the MDB magic 'mdb\\0', found {self.buf[mdb:mdb + 4]!r}")
            self.placement(number, at, record)
            bones, bones_at = self.bones(mdb)
            if out and bones.tobytes() != out[0][1].tobytes():
                self.warn(mdb, f"entry {number}'s bone table differs from entry {out[0][0]}'s; using entry "
                               f"{out[0][0]}'s skeleton (--entry N picks another)")
            out.append((number, bones, bones_at, mdb))
        return out

    def placement(self, number: int, at: int, record) -> None:
        # The placement moves the entry's skeleton and meshes together in its
        # scene [tool]; the preview shows model space, so it is not applied.
        scale = record["scale"] * self.variant.placement_scale
        rotation = record["rotation"] * self.variant.placement_scale
        location = record["location"] * self.variant.placement_scale
        if np.all(scale == 1) and not np.any(rotation) and not np.any(location):
            return
        self.warn(at, f"entry {number}'s placement (scale {_vec(scale)}, rotation {_vec(rotation)}, location "
                      f"{_vec(location)}) places the whole model in its scene; not applied, the preview shows "
                      f"model space")

    # -- one MDB ----------------------------------------------------------

    def bones(self, mdb: int) -> tuple[np.ndarray, int]:
        """The MDB's bone table (B,) BONE and its absolute offset, parents checked."""
        head = self.table(mdb, known_part(MDB_HEADER), 1, "MDB header", mdb)[0]
        count = int(head["bone_count"])
        at = mdb + int(head["bones"])
        bones = self.table(at, BONE, count, "bone table", mdb + 8) if count else np.zeros(0, BONE)
        parents = bones["parent"].astype(np.int64)
        bad = np.flatnonzero((parents < -1) | (parents >= count) | (parents == np.arange(count)))
        if len(bad):
            b = int(bad[0])
            self.fail(at + BONE.itemsize * b + 12, f"bone {b}: parent {int(parents[b])}; expected -1 (the root) "
                                                   f"or another bone 0–{count - 1}")
        offsets = _widened(bones["x"], bones["y"], bones["z"])
        bad = np.flatnonzero(~np.isfinite(offsets).all(axis=1))
        if len(bad):
            b = int(bad[0])
            self.fail(at + BONE.itemsize * b, f"bone {b}: offset {offsets[b].tolist()} is not finite")
        big = np.argwhere(np.abs(offsets) > MAX_REST)
        if len(big):
            b, axis = (int(v) for v in big[0])
            self.fail(at + BONE.itemsize * b + 4 * axis, f"bone {b}: offset {offsets[b].tolist()}; expected at "
                                                         f"most ±{MAX_REST:g} model units")
        cycle = _in_cycle(parents)
        if len(cycle):
            b = int(cycle[0])
            self.fail(at + BONE.itemsize * b + 12, f"bone {b}: its parents lead back to it (a cycle); "
                                                   f"every bone must lead up to the root")
        return bones, at

    def mesh_headers(self, mdb: int):
        """``(offset of the mesh header, offset of the field giving it)`` for each mesh of the MDB, lazily
        (a hostile table of 65 535 offsets is stopped by the decode limit, not held as a list)."""
        head = self.table(mdb, known_part(MDB_HEADER), 1, "MDB header", mdb)[0]
        count = int(head["mesh_count"])
        table_at = mdb + MDB_HEADER.itemsize
        offsets = self.table(table_at, MESH_OFFSET, count, "mesh offset table", mdb + 10)
        for m in range(count):
            yield mdb + int(offsets[m]), table_at + MESH_OFFSET.itemsize * m

    def mesh(self, at: int, claim: int, bone_count: int, to_skeleton: np.ndarray) -> ModelMesh:
        """One mesh header and its tables -> a ModelMesh (joints mapped to skeleton positions)."""
        head = self.table(at, known_part(MESH_HEADER), 1, "mesh header", claim)[0]
        count = int(head["vertex_count"])
        vertex = self.variant.vertex
        if head["vertices"] == 0 or count == 0:
            return ModelMesh(_frozen(np.zeros((0, 3))), _frozen(np.zeros((0, 3), np.int64)), None, None, None,
                             int(head["texture"]))
        vertices = self.table(at + int(head["vertices"]), vertex, count, f"mesh at byte {at}: vertices", at + 20)
        positions = _widened(vertices["x"], vertices["y"], vertices["z"])
        positions *= self.variant.position_scale
        bad = np.flatnonzero(~np.isfinite(positions).all(axis=1))
        if len(bad):
            v = int(bad[0])
            self.fail(at + int(head["vertices"]) + vertex.itemsize * v, f"vertex {v}: position "
                                                                        f"{positions[v].tolist()} is not finite")
        triangles = self.strips(vertices["flag"].astype(np.int64), at + int(head["vertices"]), vertex.itemsize)
        colors = None
        if head["colors"]:
            raw = self.table(at + int(head["colors"]), COLOR, count, f"mesh at byte {at}: colours", at + 12)["rgba"]
            colors = raw.astype(np.float32) / np.float32(COLOR_SCALE)
            bright = np.flatnonzero((raw > COLOR_SCALE).any(axis=1))
            if len(bright):
                self.warn(at + int(head["colors"]) + 4 * int(bright[0]),
                          f"{len(bright)} vertex colours are brighter than 128 (full intensity); drawn at full "
                          f"intensity")
                colors = np.minimum(colors, np.float32(1.0))
        joints = weights = None
        if head["weights"]:
            joints, weights = self.weights(at + int(head["weights"]), count, bone_count, to_skeleton, at + 16)
        uvs = None
        if head["uvs"]:
            raw = self.table(at + int(head["uvs"]), UV, count, f"mesh at byte {at}: UVs", at + 8)
            uvs = np.column_stack([raw["u"], raw["v"]]).astype(np.float32) / np.float32(UV_SCALE)
        return ModelMesh(_frozen(positions), _frozen(triangles), _frozen(colors), _frozen(joints), _frozen(weights),
                         int(head["texture"]), _frozen(uvs), _frozen(self.normals(head, at, count)))

    def normals(self, head, at: int, count: int) -> np.ndarray | None:
        """An MD mesh's unit normals (V, 3), each s8 mapped -128…127 to -1…1 and normalised, as the add-on's
        importer maps them [tool]; None without a table. An SCR's table is not read (its layout is not
        known), with a warning."""
        if not head["normals"]:
            return None
        if self.variant.name != "MD":
            self.warn(at + 4, "an SCR mesh's normal table is not read (its layout is not known); normals "
                              "come from the triangles")
            return None
        raw = self.table(at + int(head["normals"]), NORMAL, count, f"mesh at byte {at}: normals", at + 4)["xyz"]
        mapped = (raw.astype(np.float32) + np.float32(128)) / np.float32(127.5) - np.float32(1)
        return mapped / np.linalg.norm(mapped, axis=1, keepdims=True)     # never 0: no byte maps to 0

    def strips(self, flags: np.ndarray, at: int, stride: int) -> np.ndarray:
        """Strip flags (V,) -> triangles (T, 3) int64: vertex k closes (k−2, k−1, k) or (k−1, k−2, k)."""
        k = np.arange(len(flags))
        closes = ((flags == STRIP_FRONT) | (flags == STRIP_BACK))
        early = np.flatnonzero(closes & (k < 2))
        if len(early):
            self.warn(at + stride * int(early[0]), f"vertex {int(early[0])} closes a triangle but fewer than two "
                                                   f"vertices come before it; no triangle")
        unknown = np.flatnonzero(~closes & (flags != STRIP_RESTART))
        if len(unknown):
            v = int(unknown[0])
            self.warn(at + stride * v, f"{len(unknown)} vertices have a strip flag other than 0, 1 or 0x8000 "
                                       f"(first: vertex {v}, 0x{int(flags[v]):x}); they make no triangle")
        k = k[closes & (k >= 2)]
        front = flags[k] == STRIP_FRONT
        first = np.where(front, k - 2, k - 1)
        second = np.where(front, k - 1, k - 2)
        return np.stack([first, second, k], axis=1).astype(np.int64)

    def weights(self, offset: int, count: int, bone_count: int, to_skeleton: np.ndarray,
                claim: int) -> tuple[np.ndarray, np.ndarray]:
        records = self.table(offset, WEIGHT, count, f"weights at byte {offset}", claim)
        index = records["bones"].astype(np.int64)
        raw = records["weights"].astype(np.float32)
        if self.ps2:
            index = np.round(index / PS2_INDEX_SCALE).astype(np.int64)
            weights = raw / np.float32(PS2_WEIGHT_SCALE)
        else:
            weights = raw / np.float32(WEIGHT_SCALE)
        used = raw > 0
        bad = np.argwhere(used & (index >= bone_count))
        if len(bad):
            v, slot = (int(x) for x in bad[0])
            self.fail(offset + WEIGHT.itemsize * v + 1 + slot,
                      f"vertex {v}: weight slot {slot} names bone {int(index[v, slot])}, but the MDB has "
                      f"{bone_count} bones" + ("" if self.ps2 else " (a PS2 file? those store index × 4)"))
        beyond = used & (index >= len(to_skeleton))
        if beyond.any():
            v = int(np.argwhere(beyond)[0][0])
            self.warn(offset + WEIGHT.itemsize * v, f"{int(beyond.sum())} weights name bones the chosen skeleton "
                                                    f"lacks; left out")
            used &= ~beyond
        lookup = np.append(to_skeleton, -1)                 # an unused slot's index may be anything
        joints = lookup[np.where(used, index, len(to_skeleton))]
        weights = np.where(used, weights, np.float32(0)).astype(np.float32)
        total = weights.sum(axis=1)
        off = np.flatnonzero((total > 0) & (np.abs(total - 1) > 3 / WEIGHT_SCALE))
        if len(off):
            v = int(off[0])
            self.warn(offset + WEIGHT.itemsize * v, f"the weights of {len(off)} vertices do not sum to 1 (first: "
                                                    f"vertex {v}, {float(total[v]):.3g}); divided by their sum when "
                                                    "skinned, as Blender does")
        return joints.astype(np.int64), weights


def _in_cycle(parents: np.ndarray) -> np.ndarray:
    """Bones (sorted) whose parent chain never reaches the root, by pointer jumping: O(B log B)."""
    count = len(parents)
    up = np.append(np.where(parents < 0, count, parents), count)   # count: the root, its own parent
    for _ in range(max(1, math.ceil(math.log2(count + 1))) + 1):
        up = up[up]
    return np.flatnonzero(up[:count] != count)


def _vec(v) -> str:
    return "(" + ", ".join(f"{float(x):.4g}" for x in v) + ")"


def _frozen(a):
    if a is not None:
        a.setflags(write=False)
    return a


def _widened(*columns) -> np.ndarray:
    """(N, k) float64 of the file's float32 (or int16) columns. A signalling NaN in the file
    becomes a quiet one here without numpy's "invalid value" warning: the reader's own
    finiteness check then names the byte."""
    with np.errstate(invalid="ignore"):
        return np.stack(columns, axis=1).astype(np.float64)
