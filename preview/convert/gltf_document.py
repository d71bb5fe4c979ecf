"""glTF 2.0 out: a posed skeleton, its stick figure and its motion as one document.

    (Motion, Skeleton, pose (F, B, 9), stick-figure mesh) ──gltf_document──▶ GLTF2 ──save_gltf──▶ .glb / .gltf

The caller poses the motion and builds the mesh (:func:`preview.convert.gltf.motion_to_gltf`
does both); this module imports nothing above the pose. Reading glTF is
:mod:`preview.skeletons.gltf`.

What an exported file holds:

* **nodes**: one per bone, in the skeleton's parents-first order, named after
  the bone, with the rest pose as translation / rotation (a quaternion made
  from the Euler XYZ rest angles with scipy) / scale. A bone's ``.mot`` index
  is kept in the node's ``extras`` as ``{"mot_index": i}``, and a bone marked
  ``"draw": false`` as ``{"draw": false}``, so reading the file back finds the
  mapping and the undrawn bones again. A skeleton whose ``world_placement`` is not the
  identity (a placement, Z up, units other than metres) gets one more node
  above the root holding it as a ``matrix``, which reading folds back into the
  placement; the skinned mesh's node stays a scene root, its vertices and bind
  matrices given in that node's frame (what Blender's importer needs for the
  right rest pose);
* **one skinned mesh** of the stick figure (the renderer's joint spheres and
  octahedral bones, in the bind pose), whose skin's joints are those nodes.
  Each vertex follows exactly one joint: a sphere its own joint, a bone's
  head and waist the parent joint and its tip the child joint, so a bone
  stays attached at both ends whatever the motion does to either (a position
  or scale curve on a child included), and Blender imports the skin as an
  armature;
* **one animation**: for each bone with a curve, one channel per animated
  property (translation, rotation, scale), LINEAR samplers keyed at every
  frame of the file, ``t = frame / 30`` seconds. The ``.mot`` curves are
  Hermite splines of Euler angles, which no glTF interpolation reproduces
  between keys (a CUBICSPLINE quaternion is not an Euler spline), so the
  curves are sampled once per frame instead; quaternions are sign-flipped
  where needed so that consecutive keys have a positive dot product, and
  translation and scale are sampled the same way for consistency.

pygltflib writes and reads the container; everything up to :func:`save_gltf`
is pure (arrays in, a GLTF2 object out).
"""

from __future__ import annotations

import os

import numpy as np
from scipy.spatial.transform import Rotation

from preview.errors import OutputError, SkeletonError
from preview.mot.layout import FPS
from preview.mot.motion import Motion
from preview.skeletons.limits import NO_INDEX

#: glTF component types and targets (from the specification's tables).
FLOAT, UNSIGNED_SHORT, UNSIGNED_INT = 5126, 5123, 5125
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
#: Animated property of each group of three ``.mot`` channels.
PATHS = ("translation", "rotation", "scale")


def srgb_to_linear(rgb: np.ndarray) -> np.ndarray:
    """Display (sRGB) colours in 0..1 to linear ones, as glTF's ``COLOR_0`` expects; any shape."""
    rgb = np.clip(np.asarray(rgb, dtype=np.float64), 0.0, 1.0)
    return np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)


def continuous_quaternions(quats: np.ndarray) -> np.ndarray:
    """Flip signs along axis 0 so that each quaternion has a positive dot product with the one before.

    ``quats``: (F, 4). q and −q are the same rotation, but a LINEAR sampler
    between them swings the long way round. Returns a new (F, 4) array.
    """
    quats = np.array(quats, dtype=np.float64)
    if len(quats) < 2:
        return quats
    dots = np.einsum("ij,ij->i", quats[1:], quats[:-1])
    signs = np.cumprod(np.where(dots < 0, -1.0, 1.0))
    quats[1:] *= signs[:, None]
    return quats


def rest_quaternions(euler_xyz: np.ndarray) -> np.ndarray:
    """Euler XYZ angles (..., 3) in radians (R = Rz·Ry·Rx) to glTF quaternions (..., 4) as x, y, z, w."""
    euler_xyz = np.asarray(euler_xyz, dtype=np.float64)
    flat = Rotation.from_euler("xyz", euler_xyz.reshape(-1, 3)).as_quat()
    return flat.reshape(*euler_xyz.shape[:-1], 4)


