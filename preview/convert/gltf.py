"""glTF 2.0: a motion posed and written out, a bone hierarchy read in (the names callers import).

    Motion + Skeleton ──pipeline.motion_pose──▶ pose ──gltf_export.gltf_document──▶ GLTF2 ──save_gltf──▶ .glb / .gltf
    Motion + Model ──model_motion_to_gltf (model_primitives: skin.Skin)──▶ the same, the model's meshes skinned
    .glb / .gltf / .vrm ──skeletons.gltf.read_gltf_skeleton──▶ skeleton file dict

This module only joins the steps: it poses the motion and builds the stick-figure
mesh, and the export (:mod:`preview.convert.gltf_document`, which imports nothing above
the pose) writes them. What the file holds is described there; the import side
is :mod:`preview.skeletons.gltf`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from preview.convert.gltf_document import REST_JOINT, check_bind_pose, gltf_document, srgb_to_linear
from preview.log import warn as log_warn
from preview.mot.motion import Motion


def stick_figure_mesh(skeleton, positions: np.ndarray | None = None) -> dict:
    """The stick figure in the skeleton's rest (bind) pose, each vertex bound to one bone.

    ``positions``: (F, B, 3) posed joint positions in model units, used only
    to size the joints as the renderer would (default: the rest pose).
    Returns float64 ``{"position": (V, 3) model units, "normal": (V, 3) unit
    vectors, "color": (V, 3) linear RGB in 0..1}`` and int64 ``{"joint": (V,)
    the bone (position in the skeleton) each vertex follows, "faces": (T, 3)
    vertex indices}`` (:func:`preview.convert.figure_mesh.bind_pose_mesh`, colours linear).
    """
    mesh = _figure_mesh(skeleton, positions)
    return {**mesh, "color": srgb_to_linear(mesh["color"])}


def _figure_mesh(skeleton, pose=None) -> dict:
    """The sRGB stick-figure mesh of ``skeleton``'s drawn bones, joints sized for ``pose``: a
    :class:`~preview.posing.pose.Pose` (its joints made a chunk at a time), (F, B, 3) positions, or None
    (the rest pose)."""
    from preview.convert.figure_mesh import bind_pose_mesh as mesh_of
    from preview.posing.pose import Pose
    from preview.render.motion import drawn_figure
    from preview.view.figure import default_radii, figure_size, radii_from
    from preview.view.summary import summarise

    rest = Pose.rest(skeleton).joints()                                     # (1, B, 3)
    keep = np.flatnonzero(skeleton.drawn)
    if len(keep) == 0:
        return mesh_of(keep, rest[:, :0], np.zeros(0, dtype=np.int64), np.zeros((0, 3)), np.zeros(0))
    rest_d, parents_d, colors_d, radii_d = drawn_figure(rest, skeleton)
    if not isinstance(pose, Pose):
        posed_d = rest_d if pose is None else drawn_figure(np.asarray(pose), skeleton).positions
        return mesh_of(keep, rest_d, parents_d, colors_d, default_radii(posed_d, parents_d, radii_d))
    # The joint sizes a render would give, from per-frame reductions: the (F, B, 3) joints are not held.
    summary = summarise(((first, part.joints()[:, keep]) for first, part in pose.chunks()), parents_d)
    return mesh_of(keep, rest_d, parents_d, colors_d,
                   radii_from(summary.lengths, figure_size(summary.proxy()), parents_d, radii_d))


def motion_to_gltf(motion: Motion, skeleton, *, name: str = "motion",
                   warn: Callable[[str], None] | None = log_warn):
    """A glTF 2.0 document (``pygltflib.GLTF2``, buffer held as its binary blob) of a posed motion.

    ``motion``: the decoded ``.mot``; ``skeleton``: the bones it animates;
    ``name``: the animation's name (e.g. the file's stem). Every frame
    ``0 … frame_count − 1`` becomes a key at ``frame / 30`` s (see
    :mod:`preview.convert.gltf_document` for what is written and why). Curves for bones the skeleton
    lacks and non-finite samples are reported through ``warn``. Raises
    :class:`SkeletonError` when a rest pose cannot be inverted (a zero scale),
    which a skin's bind matrices need.
    """
    from preview import __version__
    from preview.posing.pose import Pose
    from preview.posing.posed import motion_pose
    from preview.posing.sample import default_frames

    frames = default_frames(motion)
    pose, channels = motion_pose(motion, skeleton, frames, warn=warn)       # (F, B, 9)
    check_bind_pose(skeleton)
    mesh = _figure_mesh(skeleton, Pose.of(skeleton, pose))        # joint sizes from the pose a chunk at a time
    return gltf_document(motion, skeleton, frames, pose, channels, mesh, name=name,
                         generator=f"mot-preview {__version__}")


def model_primitives(model, skeleton=None, *, warn: Callable[[str], None] | None = log_warn,
                     source: str | None = None, textures: dict | None = None) -> list[dict]:
    """A game model's meshes as primitives for :func:`preview.convert.gltf_document.gltf_document`, one per mesh.

    Skinned as the preview skins them (:class:`~preview.posing.skin.Skin`): weights
    divided by their sum, a vertex with none at rest (:data:`REST_JOINT`), a
    bone named twice in a vertex's slots counted once. Positions in the bind
    pose seen through ``skeleton.world_placement`` (``skeleton``: the model's
    own, with ``--up``/``--scale`` applied; default ``model.skeleton``);
    normals the file's where every vertex of the mesh has one, else made from
    the triangles (the copies of a point that strips store once per strip
    sharing one; a vertex on no triangle with an area gets +Y); colours the
    vertex colours (sRGB, white without); UVs where the file has them; one
    material per texture index, double-sided unless the surface is closed, textured with
    ``textures[index]`` ((H, W, 4) uint8, :func:`preview.model.texture.read_texture`) where given.
    Raises :class:`~preview.errors.ModelFormatError` naming ``source`` when there
    is nothing to draw.
    """
    from preview.render.motion import model_skin

    skeleton = model.skeleton if skeleton is None else skeleton
    skin = model_skin(model, warn=warn, source=source)
    placement = np.asarray(skeleton.world_placement, dtype=np.float64)
    linear = placement[:3, :3]
    positions = skin.positions @ linear.T + placement[:3, 3]
    made = skin.normals(positions)
    made[np.linalg.norm(made, axis=1) == 0] = (0.0, 1.0, 0.0)
    joints, weights = _merged_slots(skin.joints, skin.weights)
    if skin.rest is not None:
        joints[skin.rest], weights[skin.rest] = (REST_JOINT, 0, 0, 0), (1.0, 0.0, 0.0, 0.0)
    out, first, corner = [], 0, 0
    for mesh in model.meshes:
        n, t = len(mesh.positions), len(mesh.triangles)
        part = slice(first, first + n)
        normals = made[part]
        if mesh.normals is not None:
            turned = np.asarray(mesh.normals, dtype=np.float64) @ np.linalg.inv(linear)
            normals = turned / np.linalg.norm(turned, axis=1, keepdims=True)
        if t:
            out.append({"position": positions[part], "normal": normals, "color": skin.colors[part],
                        "faces": skin.triangles[corner:corner + t] - first, "joints": joints[part],
                        "weights": weights[part], "uv": mesh.uvs, "material": f"texture {mesh.texture}",
                        "image": (textures or {}).get(mesh.texture),
                        "name": "mesh", "double_sided": not skin.closed})
        first, corner = first + n, corner + t
    return out


def _merged_slots(joints: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(V, 3) joints and weights as (V, 4) glTF slots, a joint named in two slots once (weights added)."""
    joints = np.column_stack([joints, np.zeros(len(joints), np.int64)])
    weights = np.column_stack([weights, np.zeros(len(weights))])
    for a, b in ((0, 1), (0, 2), (1, 2)):
        same = (joints[:, a] == joints[:, b]) & (weights[:, a] > 0) & (weights[:, b] > 0)
        weights[same, a] += weights[same, b]
        weights[same, b], joints[same, b] = 0.0, 0
    return joints, weights


