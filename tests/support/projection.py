"""The projection pyrender's camera applies, written out for tests that check where things land.

    world points (..., 3) ──project (perspective)──▶ normalised device coordinates (..., 3)
    camera poses + point sets ──clip_planes──▶ (near, far) that keep every point between them
"""

from __future__ import annotations

import math

import numpy as np

from preview.view.camera import depths, planes_from_depths


def perspective(yfov: float, aspect: float, znear: float, zfar: float) -> np.ndarray:
    """OpenGL projection matrix (4, 4), the one pyrender's PerspectiveCamera builds."""
    f = 1.0 / math.tan(yfov / 2.0)
    return np.array([
        [f / aspect, 0.0, 0.0, 0.0],
        [0.0, f, 0.0, 0.0],
        [0.0, 0.0, (zfar + znear) / (znear - zfar), 2.0 * zfar * znear / (znear - zfar)],
        [0.0, 0.0, -1.0, 0.0],
    ])


def project(points, pose, projection) -> np.ndarray:
    """Normalised device coordinates (..., 3) of world ``points`` (..., 3):
    x right, y up, each in [-1, 1] inside the picture, z in [-1, 1] between the clip planes."""
    pts = np.asarray(points, dtype=np.float64)
    homo = np.concatenate([pts, np.ones(pts.shape[:-1] + (1,))], axis=-1)
    clip = homo @ (projection @ np.linalg.inv(pose)).T
    return clip[..., :3] / clip[..., 3:4]


def clip_planes(poses, *point_sets, pad: float = 0.0) -> tuple[float, float]:
    """Near and far distances (metres) that keep every point between them.

    ``poses``: (4, 4) or (F, 4, 4). Each of ``point_sets`` is either (n, 3),
    seen from every pose (the ground), or (F, n, 3), one set per pose (each
    frame's joints: a travelling figure is only ever seen by its own frame's
    camera, and this keeps the cost at O(F n), not O(F² n)).

    Points behind a camera are ignored for the near plane (the ground may reach
    past the camera); the near plane never comes closer than 1/1000 of the far
    one, which keeps depth precision.
    """
    depth = np.concatenate([depths(poses, points).ravel() for points in point_sets])
    ahead = depth[depth > 0]
    return planes_from_depths(float(depth.max()), float(ahead.min()) if ahead.size else math.inf, pad=pad)
