"""A BVH's MOTION into .mot curves: the Biovision convention, resampled to 30 fps, then encode_pose.

    .bvh ──skeletons.bvh.parse_bvh_motion──▶ (Skeleton, BvhMotion) ──bvh_local_pose──▶ local T, R at the BVH's frames
         ──resample──▶ at 30 fps ──encode.encode_pose──▶ Motion ──mot.write_mot──▶ .mot   (+ index map .mot.json)

How a BVH frame is read is told in :mod:`preview.convert.encode`'s docstring.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from preview.convert.encode import DEFAULT_MAX_ERROR, Encoded, EncodeError, encode_pose, joint_error
from preview.mot.layout import FPS

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation


#: ``--bvh-positions``: a joint's position channels added to its OFFSET (the Biovision description,
#: three.js) or replacing it (Blender).
POSITION_MODES = ("add", "replace")


#: A source rate this close to a whole number of frames per second is that number (Frame Time is
#: written rounded: 0.0333333 for 30 fps), so 30 fps sources keep their own frames exactly.
RATE_SNAP = 1e-4


def position_mode(skeleton, bvh, positions: str | None = None, *, warn: Callable[[str], None] | None = None,
                  source: str | None = None) -> str:
    """How ``bvh``'s position channels meet the OFFSETs of ``skeleton`` (its hierarchy): ``"add"`` or
    ``"replace"`` (:data:`POSITION_MODES`).

    ``positions`` given is the answer. Otherwise each joint with position channels and a non-zero
    OFFSET on their axes votes: its channels restate the OFFSET when, over the frames, they lie
    nearer the OFFSET than zero (median distance). "replace" when most do, else "add"; ``warn``
    hears which was chosen and why, whenever the two readings differ. A file whose joints have zero
    OFFSETs on their position axes reads the same either way, and nothing is said.
    """
    if positions is not None:
        if positions not in POSITION_MODES:
            raise ValueError(f"positions must be one of {POSITION_MODES}, got {positions!r}")
        return positions
    at = {name: b for b, name in enumerate(skeleton.names)}
    by_bone: dict[int, list[tuple[int, int]]] = {}
    for column, (bone, channel) in enumerate(bvh.channels):
        if channel.endswith("position"):
            by_bone.setdefault(at[bone], []).append((column, "XYZ".index(channel[0])))
    votes = []            # (bone, restates)
    for b, columns in by_bone.items():
        offset = np.asarray(skeleton.rest[b, [axis for _, axis in columns]], dtype=np.float64)
        if not offset.any():
            continue
        values = bvh.values[:, [column for column, _ in columns]]
        near_offset = np.median(np.linalg.norm(values - offset, axis=1))
        votes.append((b, bool(near_offset < np.median(np.linalg.norm(values, axis=1)))))
    if not votes:
        return "add"
    restating = [b for b, yes in votes if yes]
    mode = "replace" if len(restating) * 2 > len(votes) else "add"
    if warn:
        where = f"{source}: " if source else ""
        if mode == "replace":
            warn(f"{where}the position channels of {len(restating)} of {len(votes)} joints with an OFFSET restate "
                 f"it (e.g. {skeleton.names[restating[0]]!r}): they replace the OFFSET, as Blender reads them; "
                 "--bvh-positions add adds them to it, as three.js does")
        else:
            names = [skeleton.names[b] for b, yes in votes if not yes]
            warn(f"{where}the position channels of {len(names)} of {len(votes)} joints with an OFFSET (e.g. "
                 f"{names[0]!r}) are added to it, as the Biovision description and three.js read them; "
                 "--bvh-positions replace lets them replace it, as Blender does")
    return mode


def bvh_local_pose(skeleton, bvh, positions: str = "add") -> tuple[np.ndarray, Rotation, list[int]]:
    """Each joint's local transform at each BVH frame.

    ``skeleton``: the :class:`~preview.skeletons.skeleton.Skeleton` of the BVH's
    hierarchy (B bones); ``bvh``: its :class:`~preview.skeletons.bvh.BvhMotion` (N frames);
    ``positions``: ``"add"`` or ``"replace"`` (see :func:`position_mode`).
    Returns ``(translation (N, B, 3) model units, rotation (N·B rotations, frame
    major), animated)``: translation is the rest offset plus any position
    channels ("add"), or the channels on the axes they name ("replace");
    ``animated`` lists the bones with rotation channels.
    """
    from scipy.spatial.transform import Rotation

    n = len(bvh.values)
    at = {name: b for b, name in enumerate(skeleton.names)}
    translation = np.repeat(np.asarray(skeleton.rest[:, 0:3], dtype=np.float64)[None], n, axis=0)
    matrices = np.repeat(np.eye(3)[None, None], n, axis=0).repeat(len(skeleton), axis=1)
    by_bone: dict[int, list[tuple[int, str]]] = {}
    for column, (bone, channel) in enumerate(bvh.channels):
        by_bone.setdefault(at[bone], []).append((column, channel))
    animated = []
    for b, columns in by_bone.items():
        for column, channel in columns:
            if channel.endswith("position"):
                axis = "XYZ".index(channel[0])
                base = translation[:, b, axis] if positions == "add" else 0.0
                translation[:, b, axis] = base + bvh.values[:, column]
        rotations = [(column, channel[0]) for column, channel in columns if channel.endswith("rotation")]
        if rotations:
            # Uppercase axes are intrinsic in scipy: "ZXY" is Rz · Rx · Ry, the BVH order.
            seq = "".join(axis for _, axis in rotations)
            if len(seq) > 3:
                raise EncodeError(f"joint {skeleton.names[b]!r} has {len(seq)} rotation channels; at most 3 "
                                  "are supported")
            angles = bvh.values[:, [column for column, _ in rotations]]
            matrices[:, b] = Rotation.from_euler(seq, angles, degrees=True).as_matrix()
            animated.append(b)
    return translation, Rotation.from_matrix(matrices.reshape(-1, 3, 3)), sorted(animated)


def source_rate(frame_time: float) -> float:
    """Frames per second of a BVH ``Frame Time``, snapped to a whole number within :data:`RATE_SNAP`."""
    rate = 1.0 / frame_time
    return float(round(rate)) if abs(rate - round(rate)) <= RATE_SNAP * rate else rate


def resample(translation: np.ndarray, rotation: Rotation, rate: float, fps: float = FPS):
    """Translations (N, B, 3) and rotations (N·B) at ``rate`` frames/s, resampled at ``fps``.

    Output frame k shows source frame ``k · rate / fps`` (fractions
    interpolate: translations linearly, rotations by slerp). Returns
    ``(translation (K, B, 3), rotation (K·B), K)``; a whole-number ratio keeps
    the source frames themselves.
    """
    from scipy.spatial.transform import Rotation, Slerp

    n, bones = translation.shape[:2]
    count = int(math.floor((n - 1) * fps / rate + 1e-9)) + 1
    at = np.minimum(np.arange(count) * (rate / fps), n - 1)
    lo = np.floor(at).astype(np.int64)
    hi = np.minimum(lo + 1, n - 1)
    w = (at - lo)[:, None, None]
    out_t = translation[lo] * (1 - w) + translation[hi] * w
    if np.array_equal(at, lo):
        picked = np.asarray(rotation.as_quat()).reshape(n, bones, 4)[lo]
        return out_t, Rotation.from_quat(picked.reshape(-1, 4)), count
    quats = rotation.as_quat().reshape(n, bones, 4)
    out_q = np.empty((count, bones, 4))
    source_times = np.arange(n, dtype=np.float64)
    for b in range(bones):     # Slerp holds one sequence of rotations; a loop over bones, not frames
        out_q[:, b] = Slerp(source_times, Rotation.from_quat(quats[:, b]))(at).as_quat()
    return out_t, Rotation.from_quat(out_q.reshape(-1, 4)), count


def continuous_euler(rotation: Rotation, frames: int) -> np.ndarray:
    """Euler XYZ angles (frames, B, 3), radians, continuous from frame to frame.

    A rotation has two XYZ triples, (x, y, z) and (x + π, π − y, z + π), each
    up to whole turns; every frame takes the one nearest the frame before.
    That choice depends on the frame before, so this walks the frames, all
    bones at once.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)        # gimbal lock: scipy still returns a valid triple
        first = rotation.as_euler("xyz").reshape(frames, -1, 3)
    second = first + np.array([math.pi, 0.0, math.pi])
    second[..., 1] = math.pi - first[..., 1]
    out = np.empty_like(first)
    out[0] = first[0]
    turn = 2 * math.pi
    for f in range(1, frames):
        prev = out[f - 1]
        a = first[f] + turn * np.round((prev - first[f]) / turn)
        b = second[f] + turn * np.round((prev - second[f]) / turn)
        closer = np.abs(a - prev).sum(axis=-1) <= np.abs(b - prev).sum(axis=-1)
        out[f] = np.where(closer[:, None], a, b)
    return out