class _Blob:
    """The binary buffer of a glTF being built: accessors appended one after another, 4-byte aligned."""

    def __init__(self, gltf):
        self.gltf = gltf
        self.parts: list[bytes] = []
        self.length = 0

    def accessor(self, array: np.ndarray, type_: str, component: int, *, target: int | None = None,
                 bounds: bool = False) -> int:
        import pygltflib

        dtype = {FLOAT: "<f4", UNSIGNED_SHORT: "<u2", UNSIGNED_INT: "<u4"}[component]
        data = np.ascontiguousarray(array, dtype=dtype)
        raw = data.tobytes()
        self.gltf.bufferViews.append(pygltflib.BufferView(buffer=0, byteOffset=self.length,
                                                          byteLength=len(raw), target=target))
        self.parts.append(raw + b"\0" * (-len(raw) % 4))
        self.length += len(raw) + (-len(raw) % 4)
        rows = data.reshape(len(data), -1) if data.ndim > 1 else data.reshape(-1, 1)
        accessor = pygltflib.Accessor(bufferView=len(self.gltf.bufferViews) - 1, componentType=component,
                                      count=len(data), type=type_)
        if bounds and len(data):
            cast = float if component == FLOAT else int
            accessor.min = [cast(x) for x in rows.min(axis=0)]
            accessor.max = [cast(x) for x in rows.max(axis=0)]
        self.gltf.accessors.append(accessor)
        return len(self.gltf.accessors) - 1

    def image(self, rgba: np.ndarray) -> int:
        """A PNG of ``rgba`` (H, W, 4) uint8 in the buffer, as a glTF image; its index."""
        import io

        import pygltflib
        from PIL import Image

        out = io.BytesIO()
        Image.fromarray(np.ascontiguousarray(rgba, dtype=np.uint8), "RGBA").save(out, format="PNG")
        raw = out.getvalue()
        self.gltf.bufferViews.append(pygltflib.BufferView(buffer=0, byteOffset=self.length, byteLength=len(raw)))
        self.parts.append(raw + b"\0" * (-len(raw) % 4))
        self.length += len(raw) + (-len(raw) % 4)
        self.gltf.images.append(pygltflib.Image(bufferView=len(self.gltf.bufferViews) - 1, mimeType="image/png"))
        return len(self.gltf.images) - 1

    def finish(self) -> None:
        import pygltflib

        self.gltf.buffers = [pygltflib.Buffer(byteLength=self.length)]
        self.gltf.set_binary_blob(b"".join(self.parts))


def placement_nodes(placement: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """``placement`` (4, 4) affine as matrices of nodes that clients keep whole: ``(placement, None)`` when it
    is a translation, a turn and a scale along its own axes, else ``(outer, inner)`` with outer · inner =
    placement, outer a turn and scale (U·Σ, translation kept) and inner a pure turn (Vᵀ).

    Blender's objects and three.js's ``Object3D`` keep a node's matrix as translation, rotation and scale
    (three.js's ``Matrix4.decompose``): a sheared matrix loses its shear there, but a product of two nodes
    keeps it, as every parent chain does.
    """
    linear = placement[:3, :3]
    gram = linear.T @ linear
    if np.abs(gram - np.diag(np.diag(gram))).max() <= 1e-12 * max(float(np.abs(gram).max()), 1e-300):
        return placement, None
    u, sigma, vt = np.linalg.svd(linear)
    if np.linalg.det(vt) < 0:                   # the reflection goes to the outer node's scale
        vt[2] *= -1
        sigma = sigma * [1, 1, -1]
    outer, inner = np.eye(4), np.eye(4)
    outer[:3, :3], outer[:3, 3] = u * sigma, placement[:3, 3]
    inner[:3, :3] = vt
    return outer, inner


def check_bind_pose(skeleton) -> np.ndarray:
    """(B, 4, 4) rest world matrices; :class:`SkeletonError` when one cannot be inverted (a zero scale)."""
    from preview.posing.pose import Pose

    rest_world = Pose.rest(skeleton).world()[0]
    det = np.linalg.det(rest_world[:, :3, :3])
    if np.any(~np.isfinite(det) | (np.abs(det) < 1e-12)):
        bad = skeleton.names[int(np.flatnonzero(~np.isfinite(det) | (np.abs(det) < 1e-12))[0])]
        raise SkeletonError(f"bone {bad!r} has a zero scale in the rest pose; a glTF skin needs "
                            "invertible rest transforms", file=None)
    return rest_world


#: A primitive's joint index meaning "stays at rest" (:func:`gltf_document`): the unanimated node on top.
REST_JOINT = -1


def figure_primitive(mesh: dict) -> dict:
    """The stick figure (:func:`preview.convert.figure_mesh.bind_pose_mesh`, colours sRGB) as a primitive for
    :func:`gltf_document`: each vertex wholly on its one joint."""
    n = len(mesh["joint"])
    return {**mesh, "joints": np.column_stack([mesh["joint"], np.zeros((n, 3), np.int64)]),
            "weights": np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)), "material": "stick figure", "name": "stick figure"}


