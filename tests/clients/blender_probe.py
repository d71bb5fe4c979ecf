"""Run inside Blender (``blender -b --factory-startup --python blender_probe.py -- JOBS.json OUT.json``).

Imports each file of JOBS.json with Blender's own importers and writes what Blender made of it to
OUT.json, in the file's axes (glTF: Y up, Blender's (x, y, z) is glTF's (x, −z, y)):

    {"kind": "gltf", "file": F, "frames": [f, …]}
        ──▶ {"rest": mesh vertices (V, 3) with the armature at rest, "bones": {name: rest head},
             "posed": {f: mesh vertices (V, 3) at frame f of the file},
             "images": {material: {"size": [w, h], "pixels": RGBA floats, bottom row first}}}
    {"kind": "bvh", "file": F, "frames": [f, …]}
        ──▶ {"heads": {f: {name: posed head (3,)}}, "rest": {name: [head, tail]}}

Vertices of all mesh objects, in the order of the file's primitives (Blender keeps a primitive's
vertices in order when it does not merge them, the importer's default).

Debian 12's Blender 3.4 runs on Debian's numpy 1.24, where ``np.bool`` is gone but its glTF importer
still names it, and its BVH importer opens files in mode ``'rU'``, which Python 3.11 refuses. Both
are mended here, in this process only, before any import: ``np.bool`` is ``bool`` again, and an
``open`` whose mode holds ``U`` is given the same mode without it.
"""

import builtins
import json
import sys

import bpy
import numpy as np

if not hasattr(np, "bool"):
    np.bool = bool

_open = builtins.open


def _open_without_u(file, mode="r", *args, **kwargs):
    if isinstance(mode, str) and "U" in mode:
        mode = mode.replace("U", "") or "r"
    return _open(file, mode, *args, **kwargs)


builtins.open = _open_without_u


def gltf_axes(v):
    """Blender's Z-up (x, y, z) back to the file's Y-up axes: (x, z, −y)."""
    v = np.asarray(v, dtype=np.float64).reshape(-1, 3)
    return np.column_stack([v[:, 0], v[:, 2], -v[:, 1]])


def fresh_scene():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.context.scene.render.fps = 30                 # the files' keys are at frame / 30 s
    bpy.context.scene.render.fps_base = 1.0


def mesh_vertices(objects):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    out = []
    for obj in objects:
        evaluated = obj.evaluated_get(depsgraph)
        mesh = evaluated.to_mesh()
        co = np.empty(len(mesh.vertices) * 3)
        mesh.vertices.foreach_get("co", co)
        m = np.array(evaluated.matrix_world)
        co = co.reshape(-1, 3) @ m[:3, :3].T + m[:3, 3]
        evaluated.to_mesh_clear()
        out.append(co)
    return gltf_axes(np.concatenate(out)).tolist()


def first_key(armature):
    action = armature.animation_data.action if armature and armature.animation_data else None
    return float(action.frame_range[0]) if action else 0.0


def probe_gltf(job):
    fresh_scene()
    bpy.ops.import_scene.gltf(filepath=job["file"])
    meshes = sorted((o for o in bpy.context.scene.objects if o.type == "MESH"), key=lambda o: o.name)
    armature = next((o for o in bpy.context.scene.objects if o.type == "ARMATURE"), None)
    scene = bpy.context.scene
    start = first_key(armature)
    result = {"posed": {}, "images": {}}
    for material in bpy.data.materials:
        for node in (material.node_tree.nodes if material.use_nodes else []):
            if node.type == "TEX_IMAGE" and node.image is not None:
                pixels = np.empty(len(node.image.pixels), dtype=np.float32)
                node.image.pixels.foreach_get(pixels)
                result["images"][material.name] = {"size": list(node.image.size), "pixels": pixels.tolist()}
    if armature is not None:
        m = np.array(armature.matrix_world)
        result["bones"] = {b.name: gltf_axes(m[:3, :3] @ np.array(b.head_local) + m[:3, 3])[0].tolist()
                           for b in armature.data.bones}
        armature.data.pose_position = "REST"
        scene.frame_set(int(start))
        result["rest"] = mesh_vertices(meshes)
        armature.data.pose_position = "POSE"
    for f in job["frames"]:
        scene.frame_set(int(round(start + f)))
        result["posed"][str(f)] = mesh_vertices(meshes)
    return result


def probe_bvh(job):
    fresh_scene()
    bpy.ops.import_anim.bvh(filepath=job["file"])
    (armature,) = [o for o in bpy.context.scene.objects if o.type == "ARMATURE"]
    m = np.array(armature.matrix_world)
    result = {"rest": {b.name: [list(b.head_local), list(b.tail_local)] for b in armature.data.bones}, "heads": {}}
    for f in job["frames"]:
        bpy.context.scene.frame_set(int(job.get("first", 1) + f))
        result["heads"][str(f)] = {p.name: (m[:3, :3] @ np.array(p.head) + m[:3, 3]).tolist()
                                   for p in armature.pose.bones}
    return result


def main():
    jobs_path, out_path = sys.argv[sys.argv.index("--") + 1:][:2]
    with _open(jobs_path) as f:
        jobs = json.load(f)
    results = []
    for job in jobs:
        try:
            results.append({"ok": True, **(probe_gltf(job) if job["kind"] == "gltf" else probe_bvh(job))})
        except Exception as exc:                            # reported to the test, which fails on it
            import traceback

            results.append({"ok": False, "error": f"{type(exc).__name__}: {exc}",
                            "traceback": traceback.format_exc()})
    with _open(out_path, "w") as f:
        json.dump(results, f)


main()
