"""A model's bone table as a skeleton: bones (B,) BONE ──skeleton_document──▶ skeleton-file dict.

The file names no bone: the implicit root is ``"root"`` (``.mot`` index −1),
bone *i* is ``"i"`` (``.mot`` index *i*), and sides are guessed from the rest
positions (:func:`guess_sides`).
"""

from __future__ import annotations

import math

import numpy as np

from preview.mot.layout import MAX_MOT_INDEX

# Sides from rest x: within this share of the figure's size of its centre is
# centre [guess: the models face +Z, so their left is +X].
SIDE_TOLERANCE = 0.02


def rest_positions(offsets: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """World rest positions (B, 3) from parent-relative offsets (B, 3): sums up each chain to the root.

    ``parents``: (B,) −1 for the root (at the origin), acyclic. Pointer
    jumping, so bones may come in any order.
    """
    count = len(parents)
    up = np.append(np.where(parents < 0, count, parents), count)
    world = np.vstack([np.asarray(offsets, dtype=np.float64).reshape(count, 3), np.zeros((1, 3))])
    for _ in range(max(1, math.ceil(math.log2(count + 1))) + 1):
        world = world + world[up] * (up != count)[:, None]
        up = np.where(up != count, up[up], count)
    return world[:count]


def guess_sides(positions: np.ndarray) -> list[str]:
    """``"left"`` (x above the figure's centre), ``"right"`` (below) or ``"centre"``, per joint.

    ``positions``: (B, 3) world rest positions. The figure's centre is the
    middle of its x extent (origin included); within :data:`SIDE_TOLERANCE`
    of the figure's largest extent of it counts as centre. [guess]
    """
    if len(positions) == 0:
        return []
    points = np.vstack([positions, np.zeros((1, 3))])
    size = float(np.ptp(points, axis=0).max())
    centre = (points[:, 0].max() + points[:, 0].min()) / 2
    x = positions[:, 0] - centre
    tolerance = SIDE_TOLERANCE * size
    return ["left" if v > tolerance else "right" if v < -tolerance else "centre" for v in x]


def skeleton_document(bones: np.ndarray, name: str, *, file: str | None = None, offset: int = 0,
                      warnings: list[str] | None = None) -> dict:
    """A checked bone table (B,) BONE -> a skeleton-file dict: ``"root"`` plus bones ``"0"`` … ``"B−1"``.

    The root is implicit in the file: at the origin, ``.mot`` index −1, not
    drawn (it stands on the ground). Bone *i* has ``.mot`` index *i* up to
    127, the largest a ``.mot`` addresses; later bones get none (a warning).
    """
    offsets = np.stack([bones["x"], bones["y"], bones["z"]], axis=1).astype(np.float64)
    parents = bones["parent"].astype(np.int64)
    sides = guess_sides(rest_positions(offsets, parents))
    doc_bones = [{"name": "root", "index": -1, "parent": None, "translation": [0.0, 0.0, 0.0], "draw": False}]
    for i in range(len(bones)):
        bone = {"name": str(i)}
        if i <= MAX_MOT_INDEX:
            bone["index"] = i
        bone["parent"] = "root" if parents[i] < 0 else str(int(parents[i]))
        # The shortest decimal that is the same float32, so a converted skeleton reads 0.03, not 0.0299999993.
        bone["translation"] = [float(str(np.float32(v))) for v in offsets[i]]
        if sides[i] != "centre":
            bone["side"] = sides[i]
        doc_bones.append(bone)
    if len(bones) > MAX_MOT_INDEX + 1 and warnings is not None:
        warnings.append(f"byte {offset}: {len(bones)} bones; bones {MAX_MOT_INDEX + 1} and up get no .mot index "
                        f"(a .mot addresses bones up to {MAX_MOT_INDEX})")
    return {"name": name, "up": "y", "bones": doc_bones}
