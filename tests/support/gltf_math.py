"""glTF node transforms computed from the specification ("Transformations"), independently of the readers.

    (x, y, z, w) ──quat_matrix──▶ (3, 3) rotation;  T, R, S ──trs_matrix──▶ (4, 4) = T · R · S
"""

from __future__ import annotations

import numpy as np


def quat_matrix(q) -> np.ndarray:
    """Unit quaternion (x, y, z, w) to a 3×3 rotation matrix, the textbook formula."""
    x, y, z, w = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def trs_matrix(t, r, s) -> np.ndarray:
    """A node's local matrix from its translation (3,), rotation quaternion (4,) and scale (3,)."""
    m = np.eye(4)
    m[:3, :3] = quat_matrix(r) * np.asarray(s, dtype=np.float64)[None, :]
    m[:3, 3] = t
    return m
