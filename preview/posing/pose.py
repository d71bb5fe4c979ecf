"""Posing: sampled channels on a skeleton, to world matrices.

    channels (F, C) ──pose_channels──▶ pose (F, B, 9) ──local_matrices──▶ (F, B, 4, 4)
          ──world_matrices──▶ (F, B, 4, 4) ──joint_positions──▶ (F, B, 3)

:class:`Pose` holds the three steps after the first as one value, the way
scipy's ``Rotation`` holds N rotations: ``Pose.of(skeleton, values).joints()``,
``.world()``, ``.local()``, sliced by frames (``pose[a:b]``, :meth:`Pose.chunks`).

A pose row holds one bone's nine ``.mot`` channels (``mot.CHANNEL_NAMES``):
translation x y z relative to the parent (model units), Euler rotation x y z
(radians, applied X then Y then Z about fixed axes, R = Rz·Ry·Rx), scale
x y z. Everything is vectorised over frames; only forward kinematics walks
the bones, parents first.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

CHANNELS = 9
#: Joint-frames posed at once by :meth:`Pose.chunks` and the pipeline: a chunk's (frames, B, 9) pose and
#: (frames, B, 4, 4) matrices stay at 32 MiB each whatever the motion's length.
POSE_CHUNK_JOINTS = 2**18


def chunk_frames(bones: int, joints: int = POSE_CHUNK_JOINTS) -> int:
    """Frames per chunk for a skeleton of ``bones`` bones: ``joints`` joint-frames, at least one frame."""
    return max(1, joints // max(int(bones), 1))


def pose_channels(skeleton, keys, values) -> tuple[np.ndarray, list[int]]:
    """Put sampled channels on a skeleton's rest pose.

    ``skeleton``: a :class:`~preview.skeletons.skeleton.Skeleton` with B bones.
    ``keys``: C pairs ``(mot bone index, channel 0..8)``, one per column of
    ``values``. ``values``: (F, C) float64 channel values in the channel's
    unit.

    Returns ``(pose, missing)``: ``pose`` (F, B, 9) float64, the rest pose
    in every frame with each sampled channel replacing that channel of that
    bone (``mot-format.md``, "What a channel value means for a bone"), and
    ``missing``, the sorted ``.mot`` bone indices of columns that no skeleton
    bone has; those columns are ignored (the caller reports them once).

    A non-finite sample (NaN, ±inf) is replaced by the bone's rest value for
    that channel, so one bad key cannot blank a whole figure. When two columns
    address the same bone and channel, the later one wins, as a later curve
    overwrites the value in the game.
    """
    values = np.asarray(values, dtype=np.float64)
    keys = np.asarray(keys, dtype=np.int64).reshape(-1, 2)
    if values.ndim != 2 or values.shape[1] != len(keys):
        raise ValueError(f"values must be (frames, {len(keys)}) for {len(keys)} keys, got {values.shape}")
    if np.any((keys[:, 1] < 0) | (keys[:, 1] >= CHANNELS)):
        raise ValueError(f"channels must be 0..{CHANNELS - 1}, got {sorted(set(keys[:, 1].tolist()))}")

    bones = skeleton.bones_for_indices(keys[:, 0])
    missing = sorted(set(keys[bones < 0, 0].tolist()))
    pose = np.repeat(np.asarray(skeleton.rest, dtype=np.float64)[None], len(values), axis=0)

    columns = np.flatnonzero(bones >= 0)
    # Keep only the last column of each (bone, channel): numpy does not
    # promise which of repeated fancy-index assignments lands.
    slot = bones[columns] * CHANNELS + keys[columns, 1]
    _, last = np.unique(slot[::-1], return_index=True)
    columns = columns[len(columns) - 1 - last]
    bone, channel = bones[columns], keys[columns, 1]
    sampled = values[:, columns]
    pose[:, bone, channel] = np.where(np.isfinite(sampled), sampled, pose[:, bone, channel])
    return pose, missing


def euler_xyz_matrices(angles: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Rotation matrices R = Rz(z)·Ry(y)·Rx(x) of Euler angles (N, 3) in radians (about fixed axes,
    X first), as (N, 3, 3); into ``out`` when given.

    What scipy's ``Rotation.from_euler("xyz", angles).as_matrix()`` returns
    (``tests/test_pose.py`` holds the two together), written out: scipy 1.17's
    ``Rotation`` is array-API Python code and costs about nine times as much
    (36 000 rotations, 600 frames of 60 bones: 35 against 3.9 ms).
    """
    angles = np.asarray(angles, dtype=np.float64)
    (cx, cy, cz), (sx, sy, sz) = np.cos(angles).T, np.sin(angles).T
    if out is None:
        out = np.empty((len(angles), 3, 3))
    out[:, 0, 0] = cy * cz
    out[:, 0, 1] = sx * sy * cz - cx * sz
    out[:, 0, 2] = cx * sy * cz + sx * sz
    out[:, 1, 0] = cy * sz
    out[:, 1, 1] = sx * sy * sz + cx * cz
    out[:, 1, 2] = cx * sy * sz - sx * cz
    out[:, 2, 0] = -sy
    out[:, 2, 1] = sx * cy
    out[:, 2, 2] = cx * cy
    return out


