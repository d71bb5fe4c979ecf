"""The stick figure as one triangle mesh in the bind pose, each vertex bound to one joint.

    drawn rest joints (1, D, 3) + parents, colours, radii ──bind_pose_mesh──▶ vertices, faces, joint per vertex

What a skinned export (glTF) needs of :class:`preview.view.figure.StickFigure`: the
same joint spheres and octahedral bones the renderer draws, with the bone each
vertex follows.
"""

from __future__ import annotations

import numpy as np

from preview.view.figure import MIN_BONE_LENGTH, StickFigure, bone_template


def bind_pose_mesh(keep: np.ndarray, rest: np.ndarray, parents: np.ndarray, colors: np.ndarray,
                   radii: np.ndarray) -> dict:
    """The stick figure of the D drawn bones in the rest (bind) pose.

    ``keep``: (D,) int, each drawn bone's position in the skeleton; ``rest``:
    (1, D, 3) their rest joint positions; ``parents``: (D,) among the drawn
    bones (−1 starts a chain); ``colors``: (D, 3) sRGB in 0..1; ``radii``:
    (D,) joint radii as drawn (:func:`preview.view.figure.default_radii`).
    Returns float64 ``{"position": (V, 3) model units, "normal": (V, 3) unit
    vectors, "color": (V, 3) sRGB in 0..1}`` and int64 ``{"joint": (V,)
    the bone (position in the skeleton) each vertex follows, "faces": (T, 3)
    vertex indices}``. A sphere follows its own joint, a bone's head and waist
    the parent joint and its tip the child joint; zero-length bones (tips
    sitting on their parent) get no octahedron.
    """
    keep = np.asarray(keep, dtype=np.int64)
    if len(keep) == 0:
        return {"position": np.zeros((0, 3)), "normal": np.zeros((0, 3)), "color": np.zeros((0, 3)),
                "joint": np.zeros(0, dtype=np.int64), "faces": np.zeros((0, 3), dtype=np.int64)}
    figure = StickFigure(rest, parents, colors, radii)
    v = figure.vertices

    per_joint, per_bone = figure.vertices_per_joint, figure.vertices_per_bone
    joint_of_vertex = np.repeat(keep, per_joint)
    tip = bone_template()[0][:, 1] > 0.5                                 # (24,) the vertex at the child end
    child = keep[figure.bones]                                           # (K,) in skeleton positions
    parent = keep[parents[figure.bones]]
    bone_joint = np.where(tip[None, :], child[:, None], parent[:, None]).reshape(-1)
    length = np.linalg.norm(rest[0, figure.bones] - rest[0, parents[figure.bones]], axis=1)
    solid = length >= MIN_BONE_LENGTH

    n_joint_vertices = len(keep) * per_joint
    keep_vertex = np.concatenate([np.ones(n_joint_vertices, dtype=bool), np.repeat(solid, per_bone)])
    new_index = np.cumsum(keep_vertex) - 1
    faces = np.asarray(figure.faces, dtype=np.int64)
    faces = faces[keep_vertex[faces].all(axis=1)]
    return {
        "position": v["position"][keep_vertex].astype(np.float64),
        "normal": v["normal"][keep_vertex].astype(np.float64),
        "color": v["color"][keep_vertex, :3].astype(np.float64),
        "joint": np.concatenate([joint_of_vertex, bone_joint])[keep_vertex],
        "faces": new_index[faces],
    }
