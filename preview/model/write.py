"""Write model files from tables: bones, meshes ──write_mdb / write_container──▶ bytes
(tests and the bundled assets build their files with these).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from preview.model.layout import (
    BONE,
    COLOR,
    CONTAINER_HEADER,
    CONTAINER_MAGIC,
    ENTRY_OFFSET,
    MDB_HEADER,
    MDB_MAGIC,
    MESH_HEADER,
    MESH_OFFSET,
    STRIP_BACK,
    STRIP_FRONT,
    STRIP_RESTART,
    UV,
    VARIANTS,
    WEIGHT,
)

# --------------------------------------------------------------------------
# Writing (tests and the bundled assets build their files with these).


@dataclass
class MeshTables:
    """One mesh as the file stores it.

    ``vertices``: (V,) :data:`MD_VERTEX` (or :data:`SCR_VERTEX` in an SCR)
    with the strip flags; ``colors``: (V, 4) uint8 or None (written as the
    exporter's 0x80 grey-white); ``weights``: (V,) :data:`WEIGHT` or None;
    ``texture``: the texture index; ``uvs``: (V,) :data:`UV` or None
    (written as zeros).
    """

    vertices: np.ndarray
    colors: np.ndarray | None = None
    weights: np.ndarray | None = None
    texture: int = 0
    uvs: np.ndarray | None = None


def strip_flags(strips: Sequence[int]) -> np.ndarray:
    """Flags for consecutive strips of these lengths: two restarts, then FRONT, BACK, FRONT, … each.

    A strip ``a b c d`` so flagged makes the triangles (a, b, c) and (c, b, d).
    """
    flags = []
    for length in strips:
        flags += [STRIP_RESTART, STRIP_RESTART][:length] + [STRIP_FRONT if k % 2 == 0 else STRIP_BACK
                                                             for k in range(max(length - 2, 0))]
    return np.array(flags, dtype=np.int64)


def write_mdb(bones: np.ndarray, meshes: Sequence[MeshTables]) -> bytes:
    """An MDB: header, mesh offsets, the bone table (:data:`BONE`), then each mesh's header and tables.

    Laid out as the Okami HD add-on's exporter writes one, so that its
    importer reads it (``docs/model-format.md``, "What the add-on's importer
    needs"): tables at multiples of 16; every mesh with vertices, a UV table
    and a colour table; a weight table in every mesh when any has one (a
    mesh without weights gets unweighted records); no normal table. Raises
    ValueError for a bone whose parent comes after it, which that importer
    cannot place.
    """
    parents = np.asarray(bones, dtype=BONE)["parent"]
    late = np.flatnonzero(parents >= np.arange(len(parents)))
    if len(late):
        b = int(late[0])
        raise ValueError(f"bone {b}'s parent {int(parents[b])} does not come before it; the add-on's importer "
                         "needs every parent listed first")
    weighted = any(mesh.weights is not None for mesh in meshes)
    out = bytearray(MDB_HEADER.itemsize + MESH_OFFSET.itemsize * len(meshes))
    _align(out)
    head = np.zeros(1, MDB_HEADER)
    head[0]["magic"], head[0]["bones"] = MDB_MAGIC, len(out)
    head[0]["bone_count"], head[0]["mesh_count"] = len(bones), len(meshes)
    out += np.asarray(bones, dtype=BONE).tobytes()
    offsets = np.zeros(len(meshes), MESH_OFFSET)
    for m, mesh in enumerate(meshes):
        _align(out)
        at = offsets[m] = len(out)
        header = np.zeros(1, MESH_HEADER)
        out += bytes(MESH_HEADER.itemsize)
        header[0]["vertex_count"], header[0]["texture"] = len(mesh.vertices), mesh.texture
        header[0]["vertices"] = len(out) - at
        out += mesh.vertices.tobytes()
        n = len(mesh.vertices)
        uvs = np.zeros(n, UV) if mesh.uvs is None else mesh.uvs
        colors = _colors(np.full((n, 4), 128, np.uint8) if mesh.colors is None else mesh.colors)
        weights = np.zeros(n, WEIGHT) if mesh.weights is None and weighted else mesh.weights
        for key, table in (("uvs", uvs), ("colors", colors), ("weights", weights)):
            if table is not None:
                _align(out)
                header[0][key] = len(out) - at
                out += np.asarray(table).tobytes()
        out[at:at + MESH_HEADER.itemsize] = header.tobytes()
    out[:MDB_HEADER.itemsize] = head.tobytes()
    out[MDB_HEADER.itemsize:MDB_HEADER.itemsize + offsets.nbytes] = offsets.tobytes()
    _align(out)
    return bytes(out)


def write_container(mdbs: Sequence[bytes], *, version: int = 0, entries: np.ndarray | None = None) -> bytes:
    """An MD (``version`` 0) or SCR (1): header, entry offsets, the MDBs, then one entry each.

    ``entries``: (N,) records of the variant's entry dtype with the
    placements; default identity placements. Their ``mdb`` field is filled
    in (negative: the MDBs come first, as the game's exporter writes them).
    """
    variant = VARIANTS[version]
    if entries is None:
        entries = np.zeros(len(mdbs), variant.entry)
        entries["scale"] = round(1 / variant.placement_scale)
    entries = np.array(entries, dtype=variant.entry)
    out = bytearray(CONTAINER_HEADER.itemsize + ENTRY_OFFSET.itemsize * len(mdbs))
    head = np.zeros(1, CONTAINER_HEADER)
    head[0]["magic"], head[0]["version"], head[0]["entry_count"] = CONTAINER_MAGIC, version, len(mdbs)
    starts = []
    for mdb in mdbs:
        _align(out)
        starts.append(len(out))
        out += mdb
    _align(out)
    offsets = np.zeros(len(mdbs), ENTRY_OFFSET)
    for i, start in enumerate(starts):
        offsets[i] = len(out)
        entries[i]["mdb"] = start - len(out)
        out += entries[i:i + 1].tobytes()
    out[:CONTAINER_HEADER.itemsize] = head.tobytes()
    out[CONTAINER_HEADER.itemsize:CONTAINER_HEADER.itemsize + offsets.nbytes] = offsets.tobytes()
    return bytes(out)


def _colors(colors):
    if colors is None:
        return None
    table = np.zeros(len(colors), COLOR)
    table["rgba"] = colors
    return table


def _align(out: bytearray, to: int = 16) -> None:
    out += bytes(-len(out) % to)
