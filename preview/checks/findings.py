"""What changed between a golden set and a check, in words a person can act on.

    recorded view, view fitted now ──view_changes──▶ ["the fitted camera moved 0.12 units …"]
    golden joints, actual joints (F, D, 3) + camera ──moved_bones──▶ [(bone, pixels)], most first
          ──moved_words──▶ "head, neck: up to 14 px"
    Skeleton ──skeleton_digest──▶ SHA-256 of what it is (not of its file's name or layout)

Pure numpy: a check draws under the view its golden set recorded
(:func:`preview.view.plan.pinned_view`), so a changed bone changes the
pixels around it only; these say where, and whether the view the motion
would get today differs from the one kept.
"""

from __future__ import annotations

import hashlib
import math

import numpy as np

from preview.view.camera import screen_points

#: A recorded view counts as moved when a point of the figure would move this many pixels or more.
VIEW_PIXELS = 0.25
#: Bones that moved less than this many pixels are not named; nor those below half the most moved.
MOVED_PIXELS = 0.2
MOVED_OF_MOST = 0.5
#: At most this many bones are named in a one-line verdict.
NAMED_BONES = 4


def _pixels_per_unit(camera: dict, height: int) -> float:
    """Pixels that one model unit at the figure's distance spans in a picture ``height`` pixels high."""
    focal = (height / 2.0) / math.tan(float(camera["yfov"]) / 2.0)
    return focal / max(float(camera.get("distance") or 0.0), 1e-9)


def view_changes(recorded: dict, fitted: dict, height: int) -> list[str]:
    """How the view fitted now (``fitted``) differs from the one a golden set recorded, both as
    :func:`preview.view.plan.view_record` writes them, for a picture ``height`` pixels high: one
    sentence per change a person would see (the camera, the joints' size, the floor), none when
    they agree to within :data:`VIEW_PIXELS`."""
    was, now = recorded["camera"], fitted["camera"]
    scale = _pixels_per_unit(was, height)
    changes = []
    if bool(was["follow"]) != bool(now["follow"]):
        changes.append("the camera would now follow the figure: its root travels farther than its own extent"
                       if now["follow"] else
                       "the camera would no longer follow the figure: its root travels less than its own extent")
    else:
        moved = float(np.linalg.norm(np.asarray(now["positions"], dtype=np.float64)
                                     - np.asarray(was["positions"], dtype=np.float64), axis=-1).max(initial=0.0))
        if moved * scale >= VIEW_PIXELS:
            changes.append(f"the fitted camera moved {moved:.3g} units (about {moved * scale:.1f} px at the "
                           f"figure): the figure's extent changed")
    old, new = (np.asarray(v["joints"]["radii"], dtype=np.float64) for v in (recorded, fitted))
    if old.shape == new.shape and old.size:
        grown = float(np.abs(new - old).max())
        if grown * scale >= VIEW_PIXELS:
            ratio = float(new.max() / old.max()) if old.max() > 0 else math.inf
            changes.append(f"the joints would be drawn {abs(ratio - 1):.1%} {'larger' if ratio > 1 else 'smaller'}: "
                           f"the figure's size changed")
    floor_was, floor_now = recorded.get("ground"), fitted.get("ground")
    if floor_was and floor_now:
        lowered = float(floor_now["height"]) - float(floor_was["height"])
        if abs(lowered) * scale >= VIEW_PIXELS:
            changes.append(f"the floor moved {abs(lowered):.3g} units {'up' if lowered > 0 else 'down'}: "
                           f"the motion's lowest point changed")
        edges = np.abs(np.subtract(floor_now["from"] + floor_now["to"], floor_was["from"] + floor_was["to"]))
        if float(floor_now["tile"]) != float(floor_was["tile"]) or float(edges.max()) * scale >= VIEW_PIXELS:
            changes.append("the floor's checker would be laid out again: the ground the figure covers changed")
    return changes