def model_motion_to_gltf(motion: Motion, model, skeleton=None, *, name: str = "motion",
                         warn: Callable[[str], None] | None = log_warn, source: str | None = None,
                         textures: dict | None = None):
    """A glTF 2.0 document of a game model posed by ``motion``: its skeleton as nodes, its meshes skinned
    (:func:`model_primitives`), the motion as one animation (as :func:`motion_to_gltf`, which writes
    the stick figure instead). ``skeleton``: the model's own skeleton seen through ``--up``/``--scale``
    (default ``model.skeleton``); another skeleton's bones are refused (ValueError). ``textures``: texture
    index → (H, W, 4) uint8 image, as for :func:`model_primitives`."""
    from preview import __version__
    from preview.posing.posed import motion_pose
    from preview.posing.sample import default_frames

    skeleton = model.skeleton if skeleton is None else skeleton
    if list(skeleton.names) != list(model.skeleton.names):
        raise ValueError("a model is exported with its own skeleton")
    frames = default_frames(motion)
    pose, channels = motion_pose(motion, skeleton, frames, warn=warn)       # (F, B, 9)
    check_bind_pose(skeleton)
    primitives = model_primitives(model, skeleton, warn=warn, source=source, textures=textures)
    return gltf_document(motion, skeleton, frames, pose, channels, name=name, primitives=primitives,
                         generator=f"mot-preview {__version__}")
