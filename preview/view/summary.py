"""Per-frame reductions of a figure's joints: what planning a view needs, without holding the joints.

    joint chunks (n, D, 3) … ──summarise──▶ FigureSummary (boxes, root path, camera reach, lowest points, bones)

Pure numpy, no GL. Everything :mod:`preview.view.plan` decides from the
motion (camera, clip planes, floor, joint sizes, whether to follow) reads
the joints only through these: per frame, the box the joints cover, the
root joint's position and the six extremes of a :class:`~preview.view.camera.Reach`
(O(F) numbers in all); per joint, its lowest height and its bone's median
length. So a long motion is planned from chunks of frames posed one after
the other, and memory does not grow with F × D.

Each reduction is the same minimum, maximum or median the whole array would
give, exactly; only the median bone lengths of a very long motion with many
bones come from an evenly spaced sample of its frames (:class:`_Lengths`).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from preview.view.camera import Reach


@dataclass
class FigureSummary:
    """The reductions of one motion's joints (F frames, D joints) that planning a view reads."""

    frame_count: int
    joint_count: int
    box: np.ndarray                  # (F, 2, 3) per frame: least and largest x, y, z of the joints, metres
    root: np.ndarray | None          # (F, 3) the root joint's path, or None when no root was asked for
    reach: Reach | None              # per-frame camera extremes for one view, or None
    lowest: np.ndarray               # (D,) each joint's least y over the frames
    lengths: np.ndarray | None       # (D,) median length of the bone ending at each joint (0 for roots)
    first: np.ndarray                # (D, 3) frame 0's joints
    finite: bool                     # every position finite
    key: tuple = ()                  # what the reach was made for (:func:`preview.view.plan.summary_key`)

    def proxy(self) -> np.ndarray:
        """(F, 3, 3): per frame the root (or the box's low corner) and the box's two corners.

        Stands in for the joints wherever only the per-frame box and the
        root's path count (:func:`preview.view.figure.figure_size`,
        :func:`preview.view.ground.ground_grid`, :func:`preview.view.camera.travel_and_extent`
        with ``root=0``): the root lies inside its frame's box, so every
        per-frame and whole-motion extreme is the joints' own.
        """
        corner = self.box[:, 0] if self.root is None else self.root
        return np.stack([corner, self.box[:, 0], self.box[:, 1]], axis=1)


#: Bone lengths (frames × bones) kept for the medians: 16 MiB. Up to this every length is kept and each
#: median is exact (65 535 frames of 32 bones, every bundled motion); beyond it every second kept frame
#: is dropped, as often as needed, so the medians come from an evenly spaced sample of the frames.
LENGTHS_BUDGET = 2**21


class _Lengths:
    """Running median bone lengths in bounded memory (:data:`LENGTHS_BUDGET`).

    Rotations change a rigid bone's length by rounding, a different few
    units in the last place in every frame, so no tally of distinct values
    stays small: the lengths themselves are kept, those of every
    ``stride``-th frame, and the stride doubles whenever they would exceed
    the budget. A median is exact while the stride is 1; after that it is
    the median of frames 0, s, 2s, …, which for a rigid bone differs from
    the exact one by rounding only.
    """

    def __init__(self, parents: np.ndarray):
        parents = np.asarray(parents)
        self.joints = len(parents)
        self.child = np.flatnonzero(parents >= 0)
        self.parent = parents[self.child]
        self.parts: list[np.ndarray] = []              # (rows, K) lengths of frames 0, stride, 2·stride, …
        self.rows = 0
        self.stride = 1
        self.frames = 0

    def add(self, chunk: np.ndarray):
        frames = self.frames + np.arange(len(chunk))
        take = chunk[frames % self.stride == 0]
        self.frames += len(chunk)
        if not len(self.child) or not len(take):
            return
        self.parts.append(np.linalg.norm(take[:, self.child] - take[:, self.parent], axis=-1))
        self.rows += len(take)
        while self.rows * len(self.child) > LENGTHS_BUDGET and self.rows > 1:
            kept = np.concatenate(self.parts)[::2]     # frames that are multiples of twice the stride
            self.parts, self.rows, self.stride = [kept], len(kept), self.stride * 2

    def medians(self) -> np.ndarray:
        out = np.zeros(self.joints)
        if self.parts:
            out[self.child] = np.median(np.concatenate(self.parts), axis=0)
        return out


def summarise(chunks: Iterable[tuple[int, np.ndarray]], parents=None, *, root: int | None = None,
              axes: np.ndarray | None = None, tangents: tuple[float, float] | None = None,
              lengths: bool = True, key: tuple = ()) -> FigureSummary:
    """Reduce ``chunks`` (``(first frame, positions (n, D, 3))`` in order, covering every frame once).

    ``parents``: (D,) the figure's hierarchy, for the bone lengths (skipped
    without ``lengths``, and for points that no bones join: None). ``root``:
    the joint whose path is kept (None: none). ``axes``, ``tangents``: a camera
    orientation and its half-field tangents, for the :class:`~preview.view.camera.Reach` (None: none).
    """
    boxes, paths, reaches, lowest = [], [], [], None
    first_frame = None
    finite = True
    bones = _Lengths(parents) if lengths and parents is not None else None
    frames = 0
    for first, chunk in chunks:
        chunk = np.asarray(chunk, dtype=np.float64)
        if not len(chunk):
            continue
        frames = first + len(chunk)
        if first_frame is None:
            first_frame = chunk[0].copy()
        finite = finite and bool(np.isfinite(chunk).all())
        # Joints that overflowed are refused after this pass (PoseError, RenderError), in words; their
        # reductions are never used, so numpy need not warn about them.
        with np.errstate(over="ignore", invalid="ignore"):
            boxes.append(np.stack([chunk.min(axis=1), chunk.max(axis=1)], axis=1))
            low = chunk[..., 1].min(axis=0)
            lowest = low if lowest is None else np.minimum(lowest, low)
            if root is not None:
                paths.append(chunk[:, root].copy())
            if axes is not None:
                reaches.append(Reach.of(chunk, axes, *tangents))
            if bones is not None:
                bones.add(chunk)
    if first_frame is None:
        raise ValueError("a figure needs at least one frame")
    return FigureSummary(frames, len(first_frame), np.concatenate(boxes), np.concatenate(paths) if paths else None,
                         Reach.concatenate(reaches) if reaches else None, lowest,
                         bones.medians() if bones is not None else None, first_frame, finite, key)
