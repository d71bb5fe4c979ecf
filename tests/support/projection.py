"""The projection pyrender's camera applies, written out for tests that check where things land.

    world points (..., 3) ──project (perspective)──▶ normalised device coordinates (..., 3)
"""

from __future__ import annotations

import math

import numpy as np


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
