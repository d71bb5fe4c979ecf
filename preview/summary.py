"""Per-frame reductions of a figure's joints: what planning a view needs, without holding the joints.

    joint chunks (n, D, 3) … ──summarise──▶ FigureSummary (boxes, root path, camera reach, lowest points, bones)

Pure numpy, no GL. Everything :mod:`preview.render.view` decides from the
motion (camera, clip planes, floor, joint sizes, whether to follow) reads
the joints only through these: per frame, the box the joints cover, the
root joint's position and the six extremes of a :class:`~preview.camera.Reach`
(O(F) numbers in all); per joint, its lowest height and its bone's median
length. So a long motion is planned from chunks of frames posed one after
the other, and memory does not grow with F × D.

Each reduction is exact: a minimum, maximum or median of the same numbers
the whole array would give (the median of a bone whose length never changes
is that length; a bone whose length changes keeps its per-frame lengths,
the only part that grows with the frame count, and only for such bones).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from .camera import Reach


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
    key: tuple = ()                  # what the reach was made for (:func:`preview.render.view.summary_key`)

    def proxy(self) -> np.ndarray:
        """(F, 3, 3): per frame the root (or the box's low corner) and the box's two corners.

        Stands in for the joints wherever only the per-frame box and the
        root's path count (:func:`preview.figure.figure_size`,
        :func:`preview.figure.ground_grid`, :func:`preview.camera.travel_and_extent`
        with ``root=0``): the root lies inside its frame's box, so every
        per-frame and whole-motion extreme is the joints' own.
        """
        corner = self.box[:, 0] if self.root is None else self.root
        return np.stack([corner, self.box[:, 0], self.box[:, 1]], axis=1)


class _Lengths:
    """Running median bone lengths: a bone's lengths are kept only once they differ from frame 0's."""

    def __init__(self, parents: np.ndarray):
        parents = np.asarray(parents)
        self.joints = len(parents)
        self.child = np.flatnonzero(parents >= 0)
        self.parent = parents[self.child]
        self.base: np.ndarray | None = None           # (K,) frame 0's lengths
        self.varying = np.zeros(len(self.child), dtype=bool)
        self.kept: list[tuple[int, np.ndarray, np.ndarray]] = []   # (first, bone columns, (n, k) lengths)

    def add(self, first: int, chunk: np.ndarray):
        lengths = np.linalg.norm(chunk[:, self.child] - chunk[:, self.parent], axis=-1)     # (n, K)
        if self.base is None:
            self.base = lengths[0].copy()
        # NaN never equals itself: a bone that is NaN somewhere is kept, and its median is NaN as before.
        self.varying |= (lengths != self.base).any(axis=0)
        columns = np.flatnonzero(self.varying)
        if len(columns):
            self.kept.append((first, columns, lengths[:, columns]))

    def medians(self, frames: int) -> np.ndarray:
        out = np.zeros(self.joints)
        if self.base is None:
            return out
        medians = self.base.copy()
        columns = np.flatnonzero(self.varying)
        if len(columns):
            # Frames before a bone first changed had frame 0's length exactly.
            full = np.repeat(self.base[columns][None], frames, axis=0)
            where = np.full(len(self.varying), -1)
            where[columns] = np.arange(len(columns))
            for first, kept, values in self.kept:
                full[first:first + len(values), where[kept]] = values
            medians[columns] = np.median(full, axis=0)
        out[self.child] = medians
        return out


def summarise(chunks: Iterable[tuple[int, np.ndarray]], parents, *, root: int | None = None,
              axes: np.ndarray | None = None, tangents: tuple[float, float] | None = None,
              lengths: bool = True, key: tuple = ()) -> FigureSummary:
    """Reduce ``chunks`` (``(first frame, positions (n, D, 3))`` in order, covering every frame once).

    ``parents``: (D,) the figure's hierarchy (for the bone lengths, skipped
    without ``lengths``). ``root``: the joint whose path is kept (None:
    none). ``axes``, ``tangents``: a camera orientation and its half-field
    tangents, for the :class:`~preview.camera.Reach` (None: none).
    """
    parents = np.asarray(parents)
    boxes, paths, reaches, lowest = [], [], [], None
    first_frame = None
    finite = True
    bones = _Lengths(parents) if lengths else None
    frames = 0
    for first, chunk in chunks:
        chunk = np.asarray(chunk, dtype=np.float64)
        if not len(chunk):
            continue
        frames = first + len(chunk)
        if first_frame is None:
            first_frame = chunk[0].copy()
        finite = finite and bool(np.isfinite(chunk).all())
        boxes.append(np.stack([chunk.min(axis=1), chunk.max(axis=1)], axis=1))
        low = chunk[..., 1].min(axis=0)
        lowest = low if lowest is None else np.minimum(lowest, low)
        if root is not None:
            paths.append(chunk[:, root].copy())
        if axes is not None:
            reaches.append(Reach.of(chunk, axes, *tangents))
        if bones is not None:
            bones.add(first, chunk)
    if first_frame is None:
        raise ValueError("a figure needs at least one frame")
    return FigureSummary(frames, len(parents), np.concatenate(boxes), np.concatenate(paths) if paths else None,
                         Reach.concatenate(reaches) if reaches else None, lowest,
                         bones.medians(frames) if bones is not None else None, first_frame, finite, key)
