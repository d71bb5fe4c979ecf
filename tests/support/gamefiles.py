"""Game files built by hand with ``struct`` from docs/model-format.md's tables, without our writers.

    hand_mdb / hand_container ──▶ .mdb / .md / .scr bytes      hand_dat ──▶ .dat bytes

A reader and a writer written together can agree on the same mistake; these
builders follow the documented tables field by field instead.
"""

from __future__ import annotations

import struct

RESTART = 0x8000


def hand_mdb(bones, vertices, *, colors=None, weights=None, texture=7, scr=False, mesh_at=None, uvs=None,
             normals=None) -> bytes:
    """An MDB: 32-byte header, one mesh offset at 32, bones at 48, the mesh header at 48 + 16·B.

    ``bones``: [(x, y, z, parent)]; ``vertices``: [(x, y, z, flag)];
    ``colors``: [(r, g, b, a)] bytes; ``weights``: [((b0, b1, b2), (w0, w1, w2))];
    ``uvs``: [(u, v)] i16 as stored; ``normals``: [(x, y, z)] s8 as stored (then a pad byte).
    """
    bones_at = 48
    mesh_at = bones_at + 16 * len(bones) if mesh_at is None else mesh_at
    vertex_format, stride = ("<hhhH", 8) if scr else ("<fffI", 16)
    tables = b"".join(struct.pack(vertex_format, *v) for v in vertices)
    vertices_off = 32
    colors_off = weights_off = uvs_off = normals_off = 0
    if normals is not None:
        normals_off = vertices_off + len(tables)
        tables += b"".join(struct.pack("<bbbx", *n) for n in normals)
    if uvs is not None:
        uvs_off = vertices_off + len(tables)
        tables += b"".join(struct.pack("<hh", *uv) for uv in uvs)
    if colors is not None:
        colors_off = vertices_off + len(tables)
        tables += b"".join(bytes(c) for c in colors)
    if weights is not None:
        weights_off = vertices_off + len(tables)
        tables += b"".join(bytes([0, *b, *w, 0]) for b, w in weights)
    out = b"mdb\0" + struct.pack("<IHH", bones_at, len(bones), 1) + bytes(20)
    out += struct.pack("<I", mesh_at) + bytes(12)
    out += b"".join(struct.pack("<fffi", *b) for b in bones)
    out += bytes(mesh_at - len(out))
    out += struct.pack("<IIIIIHH", vertices_off, normals_off, uvs_off, colors_off, weights_off, len(vertices),
                       texture) + bytes(8)
    return out + tables


def hand_container(mdbs, *, version=0, placements=None) -> bytes:
    """'scr\\0', u32 version, u32 count, u32 0, offsets at 16; entries first, then their MDBs.

    Each MD entry is 64 bytes: i32 MDB offset (from the entry), u32, scale, rotation,
    location (3 × f32 each), 20 bytes; an SCR entry 52: i32, 18 bytes, location,
    rotation, scale (3 × i16 / 4096 each), 12 bytes.
    """
    size = 64 if version == 0 else 52
    table_end = 16 + 4 * len(mdbs)
    entries_at = [table_end + size * i for i in range(len(mdbs))]
    mdb_at = []
    at = table_end + size * len(mdbs)
    for mdb in mdbs:
        mdb_at.append(at)
        at += len(mdb)
    out = b"scr\0" + struct.pack("<III", version, len(mdbs), 0) + b"".join(struct.pack("<I", e) for e in entries_at)
    for i, e in enumerate(entries_at):
        scale, rotation, location = (placements or {}).get(i, ((1, 1, 1), (0, 0, 0), (0, 0, 0)))
        if version == 0:
            out += struct.pack("<iI9f", mdb_at[i] - e, 0, *scale, *rotation, *location) + bytes(20)
        else:
            q = [round(v * 4096) for v in (*location, *rotation, *scale)]
            out += struct.pack("<i", mdb_at[i] - e) + bytes(18) + struct.pack("<9h", *q) + bytes(12)
    return out + b"".join(mdbs)


def hand_dat(members, *, trailer_tag=b"ROF\0", blank=()) -> bytes:
    """A DAT: u32 count (members + the ROF trailer), one u32 offset each, one 4-byte tag each,
    5 × u32 flags, then per member a 32-byte header and its data, then the trailer's header and body.

    ``members``: [(tag bytes, data)]; indices in ``blank`` get offset 0 (an empty slot).
    """
    count = len(members) + 1
    tables = 4 + 8 * count + 20
    offsets, body, at = [], b"", tables
    for _, data in members:
        at += 32
        offsets.append(at)
        body += bytes(range(32)) + data            # a header whose content the reader must skip
        at += len(data)
    trailer = at + 32
    body += bytes(32) + b"RUNOFS64" + struct.pack(f"<{count}Q", *offsets, trailer)
    offsets = [0 if i in blank else o for i, o in enumerate(offsets)]
    tags = b"".join(tag.ljust(4, b"\0") for tag, _ in members) + trailer_tag
    out = struct.pack(f"<I{count}I", count, *offsets, trailer) + tags + struct.pack("<5I", 1, 2, 3, 4, 5)
    return out + body