def local_matrices(pose: np.ndarray) -> np.ndarray:
    """Each bone's transform relative to its parent: T · R · S.

    ``pose``: (..., 9) float64 channel values, typically (F, B, 9). Returns
    (..., 4, 4) float64 that maps the bone's own frame into its parent's: a
    point is scaled first, then rotated (R = Rz·Ry·Rx, scipy's
    ``from_euler("xyz")``, see :func:`euler_xyz_matrices`), then offset by
    the translation. Zero and negative scale factors are kept as given.
    """
    pose = np.asarray(pose, dtype=np.float64)
    if pose.shape[-1] != CHANNELS:
        raise ValueError(f"pose must end in {CHANNELS} channels, got shape {pose.shape}")
    flat = pose.reshape(-1, CHANNELS)
    out = np.zeros((len(flat), 4, 4))
    euler_xyz_matrices(flat[:, 3:6], out=out[:, :3, :3])
    out[:, :3, :3] *= flat[:, None, 6:9]        # R @ diag(s) scales R's columns
    out[:, :3, 3] = flat[:, 0:3]
    out[:, 3, 3] = 1.0
    return out.reshape(*pose.shape[:-1], 4, 4)


def world_matrices(local: np.ndarray, parents: np.ndarray, placement: np.ndarray | None = None) -> np.ndarray:
    """Forward kinematics: world = world(parent) · local, for all frames at once.

    ``local``: (F, B, 4, 4) from :func:`local_matrices`. ``parents``: (B,)
    int, the parent's position, −1 for a root, parents first
    (``parents[i] < i``, as :class:`~preview.skeletons.skeleton.Skeleton` keeps them).
    ``placement``: (4, 4) or None (identity), the frame a root's local
    matrix is relative to (``Skeleton.world_placement``): a root's world is
    ``placement · local``.
    Returns (F, B, 4, 4) float64 mapping each bone's frame to the world.

    Scale is inherited as the plain matrix product: a parent's scale scales
    its children's offsets and their own scale, and a non-uniform scale under
    a rotated child shears it (no segment-scale compensation).
    """
    local = np.asarray(local, dtype=np.float64)
    parents = np.asarray(parents, dtype=np.int64)
    if local.ndim != 4 or local.shape[1:] != (len(parents), 4, 4):
        raise ValueError(f"local must be (frames, {len(parents)}, 4, 4), got {local.shape}")
    if np.any((parents < -1) | (parents >= np.arange(len(parents)))):
        raise ValueError("parents must come first: need -1 <= parents[i] < i")
    world = local.copy()
    if placement is not None:
        roots = np.flatnonzero(parents < 0)
        world[:, roots] = np.asarray(placement, dtype=np.float64) @ local[:, roots]
    for bone, parent in enumerate(parents.tolist()):
        if parent >= 0:
            world[:, bone] = world[:, parent] @ local[:, bone]
    return world


def joint_positions(world: np.ndarray) -> np.ndarray:
    """Where each bone's origin lies: (..., 4, 4) world matrices -> (..., 3) float64, model units."""
    return np.ascontiguousarray(np.asarray(world)[..., :3, 3])


class Pose:
    """F frames of one skeleton's pose, one object for all of them (as scipy's ``Rotation`` holds N).

    ``values``: (F, B, 9) float64 channel values (translation, Euler XYZ
    radians, scale; the rows of :func:`pose_channels`). ``parents``: (B,)
    int, parents first. ``placement``: (4, 4) the roots' frame
    (``Skeleton.world_placement``), or None for the identity.

    Nothing is cached: :meth:`joints` computes :meth:`world`, which computes
    :meth:`local`, so a caller that needs two of them keeps the matrices it
    has. Indexing by frames (an int, a slice or an index array) gives another
    Pose; :meth:`chunks` walks a long one a bounded number of joint-frames
    at a time.
    """

    __slots__ = ("values", "parents", "placement")

    def __init__(self, values, parents, placement=None):
        values = np.asarray(values, dtype=np.float64)
        parents = np.asarray(parents, dtype=np.int64)
        if values.ndim != 3 or values.shape[1:] != (len(parents), CHANNELS):
            raise ValueError(f"pose values must be (frames, {len(parents)}, {CHANNELS}), got {values.shape}")
        self.values = values
        self.parents = parents
        self.placement = None if placement is None else np.asarray(placement, dtype=np.float64)

    @classmethod
    def of(cls, skeleton, values, *, placed: bool = True) -> Pose:
        """``values`` (F, B, 9) on ``skeleton``'s hierarchy; ``placed``: under its ``world_placement``
        (the rig as drawn, dumped and exported), else with the roots at the origin (skin matrices)."""
        return cls(values, skeleton.parents, skeleton.world_placement if placed else None)

    @classmethod
    def rest(cls, skeleton, *, placed: bool = True) -> Pose:
        """The skeleton's rest pose as a one-frame Pose."""
        return cls.of(skeleton, np.asarray(skeleton.rest, dtype=np.float64)[None], placed=placed)

    def __len__(self) -> int:
        return len(self.values)

    @property
    def bone_count(self) -> int:
        return len(self.parents)

    def __getitem__(self, frames) -> Pose:
        if isinstance(frames, (int, np.integer)):
            frames = slice(int(frames), int(frames) + 1 if frames != -1 else None)
        return Pose(self.values[frames], self.parents, self.placement)

    def local(self) -> np.ndarray:
        """(F, B, 4, 4) each bone relative to its parent (:func:`local_matrices`)."""
        return local_matrices(self.values)

    def world(self) -> np.ndarray:
        """(F, B, 4, 4) each bone's frame in the world (:func:`world_matrices`)."""
        return world_matrices(self.local(), self.parents, self.placement)

    def joints(self) -> np.ndarray:
        """(F, B, 3) float64 world joint positions, model units (:func:`joint_positions`)."""
        return joint_positions(self.world())

    def chunks(self, joints: int = POSE_CHUNK_JOINTS) -> Iterator[tuple[int, Pose]]:
        """``(first frame, Pose of the next frames)`` in order, ``joints`` joint-frames (at least one
        frame) each, so that a chunk's matrices stay bounded however long the pose."""
        step = chunk_frames(self.bone_count, joints)
        for first in range(0, len(self), step):
            yield first, self[first:first + step]