def gltf_document(motion: Motion, skeleton, frames: np.ndarray, pose: np.ndarray, channels, mesh=None, *,
                  name: str = "motion", generator: str = "mot-preview", primitives=None):
    """A glTF 2.0 document (``pygltflib.GLTF2``, buffer held as its binary blob) of a posed motion.

    ``motion``: the decoded ``.mot`` (its loop flag and frame count go into the
    animation's extras); ``skeleton``: the B bones; ``frames``: (F,) the frame
    numbers keyed, at ``frame / 30`` s; ``pose``: (F, B, 9) channel values at
    those frames and ``channels`` the sampled curves' keys
    (:func:`preview.posing.posed.motion_pose`); ``mesh``: the stick figure in the bind
    pose (:func:`preview.convert.figure_mesh.bind_pose_mesh`, colours sRGB), or
    ``primitives``: the meshes to skin instead, one dict each with
    ``position`` (V, 3) in the bind pose as drawn (``skeleton.world_placement``
    applied), ``normal`` (V, 3) unit, ``color`` (V, 3) sRGB, ``faces`` (T, 3),
    ``joints`` (V, 4) bone positions (:data:`REST_JOINT`: a node that never
    moves, for vertices that stay at rest), ``weights`` (V, 4) summing to 1,
    optionally ``uv`` (V, 2) (origin top-left), ``image`` (H, W, 4) uint8 RGBA, the texture of its
    material (embedded as PNG; with ``uv`` only), ``material`` and ``name``
    strings (primitives with the same material share one) and
    ``double_sided`` (whether that material shows back faces).
    ``name``: the animation's name; ``generator``: the asset's generator string.
    Raises :class:`SkeletonError` when a rest pose cannot be inverted.
    """
    import pygltflib

    if primitives is None:
        primitives = [figure_primitive(mesh)] if len(mesh["faces"]) else []
    rest = np.asarray(skeleton.rest, dtype=np.float64)
    rest_world = check_bind_pose(skeleton)

    gltf = pygltflib.GLTF2(asset=pygltflib.Asset(version="2.0", generator=generator))
    blob = _Blob(gltf)
    B = len(skeleton)
    children: list[list[int]] = [[] for _ in range(B)]
    for b, p in enumerate(skeleton.parents.tolist()):
        if p >= 0:
            children[p].append(b)
    rest_quats = rest_quaternions(rest[:, 3:6])
    for b, bone in enumerate(skeleton.names):
        node = pygltflib.Node(name=bone, children=children[b], translation=[float(x) for x in rest[b, 0:3]])
        if np.any(rest[b, 3:6] != 0):
            node.rotation = [float(x) for x in rest_quats[b]]
        if np.any(rest[b, 6:9] != 1):
            node.scale = [float(x) for x in rest[b, 6:9]]
        extras = {} if skeleton.indices[b] == NO_INDEX else {"mot_index": int(skeleton.indices[b])}
        if not skeleton.drawn[b]:
            extras["draw"] = False
        if extras:
            node.extras = extras
        gltf.nodes.append(node)

    roots = [b for b in range(B) if skeleton.parents[b] < 0]
    scene_nodes = list(roots)
    placement = skeleton.world_placement
    top_placement = None                              # the placement node the rig hangs from (the lower of two)
    if not np.array_equal(placement, np.eye(4)):
        # The rig's placement, up axis and units as one node above the root, so the
        # scene graph gives the same world positions (glTF is Y up, in metres) and
        # reading the file back folds it into the skeleton's placement again.
        outer, inner = placement_nodes(placement)
        gltf.nodes.append(pygltflib.Node(name=f"{skeleton.name} placement", children=list(roots),
                                         matrix=[float(x) for x in outer.T.reshape(16)]))
        if inner is not None:
            # Sheared: the turn under the stretch as a node of its own, the rig (and the rest joint) under it.
            gltf.nodes.append(pygltflib.Node(name=f"{skeleton.name} placement turn", children=list(roots),
                                             matrix=[float(x) for x in inner.T.reshape(16)]))
            gltf.nodes[-2].children = [len(gltf.nodes) - 1]
        scene_nodes = [len(gltf.nodes) - 1 - (inner is not None)]
        top_placement = len(gltf.nodes) - 1
    if primitives:
        # With a placement node, the vertices and bind matrices are given in that node's frame (the
        # skinned mesh's node stays a scene root, where glTF wants it): a joint's world matrix times its
        # inverse bind still takes a vertex to the same world position, and Blender, which takes the
        # bind pose as relative to the armature's parent (the placement node), gets the right rest pose
        # too; world-space binds turned and scaled its rest pose by the placement twice.
        placed = scene_nodes != roots
        frame = np.linalg.inv(placement) if placed else np.eye(4)
        if placed:
            primitives = [_in_frame(primitive, frame) for primitive in primitives]
        joint_nodes, binds, top = list(range(B)), list(frame @ rest_world), roots[0]
        if any(np.any(p["joints"] == REST_JOINT) for p in primitives):
            # Vertices that stay at rest follow a node above the whole rig that no channel moves (the
            # placement node, or an identity node made for them): bound where it is, it never moves them.
            if not placed:
                gltf.nodes.append(pygltflib.Node(name=f"{skeleton.name} rest", children=roots))
                scene_nodes = [len(gltf.nodes) - 1]
            top = top_placement if placed else scene_nodes[0]
            gltf.nodes[top].extras = {**(gltf.nodes[top].extras or {}), "rest_joint": True}   # not a bone
            joint_nodes.append(top)
            binds.append(np.eye(4))
        materials: dict[str, int] = {}
        built = [_primitive(blob, primitive, materials, gltf, B) for primitive in primitives]
        label = primitives[0].get("name", "mesh") if len(primitives) == 1 else "mesh"
        gltf.meshes.append(pygltflib.Mesh(name=f"{skeleton.name} {label}", primitives=built))
        # glTF column-major matrices: the transpose of each, flattened row by row.
        inverse_bind = np.linalg.inv(np.asarray(binds)).transpose(0, 2, 1).reshape(len(binds), 16)
        gltf.skins.append(pygltflib.Skin(name=skeleton.name, joints=joint_nodes, skeleton=top,
                                         inverseBindMatrices=blob.accessor(inverse_bind, "MAT4", FLOAT)))
        gltf.nodes.append(pygltflib.Node(name=gltf.meshes[0].name, mesh=0, skin=0))
        scene_nodes.append(len(gltf.nodes) - 1)
    gltf.scenes.append(pygltflib.Scene(name=skeleton.name, nodes=scene_nodes))
    gltf.scene = 0

    animated = sorted({(int(b), c // 3) for b, (_, c) in zip(skeleton.bones_for_indices(
        [k[0] for k in channels.keys]), channels.keys) if b >= 0})
    if animated:
        animation = pygltflib.Animation(name=name, extras={"fps": FPS, "loop": bool(motion.loop),
                                                           "frame_count": int(motion.frame_count)})
        times = blob.accessor(frames / FPS, "SCALAR", FLOAT, bounds=True)
        for bone, group in animated:
            values = pose[:, bone, 3 * group:3 * group + 3]
            if group == 1:
                values, type_ = continuous_quaternions(rest_quaternions(values)), "VEC4"
            else:
                type_ = "VEC3"
            animation.samplers.append(pygltflib.AnimationSampler(
                input=times, output=blob.accessor(values, type_, FLOAT), interpolation=pygltflib.ANIM_LINEAR))
            animation.channels.append(pygltflib.AnimationChannel(
                sampler=len(animation.samplers) - 1,
                target=pygltflib.AnimationChannelTarget(node=bone, path=PATHS[group])))
        gltf.animations.append(animation)
    blob.finish()
    return gltf