def encode_bvh(skeleton, bvh, *, family: str = "auto", fps: float = FPS, max_error: float = DEFAULT_MAX_ERROR,
               warn: Callable[[str], None] | None = None, source: str | None = None,
               positions: str | None = None, written: bool = True) -> Encoded:
    """A BVH motion on its own skeleton as ``.mot`` curves (see the module docstring).

    ``skeleton``: the BVH hierarchy as a :class:`~preview.skeletons.skeleton.Skeleton`
    (an index map applied or not); ``bvh``: its :class:`~preview.skeletons.bvh.BvhMotion`.
    ``fps``: the rate the motion is resampled to; a ``.mot`` plays at 30, so
    another rate changes its speed (said through ``warn``). ``positions``: ``"add"``, ``"replace"`` or
    None to tell from the file (:func:`position_mode`, which says what it chose through ``warn``).
    ``written``: as for :func:`encode_pose` (False: a motion for a preview, not limited to what a
    ``.mot`` file holds).
    """
    if not (math.isfinite(fps) and fps > 0):
        raise EncodeError(f"--fps {fps:g}: expected a positive number of frames per second", file=source)
    mode = position_mode(skeleton, bvh, positions, warn=warn, source=source)
    translation, rotation, animated = bvh_local_pose(skeleton, bvh, mode)
    rate = source_rate(bvh.frame_time)
    translation, rotation, count = resample(translation, rotation, rate, fps)
    pose = np.repeat(np.asarray(skeleton.rest, dtype=np.float64)[None], count, axis=0)
    pose[..., 0:3] = translation
    pose[..., 3:6] = continuous_euler(rotation, count)
    channels: dict[int, list[int]] = {b: [3, 4, 5] for b in animated}
    at = {name: b for b, name in enumerate(skeleton.names)}
    for bone, channel in bvh.channels:
        if channel.endswith("position"):
            b = at[bone]
            channels[b] = sorted(set(channels.get(b, [])) | {"XYZ".index(channel[0])})
    result = encode_pose(skeleton, pose, channels, family=family, max_error=max_error, warn=warn, source=source,
                         written=written)
    result.joint_error = joint_error(result.motion, skeleton, pose)
    if fps != FPS:
        line = (f"resampled to {fps:g} frames/s; a .mot plays at {FPS}, so this one runs {FPS / fps:.3g}× "
                "as fast as the source")
        result.notes.append(line)
        if warn:
            warn(line)
    return result


def encode_bvh_file(path, *, index_map=None, family: str = "auto", fps: float = FPS,
                    max_error: float = DEFAULT_MAX_ERROR, warn: Callable[[str], None] | None = None,
                    positions: str | None = None, written: bool = True) -> Encoded:
    """Read ``path`` (a ``.bvh``) and encode its motion on its own hierarchy (:func:`encode_bvh`).

    ``index_map``: as for :func:`preview.skeletons.loader.load_skeleton`, choosing which
    joints get a ``.mot`` index (and so a curve).
    """
    import os

    from preview.skeletons.bvh import read_bvh_motion
    from preview.skeletons.schema import load_index_map, parse_skeleton, with_index_map

    name = os.fspath(path)
    obj, bvh = read_bvh_motion(name, warn=warn, numbering=index_map is None)
    if index_map is not None:
        mapping, map_file = (load_index_map(index_map), os.fspath(index_map)) if isinstance(
            index_map, (str, os.PathLike)) else (index_map, None)
        obj = with_index_map(obj, mapping, file=map_file, skeleton_file=name)
    skeleton = parse_skeleton(obj, file=name)
    return encode_bvh(skeleton, bvh, family=family, fps=fps, max_error=max_error, warn=warn, source=name,
                      positions=positions, written=written)