def moved_bones(expected: np.ndarray, expected_names: list[str], actual: np.ndarray, actual_names: list[str],
                parents: np.ndarray, poses: np.ndarray, *, yfov: float,
                size: tuple[int, int]) -> list[tuple[str, float]]:
    """The bones that moved in the picture between golden and actual, most moved first: ``(name, pixels)``.

    ``expected``: (F, D, 3) the golden set's joints, world metres, named by
    ``expected_names``; ``actual``: (F, D', 3) the ones drawn now, named by
    ``actual_names``, with ``parents`` (D',) (-1 for roots). ``poses``:
    the cameras drawn from, (1, 4, 4) or (F, 4, 4); ``yfov`` radians,
    ``size`` (width, height) pixels. A bone is its joint and the segments
    to its children: a bone that turns moves its children's joints, not its
    own. A bone that moved so is ranked by the most any joint at or below
    it moved, ties going to the bone nearer the root, so turning the neck
    names the neck, then what hangs from it. Bones only one side has are
    left out.
    """
    where = {name: i for i, name in enumerate(expected_names)}
    shared = [(j, where[name]) for j, name in enumerate(actual_names) if name in where]
    if not shared or len(expected) != len(actual) or not len(actual):
        return []
    now, was = (np.array([j for j, _ in shared]), np.array([e for _, e in shared]))
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    moved = np.zeros(len(actual_names))
    for frame in range(len(actual)):
        pose = poses[frame if len(poses) > 1 else 0]
        a = screen_points(np.asarray(actual[frame], dtype=np.float64)[now], pose, yfov=yfov, size=size)
        e = screen_points(np.asarray(expected[frame], dtype=np.float64)[was], pose, yfov=yfov, size=size)
        distance = np.nan_to_num(np.linalg.norm(a - e, axis=1), nan=0.0)
        moved[now] = np.maximum(moved[now], distance)
    own, below = moved.copy(), moved.copy()
    parents = np.asarray(parents)
    for child in range(len(actual_names) - 1, -1, -1):                   # parents come first: children last
        if parents[child] >= 0:
            own[parents[child]] = max(own[parents[child]], moved[child])
            below[parents[child]] = max(below[parents[child]], below[child])
    depth = np.zeros(len(actual_names), dtype=np.int64)
    for child in range(len(actual_names)):
        depth[child] = depth[parents[child]] + 1 if parents[child] >= 0 else 0
    order = sorted(range(len(actual_names)), key=lambda b: (-round(float(below[b]), 6), depth[b], b))
    named = {j for j, _ in shared}
    return [(actual_names[b], float(below[b])) for b in order if b in named and own[b] >= MOVED_PIXELS]


def moved_words(moved: list[tuple[str, float]]) -> str:
    """``"head, neck: up to 14 px"``: the bones of :func:`moved_bones` that moved most, in one phrase
    ("" when none did)."""
    if not moved:
        return ""
    most = moved[0][1]
    names = [name for name, pixels in moved if pixels >= MOVED_OF_MOST * most][:NAMED_BONES]
    return f"{', '.join(names)}: up to {most:.1f} px" if most < 10 else f"{', '.join(names)}: up to {most:.0f} px"


def skeleton_digest(skeleton) -> str:
    """SHA-256 (hex) of what a skeleton is: its bones' names, hierarchy, .mot indices, rest pose,
    colours, radii, which are drawn, and its placement in the world; the same for the same rig
    read from another file name or format."""
    digest = hashlib.sha256()
    digest.update("\0".join(skeleton.names).encode("utf-8"))
    drawn = skeleton.drawn if skeleton.drawn is not None else np.ones(len(skeleton.names), dtype=bool)
    for values in (skeleton.parents, skeleton.indices, skeleton.rest, skeleton.colors, skeleton.radii, drawn,
                   skeleton.world_placement):
        array = np.ascontiguousarray(np.asarray(values, dtype=np.float64))
        digest.update(str(array.shape).encode())
        digest.update(np.nan_to_num(array, nan=-1.0).tobytes())
    return digest.hexdigest()
