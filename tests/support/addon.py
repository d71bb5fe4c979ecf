"""What the Okami HD add-on's model importer does with a file's bytes, for tests.

The add-on (``akitotheanimator/Okami-HD-Tools``, ``Okami_MD_Studio/md.py``,
``import_model`` and ``import_mdb``) reads a model into Blender. Where it
fails is in the bytes, not in Blender: it indexes per-vertex lists (UVs,
colours) by vertex number, so a table it does not find leaves a list too
short (IndexError); it looks a bone's parent up by creation order; it builds
a normal with ``Vector(x, z, y)``, three arguments, which Blender's
``mathutils.Vector`` refuses (TypeError). :func:`addon_import` walks a file
the way the importer does, written here with ``struct`` from that layout (not
with preview.model), and raises :class:`ImportFailure` where the importer
would stop. What it returns is what the importer would give Blender.
"""

from __future__ import annotations

import struct


class ImportFailure(Exception):
    """Where the add-on's importer would stop, and the Python error it would raise."""


def addon_import(data: bytes) -> list[dict]:
    """The objects the importer would make: one dict per MDB it reads, with ``bones`` ({Blender name: head
    (x, y, z) in Blender's axes}), ``vertices`` [(x, y, z)] in Blender's axes, ``faces`` [(a, b, c)],
    ``uvs`` [(u, v)] as Blender gets them, ``colors`` [(r, g, b, a)], ``weights`` [(groups, weights)]."""
    magic = data[:4]
    if magic == b"mdb\0":
        return [_import_mdb(data, {"root": (0.0, 0.0, 0.0)}, ["root"], scr=False)]
    if magic != b"scr\0":
        raise ImportFailure("not a valid model file")
    version, count = struct.unpack_from("<II", data, 4)
    offsets = list(struct.unpack_from(f"<{count}I", data, 16)) + [-1]
    shared_bones, shared_order = {"root": (0.0, 0.0, 0.0)}, ["root"]
    out = []
    for i in range(count):
        if offsets[i + 1] != -1:
            end = offsets[i + 1] + struct.unpack_from("<i", data, offsets[i + 1])[0]
        else:
            end = offsets[0]
        start = offsets[i] + struct.unpack_from("<i", data, offsets[i])[0]
        stream = data[start:] if end < start else data[start:end]     # file.read(negative) reads to the end
        if version == 0:                 # an MD: one armature for all entries
            out.append(_import_mdb(stream, shared_bones, shared_order, scr=False))
        else:                            # an SCR: an armature per entry, vertices as i16 / 100
            out.append(_import_mdb(stream, {"root": (0.0, 0.0, 0.0)}, ["root"], scr=True))
    return out


def _import_mdb(stream: bytes, bones: dict, order: list, *, scr: bool) -> dict:
    if stream[:4] != b"mdb\0":
        raise ImportFailure("not a valid mdb file")
    bones_at, bone_count, mesh_count = struct.unpack_from("<IHH", stream, 4)
    mesh_offsets = struct.unpack_from(f"<{mesh_count}I", stream, 32)
    for i in range(bone_count):
        x, y, z, parent = struct.unpack_from("<fffi", stream, bones_at + 16 * i)
        name = str(i + 1)
        if name in bones:
            continue
        if not 0 <= parent + 1 < len(order):         # edit_bones[parent + 1]: by creation order
            raise ImportFailure(f"IndexError: bone {i}'s parent {parent} is not made yet (edit_bones[{parent + 1}])")
        px, py, pz = bones[order[parent + 1]]
        bones[name] = (x + px, -z + py, y + pz)
        order.append(name)
    vertices, faces, uvs, colors, weights = [], [], [], [], []
    for m, at in enumerate(mesh_offsets):
        v_off, n_off, uv_off, c_off, w_off, count, _texture = struct.unpack_from("<IIIIIHH", stream, at)
        if v_off:
            fmt, size = ("<hhhH", 8) if scr else ("<fffI", 16)
            for k in range(count):
                x, y, z, flag = struct.unpack_from(fmt, stream, at + v_off + size * k)
                if scr:
                    x, y, z = x / 100, y / 100, z / 100
                vertices.append((x, -z, y))
                n = len(vertices)
                if flag in (0, 1):
                    if n < 3:
                        raise ImportFailure(f"mesh {m}: vertex {k} closes a face before three vertices exist")
                    faces.append((n - 3, n - 2, n - 1) if flag == 0 else (n - 2, n - 3, n - 1))
        if n_off:
            raise ImportFailure(f"mesh {m}: a normal table; the importer's Vector(x * -1, z, y * -1) raises "
                                "TypeError (Vector takes one sequence)")
        if uv_off:
            for k in range(count):
                u, v = struct.unpack_from("<hh", stream, at + uv_off + 4 * k)
                uvs.append((u / 4096.0, v / 4096.0 * -1))
        if c_off:
            for k in range(count):
                colors.append(tuple(b / 128 for b in stream[at + c_off + 4 * k:at + c_off + 4 * k + 4]))
        if w_off:
            for k in range(count):
                record = stream[at + w_off + 8 * k:at + w_off + 8 * k + 8]
                weights.append(([str(b + 1) for b in record[1:4]], [w / 255.0 for w in record[4:7]]))
    for face in faces:                                   # uv_layer.data[loop].uv = uvs[vertex]
        for vi in face:
            if vi >= len(uvs):
                raise ImportFailure(f"IndexError: vertex {vi} has no UV (the UV tables hold {len(uvs)})")
    if len(colors) < len(vertices):                      # color_layer.data[i].color = colors[i]
        raise ImportFailure(f"IndexError: vertex {len(colors)} has no colour (the colour tables hold {len(colors)})")
    if weights and len(weights) != len(vertices):        # group.add([i], ...): weights land on vertex i
        raise ImportFailure(f"{len(weights)} weight records for {len(vertices)} vertices: a mesh without a weight "
                            "table shifts the later meshes' weights onto other vertices")
    return {"bones": dict(bones), "vertices": vertices, "faces": faces, "uvs": uvs, "colors": colors,
            "weights": weights}
