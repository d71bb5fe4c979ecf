"""glTF 2.0: a motion posed and written out, a bone hierarchy read in (the names callers import).

    Motion + Skeleton ──pipeline.motion_pose──▶ pose ──gltf_export.gltf_document──▶ GLTF2 ──save_gltf──▶ .glb / .gltf
    .glb / .gltf / .vrm ──skeletons.gltf.read_gltf_skeleton──▶ skeleton file dict

This module only joins the steps: it poses the motion and builds the stick-figure
mesh, and the export (:mod:`preview.gltf_export`, which imports nothing above
the pose) writes them. What the file holds is described there; the import side
is :mod:`preview.skeletons.gltf`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .gltf_export import (  # noqa: F401  (the names this module has always offered)
    ARRAY_BUFFER,
    ELEMENT_ARRAY_BUFFER,
    FLOAT,
    PATHS,
    UNSIGNED_INT,
    UNSIGNED_SHORT,
    check_bind_pose,
    continuous_quaternions,
    gltf_bytes,
    gltf_document,
    rest_quaternions,
    save_gltf,
    srgb_to_linear,
)
from .mot import Motion
from .pipeline import _stderr
from .skeletons.gltf import gltf_skeleton, node_matrix, read_gltf_skeleton  # noqa: F401


def stick_figure_mesh(skeleton, positions: np.ndarray | None = None) -> dict:
    """The stick figure in the skeleton's rest (bind) pose, each vertex bound to one bone.

    ``positions``: (F, B, 3) posed joint positions in model units, used only
    to size the joints as the renderer would (default: the rest pose).
    Returns float64 ``{"position": (V, 3) model units, "normal": (V, 3) unit
    vectors, "color": (V, 3) linear RGB in 0..1}`` and int64 ``{"joint": (V,)
    the bone (position in the skeleton) each vertex follows, "faces": (T, 3)
    vertex indices}`` (:func:`preview.figure_mesh.stick_figure_mesh`, colours linear).
    """
    mesh = _figure_mesh(skeleton, positions)
    return {**mesh, "color": srgb_to_linear(mesh["color"])}


def _figure_mesh(skeleton, pose=None) -> dict:
    """The sRGB stick-figure mesh of ``skeleton``'s drawn bones, joints sized for ``pose``: a
    :class:`~preview.pose.Pose` (its joints made a chunk at a time), (F, B, 3) positions, or None
    (the rest pose)."""
    from .figure import default_radii, figure_size, radii_from
    from .figure_mesh import stick_figure_mesh as mesh_of
    from .pipeline import drawn_figure
    from .pose import Pose
    from .summary import summarise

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
                   warn: Callable[[str], None] | None = _stderr):
    """A glTF 2.0 document (``pygltflib.GLTF2``, buffer held as its binary blob) of a posed motion.

    ``motion``: the decoded ``.mot``; ``skeleton``: the bones it animates;
    ``name``: the animation's name (e.g. the file's stem). Every frame
    ``0 … frame_count − 1`` becomes a key at ``frame / 30`` s (see
    :mod:`preview.gltf_export` for what is written and why). Curves for bones the skeleton
    lacks and non-finite samples are reported through ``warn``. Raises
    :class:`SkeletonError` when a rest pose cannot be inverted (a zero scale),
    which a skin's bind matrices need.
    """
    from . import __version__
    from .pipeline import motion_pose
    from .pose import Pose
    from .sample import default_frames

    frames = default_frames(motion)
    pose, channels = motion_pose(motion, skeleton, frames, warn=warn)       # (F, B, 9)
    check_bind_pose(skeleton)
    mesh = _figure_mesh(skeleton, Pose.of(skeleton, pose))        # joint sizes from the pose a chunk at a time
    return gltf_document(motion, skeleton, frames, pose, channels, mesh, name=name,
                         generator=f"mot-preview {__version__}")
