"""Synthetic motions for tests, benchmarks and trying the renderer without a ``.mot`` file.

    (frames, joints) ──walker / trotter──▶ positions (F, B, 3), parents (B,), colors (B, 3)

:func:`walker`: a 1.7 m humanoid facing +Z walks towards +Z; legs and arms
swing in the sagittal (Y-Z) plane, knees and elbows bend, the hips bob.
:func:`trotter`: a 26-joint, 1 m wolf-like quadruped facing +X trots towards
+X, diagonal legs together. Pure numpy; FK is a loop over joints, vectorised
over frames.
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


def _rot(angle: np.ndarray, axis: int) -> np.ndarray:
    """(...,) radians -> (..., 3, 3) right-handed rotations about world axis 0 (X), 1 (Y) or 2 (Z)."""
    c, s = np.cos(angle), np.sin(angle)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    r = np.zeros(angle.shape + (3, 3))
    r[..., axis, axis] = 1.0
    r[..., i, i], r[..., i, j] = c, -s
    r[..., j, i], r[..., j, j] = s, c
    return r


def _forward_kinematics(parents, offsets, rot, root):
    """World positions (F, B, 3) from local rotations (F, B, 3, 3), rest offsets (B, 3), root path (F, 3)."""
    frames = rot.shape[0]
    world_rot = np.empty_like(rot)
    positions = np.empty((frames, len(parents), 3))
    for b, parent in enumerate(parents):                   # parents come first
        if parent < 0:
            world_rot[:, b] = rot[:, b]
            positions[:, b] = root
        else:
            world_rot[:, b] = world_rot[:, parent] @ rot[:, b]
            positions[:, b] = positions[:, parent] + np.einsum("fij,j->fi", world_rot[:, parent], offsets[b])
    return positions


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
    root = np.zeros((frames, 3))
    root[:, 1] = offsets[0, 1] + 0.03 * np.cos(2.0 * phase)
    root[:, 2] = speed * t
    positions = _forward_kinematics(parents, offsets, _rot(angle, 0), root)
    colors = np.array([SIDE_COLORS[s] for s in sides])
    return positions, parents, colors


# name, parent, rest offset from the parent (metres), side. Facing +X with Y up, the animal's
# left is -Z (left = up x forward).
_QUADRUPED = [
    ("pelvis", -1, (0.0, 0.55, 0.0), 0),
    ("spine", 0, (0.18, 0.02, 0.0), 0),
    ("spine2", 1, (0.18, 0.01, 0.0), 0),
    ("chest", 2, (0.16, 0.0, 0.0), 0),
    ("neck", 3, (0.12, 0.12, 0.0), 0),
    ("head", 4, (0.10, 0.08, 0.0), 0),
    ("snout", 5, (0.16, -0.04, 0.0), 0),
    ("tail", 0, (-0.10, 0.02, 0.0), 0),
    ("tail2", 7, (-0.14, -0.04, 0.0), 0),
    ("tail3", 8, (-0.14, -0.07, 0.0), 0),
]
for _side, _z in ((-1, -0.09), (1, 0.09)):
    for _end, _parent in (("front", 3), ("hind", 0)):
        _i = len(_QUADRUPED)
        _QUADRUPED += [
            (f"{_end}_upper_{_side}", _parent, (0.0, -0.04, _z), _side),
            (f"{_end}_lower_{_side}", _i, (0.03 if _end == "hind" else -0.02, -0.22, 0.0), _side),
            (f"{_end}_paw_{_side}", _i + 1, (-0.04 if _end == "hind" else 0.02, -0.22, 0.0), _side),
            (f"{_end}_toe_{_side}", _i + 2, (0.06, -0.05, 0.0), _side),
        ]


def trotter(frames: int = 60, *, speed: float = 1.5, fps: float = 30.0, strides_per_s: float = 2.2):
    """A trotting quadruped: ``(positions (F, 26, 3) metres, parents (26,) int64, colors (26, 3))``.

    About 1 m from snout to tail, facing and moving along +X at ``speed``
    metres per second; diagonal legs swing together in the X-Y plane.
    """
    names = [q[0] for q in _QUADRUPED]
    parents = np.array([q[1] for q in _QUADRUPED], dtype=np.int64)
    offsets = np.array([q[2] for q in _QUADRUPED], dtype=np.float64)
    sides = [q[3] for q in _QUADRUPED]
    t = np.arange(frames) / fps
    phase = 2.0 * np.pi * strides_per_s * t
    angle = np.zeros((frames, len(parents)))
    # Rotations about +Z: a leg hanging down swings forward (+X) for a positive angle.
    for side, shift in ((-1, 0.0), (1, np.pi)):
        front, hind = np.sin(phase + shift), np.sin(phase + shift + np.pi)   # diagonal pairs in phase
        angle[:, names.index(f"front_upper_{side}")] = 0.45 * front
        angle[:, names.index(f"front_lower_{side}")] = -0.5 * np.clip(np.cos(phase + shift), 0, None)
        angle[:, names.index(f"hind_upper_{side}")] = 0.45 * hind
        angle[:, names.index(f"hind_lower_{side}")] = 0.5 * np.clip(np.cos(phase + shift + np.pi), 0, None)
    angle[:, names.index("tail")] = 0.15 * np.sin(2 * phase)
    angle[:, names.index("neck")] = 0.05 * np.sin(2 * phase)
    root = np.zeros((frames, 3))
    root[:, 0] = speed * t
    root[:, 1] = offsets[0, 1] + 0.02 * np.cos(2.0 * phase)
    positions = _forward_kinematics(parents, offsets, _rot(angle, 2), root)
    colors = np.array([SIDE_COLORS[s] for s in sides])
    return positions, parents, colors
