"""Synthetic motions for tests, benchmarks and trying the renderer without a ``.mot`` file.

    (frames, joints) ──walker──▶ positions (F, B, 3), parents (B,), colors (B, 3)

A 1.7 m humanoid facing +Z walks towards +Z: legs and arms swing in the
sagittal (Y-Z) plane, knees and elbows bend, the hips bob. Pure numpy.
"""

from __future__ import annotations

import numpy as np

# name, parent, rest offset from the parent (metres), side (-1 left, 0 centre, +1 right)
_BODY = [
    ("hips", -1, (0.0, 0.95, 0.0), 0),
    ("spine", 0, (0.0, 0.12, 0.0), 0),
    ("chest", 1, (0.0, 0.22, 0.0), 0),
    ("neck", 2, (0.0, 0.18, 0.0), 0),
    ("head", 3, (0.0, 0.14, 0.02), 0),
    ("l_clavicle", 2, (0.16, 0.12, 0.0), -1),
    ("l_upper_arm", 5, (0.02, -0.27, 0.0), -1),
    ("l_forearm", 6, (0.0, -0.26, 0.0), -1),
    ("l_hand", 7, (0.0, -0.08, 0.0), -1),
    ("r_clavicle", 2, (-0.16, 0.12, 0.0), 1),
    ("r_upper_arm", 9, (-0.02, -0.27, 0.0), 1),
    ("r_forearm", 10, (0.0, -0.26, 0.0), 1),
    ("r_hand", 11, (0.0, -0.08, 0.0), 1),
    ("l_thigh", 0, (0.10, -0.05, 0.0), -1),
    ("l_knee", 13, (0.0, -0.42, 0.0), -1),
    ("l_ankle", 14, (0.0, -0.40, 0.0), -1),
    ("l_toe", 15, (0.0, -0.06, 0.13), -1),
    ("r_thigh", 0, (-0.10, -0.05, 0.0), 1),
    ("r_knee", 17, (0.0, -0.42, 0.0), 1),
    ("r_ankle", 18, (0.0, -0.40, 0.0), 1),
    ("r_toe", 19, (0.0, -0.06, 0.13), 1),
]
SIDE_COLORS = {-1: (0.20, 0.45, 0.85), 0: (0.35, 0.62, 0.35), 1: (0.90, 0.40, 0.20)}


def _rot_x(angle: np.ndarray) -> np.ndarray:
    """(F,) radians -> (F, 3, 3) rotations about +X."""
    c, s = np.cos(angle), np.sin(angle)
    r = np.zeros(angle.shape + (3, 3))
    r[..., 0, 0] = 1.0
    r[..., 1, 1], r[..., 1, 2] = c, -s
    r[..., 2, 1], r[..., 2, 2] = s, c
    return r


def walker(frames: int = 60, joints: int = 21, *, speed: float = 1.2, fps: float = 30.0, steps_per_s: float = 1.8):
    """A walking humanoid: ``(positions (F, B, 3) metres, parents (B,) int64, colors (B, 3))``.

    ``joints`` >= 21; beyond the 21 body joints, chains are added (three-joint
    fingers on each hand, then a hanging tail from the head) to reach the
    count, e.g. 60 for benchmarks. ``speed``: metres per second along +Z.
    """
    if joints < len(_BODY):
        raise ValueError(f"joints must be at least {len(_BODY)}")
    names = [b[0] for b in _BODY]
    parents = [b[1] for b in _BODY]
    offsets = [b[2] for b in _BODY]
    sides = [b[3] for b in _BODY]
    # Extra chains: fingers first, then a tail hanging from the head.
    finger_x = (-0.03, -0.015, 0.0, 0.015, 0.03)
    hand = {-1: names.index("l_hand"), 1: names.index("r_hand")}
    extra = joints - len(_BODY)
    chains = []
    for f in range(5):
        for side in (-1, 1):
            chains.append((hand[side], side, [(finger_x[f] * side, -0.03, 0.0), (0.0, -0.025, 0.0), (0.0, -0.02, 0.0)]))
    for parent, side, links in chains:
        p = parent
        for link in links:
            if extra == 0:
                break
            parents.append(p)
            offsets.append(link)
            sides.append(side)
            names.append(f"{names[parent]}_finger")
            p = len(parents) - 1
            extra -= 1
    p = names.index("head")
    while extra > 0:
        parents.append(p)
        offsets.append((0.0, -0.05, -0.04))
        sides.append(0)
        p = len(parents) - 1
        extra -= 1

    parents = np.array(parents, dtype=np.int64)
    offsets = np.array(offsets, dtype=np.float64)
    t = np.arange(frames) / fps
    phase = 2.0 * np.pi * steps_per_s / 2.0 * t            # one gait cycle = two steps
    # Rotations about +X; a limb hanging down (-Y) swings forward (+Z) for a
    # negative angle, a limb pointing up (+Y) leans forward for a positive one.
    swing = 0.45 * np.sin(phase)
    flex = 0.75 * np.clip(np.cos(phase), 0.0, None) ** 2 + 0.08    # knee bends most in mid-swing
    flex_r = 0.75 * np.clip(np.cos(phase + np.pi), 0.0, None) ** 2 + 0.08
    angle = np.zeros((frames, len(parents)))
    angle[:, names.index("l_thigh")] = -swing
    angle[:, names.index("r_thigh")] = swing
    angle[:, names.index("l_knee")] = flex
    angle[:, names.index("r_knee")] = flex_r
    angle[:, names.index("l_upper_arm")] = 0.4 * np.sin(phase)       # opposite to the leg on its side
    angle[:, names.index("r_upper_arm")] = -0.4 * np.sin(phase)
    angle[:, names.index("l_forearm")] = -0.4 + 0.15 * np.sin(phase)
    angle[:, names.index("r_forearm")] = -0.4 - 0.15 * np.sin(phase)
    angle[:, names.index("l_ankle")] = -0.3 * np.clip(np.cos(phase), 0.0, None)   # toes up in the swing
    angle[:, names.index("r_ankle")] = -0.3 * np.clip(np.cos(phase + np.pi), 0.0, None)
    angle[:, names.index("spine")] = 0.06
    rot = _rot_x(angle)                                    # (F, B, 3, 3) local rotations
    world_rot = np.empty_like(rot)
    positions = np.empty((frames, len(parents), 3))
    root = np.zeros((frames, 3))
    root[:, 1] = offsets[0, 1] + 0.03 * np.cos(2.0 * phase)
    root[:, 2] = speed * t
    for b, parent in enumerate(parents):                   # parents come first
        if parent < 0:
            world_rot[:, b] = rot[:, b]
            positions[:, b] = root
        else:
            world_rot[:, b] = world_rot[:, parent] @ rot[:, b]
            positions[:, b] = positions[:, parent] + np.einsum("fij,j->fi", world_rot[:, parent], offsets[b])
    colors = np.array([SIDE_COLORS[s] for s in sides])
    return positions, parents, colors