def _in_frame(primitive: dict, frame: np.ndarray) -> dict:
    """``primitive`` with its world positions and normals seen from ``frame`` (4, 4), an affine map."""
    linear = frame[:3, :3]
    normals = np.asarray(primitive["normal"], dtype=np.float64) @ np.linalg.inv(linear)   # inverse transpose
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return {**primitive, "position": np.asarray(primitive["position"], dtype=np.float64) @ linear.T + frame[:3, 3],
            "normal": normals}


def _primitive(blob: _Blob, primitive: dict, materials: dict, gltf, bones: int):
    """One primitive's accessors, and its material (made once per name)."""
    import pygltflib

    n = len(primitive["position"])
    joints = np.where(primitive["joints"] == REST_JOINT, bones, primitive["joints"])
    weights = np.array(primitive["weights"], dtype=np.float32)
    # Summing to 1 as float32 too: the rounding goes to each vertex's largest weight.
    weights[np.arange(n), weights.argmax(axis=1)] += np.float32(1) - weights.sum(axis=1, dtype=np.float32)
    attributes = pygltflib.Attributes(
        POSITION=blob.accessor(primitive["position"], "VEC3", FLOAT, target=ARRAY_BUFFER, bounds=True),
        NORMAL=blob.accessor(primitive["normal"], "VEC3", FLOAT, target=ARRAY_BUFFER),
        COLOR_0=blob.accessor(srgb_to_linear(primitive["color"]), "VEC3", FLOAT, target=ARRAY_BUFFER),
        JOINTS_0=blob.accessor(joints, "VEC4", UNSIGNED_SHORT, target=ARRAY_BUFFER),
        WEIGHTS_0=blob.accessor(weights, "VEC4", FLOAT, target=ARRAY_BUFFER))
    if primitive.get("uv") is not None:
        attributes.TEXCOORD_0 = blob.accessor(primitive["uv"], "VEC2", FLOAT, target=ARRAY_BUFFER)
    index_type = UNSIGNED_SHORT if n < 65536 else UNSIGNED_INT
    indices = blob.accessor(np.asarray(primitive["faces"]).reshape(-1), "SCALAR", index_type,
                            target=ELEMENT_ARRAY_BUFFER)
    material = primitive.get("material", "mesh")
    if material not in materials:
        materials[material] = len(gltf.materials)
        pbr = pygltflib.PbrMetallicRoughness(baseColorFactor=[1.0, 1.0, 1.0, 1.0], metallicFactor=0.0,
                                             roughnessFactor=0.8)
        if primitive.get("image") is not None and primitive.get("uv") is not None:
            # The image multiplies the vertex colours (glTF's base colour is texture × COLOR_0); the default
            # sampler repeats, as UVs past 0..1 ask.
            gltf.textures.append(pygltflib.Texture(source=blob.image(primitive["image"])))
            pbr.baseColorTexture = pygltflib.TextureInfo(index=len(gltf.textures) - 1)
        gltf.materials.append(pygltflib.Material(name=material, doubleSided=bool(primitive.get("double_sided", False)),
                                                 pbrMetallicRoughness=pbr))
    return pygltflib.Primitive(attributes=attributes, indices=indices, material=materials[material],
                               mode=pygltflib.TRIANGLES)


def gltf_bytes(gltf, binary: bool = True) -> bytes:
    """The document as a ``.glb`` (``binary``) or as ``.gltf`` JSON with the buffer inline as a data URI."""
    import pygltflib

    if binary:
        return b"".join(gltf.save_to_bytes())
    inline = pygltflib.GLTF2.from_json(gltf.to_json())
    inline.set_binary_blob(gltf.binary_blob())
    inline.convert_buffers(pygltflib.BufferFormat.DATAURI)
    return inline.to_json(indent=1).encode("utf-8")


def save_gltf(gltf, target: str) -> None:
    """Write ``gltf`` to ``target`` (``.glb`` binary, ``.gltf`` JSON), never half-written.

    Raises :class:`OutputError` for any other extension.
    """
    from preview.files.atomic import write_bytes_atomically

    suffix = os.path.splitext(target)[1].lower()
    if suffix not in (".glb", ".gltf"):
        raise OutputError(f"expected a .glb (or .gltf) file name, found the extension {suffix or '(none)'!r}",
                          file=target)
    write_bytes_atomically(target, gltf_bytes(gltf, binary=suffix == ".glb"))
