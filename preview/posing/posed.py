"""Posing a motion for drawing: joints a chunk of frames at a time, checked and reported in words.

    Motion + Skeleton + times ──PosedMotion──▶ chunks of (n, B, 3) world joints
                              ──checked_poses / pose_motion──▶ the same, checked (PoseError, warnings)

A :class:`PosedMotion` poses a chunk of frames when asked, so nothing here holds
more than a chunk beyond what the caller keeps; :func:`pose_motion` keeps all
(F, B, 3). :mod:`preview.render.motion` draws from these.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from preview.errors import PreviewError
from preview.log import warn as log_warn
from preview.mot.motion import Motion
from preview.posing.pose import POSE_CHUNK_JOINTS as _POSE_CHUNK_JOINTS
from preview.posing.pose import Pose, chunk_frames, pose_channels
from preview.posing.sample import Channels, default_frames, sample_channels


class PoseError(PreviewError):
    """A pose that cannot be drawn (joint positions that are not finite)."""




def motion_pose(motion: Motion, skeleton, times=None, *, channels: Channels | None = None,
                warn: Callable[[str], None] | None = log_warn) -> tuple[np.ndarray, Channels]:
    """Every bone's nine channels at frames ``times``: ``(pose (F, B, 9) float64, channels)``.

    ``pose`` is the skeleton's rest pose with each sampled curve replacing its
    channel (:func:`preview.posing.pose.pose_channels`): translation in model units,
    Euler XYZ rotation in radians, scale factors. ``channels`` are the sampled
    curves it was made from. ``times``: motion frames (F,), fractions
    allowed; default every frame once. Curves for bones the skeleton lacks,
    and non-finite samples, are reported once through ``warn``.
    """
    n_frames = len(channels.frames) if channels is not None else (
        max(motion.frame_count, 1) if times is None else int(np.size(times)))
    check_pose_size(n_frames, len(skeleton.names))
    if channels is None:
        channels = sample_channels(motion, times)
    pose, missing = pose_channels(skeleton, channels.keys, channels.values)
    if warn:
        _report_channels(missing, int((~np.isfinite(channels.values)).sum()), warn)
    return pose, channels


#: Joint-frames posed at once (:data:`preview.posing.pose.POSE_CHUNK_JOINTS`): a chunk's (frames, B, 9) pose and
#: (frames, B, 4, 4) matrices stay at 32 MiB each whatever the motion's length.
POSE_CHUNK_JOINTS = _POSE_CHUNK_JOINTS
#: Most joint positions (frames × bones) one pose holds: (F, B, 3) float64 is 24 bytes each,
#: 768 MiB at the limit. 65 535 frames of a 512-bone skeleton fit; a 65 536-bone one, 512 frames.
MAX_JOINT_FRAMES = 2**25
#: Most skin matrices (frames × the model's joints) a posed game model holds: (F, J, 4, 4) float64
#: is 128 bytes each, 512 MiB at the limit; 2 000 frames of a 2 048-joint model fit.
MAX_SKIN_MATRICES = 2**22
#: Joint-frames a :class:`PosedMotion` poses at once: its temporaries (pose, Euler rotations, local and
#: world matrices, about 500 bytes a joint-frame) stay near 16 MiB, the constant a streamed render holds
#: above its pictures; posing costs per chunk a Python step per bone, small beside drawing the frames.
STREAM_CHUNK_JOINTS = 2**15


def check_pose_size(frames: int, bones: int, source: str | None = None) -> None:
    """Refuse, before anything is allocated, a pose of more than :data:`MAX_JOINT_FRAMES` joint positions."""
    if frames * bones > MAX_JOINT_FRAMES:
        raise PoseError(f"{frames} frames × {bones} bones is {frames * bones} joint positions, more than the "
                        f"{MAX_JOINT_FRAMES} one pose holds ({MAX_JOINT_FRAMES * 24 // 2**20} MiB); show fewer "
                        f"frames (--start, --end, --fps) or use a skeleton with fewer bones", file=source)


def check_skin_size(frames: int, joints: int, source: str | None = None) -> None:
    """Refuse, before anything is allocated, a model's pose of more than :data:`MAX_SKIN_MATRICES`."""
    if frames * joints > MAX_SKIN_MATRICES:
        raise PoseError(f"{frames} frames × {joints} model joints is {frames * joints} skin matrices, more than the "
                        f"{MAX_SKIN_MATRICES} a posed model holds ({MAX_SKIN_MATRICES * 128 // 2**20} MiB); show "
                        f"fewer frames (--start, --end, --fps)", file=source)


class PosedMotion:
    """``motion`` posed on ``skeleton`` at frames ``times``, made a chunk of frames at a time when asked.

    A :class:`~preview.view.figure.JointSource`: :meth:`chunk` samples the curves
    at those frames, poses them and returns the world joints (n, D, 3), so
    a renderer fed this holds one chunk, not the motion; :meth:`poses`
    walks every chunk in order. ``joints``: the skeleton bones whose joints
    it gives (default all, D = B; :meth:`drawn` picks some). ``channels``:
    already sampled curves to pose instead of sampling (their frames are the
    frames). Nothing is checked or reported here: :func:`checked_poses` does
    that, once, on a first pass.
    """

    def __init__(self, motion: Motion, skeleton, times=None, *, channels: Channels | None = None, joints=None):
        self.motion, self.skeleton, self._channels = motion, skeleton, channels
        if channels is not None:
            self.frames = np.asarray(channels.frames, dtype=np.float64)
        else:
            self.frames = default_frames(motion) if times is None else np.asarray(times, dtype=np.float64).reshape(-1)
        self.joints = None if joints is None else np.asarray(joints, dtype=np.int64)
        self.frame_count = len(self.frames)
        self.joint_count = len(skeleton.names) if joints is None else len(self.joints)
        self.chunk_frames = chunk_frames(len(skeleton.names), STREAM_CHUNK_JOINTS)

    def drawn(self, joints) -> PosedMotion:
        """The same motion giving only the joints of skeleton bones ``joints`` (D,)."""
        drawn = PosedMotion(self.motion, self.skeleton, self.frames, channels=self._channels, joints=joints)
        drawn.chunk_frames = self.chunk_frames
        return drawn

    def sampled(self, first: int, stop: int) -> Channels:
        """The curves at frames ``first … stop − 1``: :class:`~preview.posing.sample.Channels`."""
        if self._channels is not None:
            c = self._channels
            return Channels(c.frames[first:stop], c.keys, c.values[first:stop], c.curves)
        return sample_channels(self.motion, self.frames[first:stop])

    def pose(self, first: int, stop: int) -> tuple[Pose, Channels]:
        """Frames ``first … stop − 1`` as a :class:`~preview.posing.pose.Pose` of every bone, and their curves."""
        channels = self.sampled(first, stop)
        values, _ = pose_channels(self.skeleton, channels.keys, channels.values)
        return Pose.of(self.skeleton, values), channels

    def chunk(self, first: int, stop: int) -> np.ndarray:
        """(stop − first, D, 3) float64 world joint positions, model units."""
        return _joints(self.pose(first, stop)[0], self.joints)

    def poses(self):
        """``(first frame, Pose, Channels)`` of every chunk of :attr:`chunk_frames` frames, in order."""
        for first in range(0, self.frame_count, self.chunk_frames):
            yield (first, *self.pose(first, min(first + self.chunk_frames, self.frame_count)))


def _joints(pose: Pose, joints=None) -> np.ndarray:
    # Extreme rest or motion values (1e307 offsets, 1e300 scale) overflow to inf or NaN in
    # the products; that is reported in words (checked_poses), not as numpy's RuntimeWarnings.
    with np.errstate(over="ignore", invalid="ignore", under="ignore"):
        positions = pose.joints()
    return positions if joints is None else positions[:, joints]


def checked_poses(posed: PosedMotion, *, warn: Callable[[str], None] | None = log_warn, source: str | None = None,
                  drawable: bool = True):
    """:meth:`PosedMotion.poses` with the checks and reports of :func:`pose_motion`, chunk by chunk.

    Yields ``(first frame, Pose, world joints (n, B, 3))`` of every bone. After
    the last chunk (so only when the whole motion has been walked) it reports
    through ``warn`` and raises :class:`PoseError` as :func:`pose_motion` says.
    """
    skeleton = posed.skeleton
    bones = len(skeleton.names)
    zero, negative = np.zeros(bones, dtype=bool), np.zeros(bones, dtype=bool)
    missing: list[int] = []
    non_finite = non_finite_joints = 0
    first_undrawable = first_non_finite = None
    finite_all, farthest, single, origin = True, 0.0, True, None
    for first, pose, chunk in posed.poses():
        missing = _missing(skeleton, chunk)
        non_finite += int((~np.isfinite(chunk.values)).sum())
        scale = pose.values[..., 6:9]
        zero |= (scale == 0).any(axis=(0, 2))
        negative |= (scale < 0).any(axis=(0, 2))
        positions = _joints(pose)
        # Checked chunk by chunk: whole-array temporaries would be as large as the positions.
        finite = np.isfinite(positions).all(axis=2)                                    # (chunk, B)
        undrawable = ~finite | (np.abs(positions) > MAX_DRAWABLE).any(axis=2)
        if first_undrawable is None and undrawable.any():
            frame, bone = (int(v[0]) for v in np.nonzero(undrawable))
            first_undrawable = (first + frame, bone, positions[frame, bone].tolist())
        if first_non_finite is None and not finite.all():
            frame, bone = (int(v[0]) for v in np.nonzero(~finite))
            first_non_finite = (first + frame, bone)
        non_finite_joints += int((~finite).sum())
        if positions.size:
            finite_all = finite_all and bool(finite.all())
            if finite_all:
                farthest = max(farthest, float(np.abs(positions).max()))
            if origin is None:
                origin = positions[0, 0].copy()
            single = single and bool((positions == origin).all())
        yield first, pose, positions
    if warn:
        _report_channels(missing, non_finite, warn)
    if first_undrawable is not None:
        frame, bone, where = first_undrawable
        if drawable:
            raise PoseError(f"joint {skeleton.names[bone]!r} at output frame {frame} is at "
                            f"{where}, beyond what can be drawn (±{MAX_DRAWABLE:g} "
                            f"units); check the motion's position and scale curves and the skeleton's rest pose",
                            file=source)
        if warn and first_non_finite is not None:
            frame, bone = first_non_finite
            warn(f"{non_finite_joints} joint positions overflow to infinity or NaN (first: joint "
                 f"{skeleton.names[bone]!r} at frame {frame}); they are written as null")
    if warn:
        for message in pose_warnings(zero, negative, farthest if finite_all else math.inf,
                                     single and origin is not None, skeleton):
            warn(message)


def _missing(skeleton, channels: Channels) -> list[int]:
    """The sorted ``.mot`` bone indices of curves the skeleton has no bone for (as :func:`pose_channels`)."""
    keys = np.asarray(channels.keys, dtype=np.int64).reshape(-1, 2)
    return sorted(set(keys[skeleton.bones_for_indices(keys[:, 0]) < 0, 0].tolist()))


def pose_motion(motion: Motion, skeleton, times=None, *, channels: Channels | None = None,
                warn: Callable[[str], None] | None = log_warn, source: str | None = None,
                drawable: bool = True) -> np.ndarray:
    """World joint positions (F, B, 3) of ``skeleton`` posed by ``motion`` at frames ``times``.

    ``times``: motion frames (F,), fractions allowed; default every frame once.
    Curves for bones the skeleton lacks are reported once through ``warn``
    and ignored; so are poses that would show little (zero or negative scale,
    joints flung far away: :func:`pose_warnings`). With ``drawable``, joint
    positions that are not finite or beyond :data:`MAX_DRAWABLE` raise
    :class:`PoseError` naming ``source``; without, they are kept (``dump``
    writes them as null) and reported once.

    Frames are sampled and posed :data:`STREAM_CHUNK_JOINTS` joint-frames at a time, so
    memory beyond the result stays flat in the frame count; more than
    :data:`MAX_JOINT_FRAMES` frames × bones raise :class:`PoseError` first.
    To render without holding the result, give a :class:`PosedMotion` to
    :func:`figure_renderer` instead.
    """
    posed = PosedMotion(motion, skeleton, times, channels=channels)
    check_pose_size(posed.frame_count, len(skeleton.names), source)
    positions = np.empty((posed.frame_count, len(skeleton.names), 3))
    for first, _, joints in checked_poses(posed, warn=warn, source=source, drawable=drawable):
        positions[first:first + len(joints)] = joints
    return positions


def _report_channels(missing: list[int], non_finite: int, warn: Callable[[str], None]) -> None:
    if missing:
        warn(f"the skeleton has no bone with .mot index {', '.join(map(str, missing))}; "
             f"curves for {'it' if len(missing) == 1 else 'them'} are ignored")
    if non_finite:
        warn(f"{non_finite} sampled values are NaN or infinite; the rest pose is used there")


# Joints farther than this from the origin (model units) make the fitted
# picture show little but a dot: worth a word.
FAR = 1e5
# Beyond this GL's float32 vertices lose the figure entirely (and overflow past 3e38).
MAX_DRAWABLE = 1e12


def pose_warnings(zero: np.ndarray, negative: np.ndarray, farthest: float, single_point: bool,
                  skeleton) -> list[str]:
    """What would make the picture misleading or empty, in words; [] when all is well.

    ``zero``, ``negative``: (B,) bool, bones with a zero or negative scale
    factor in some frame; ``farthest``: the largest |coordinate| of any
    joint in any frame (``inf`` when some is not finite); ``single_point``:
    every joint of every frame is at one point. Zero scale collapses the
    bones below onto their joint; negative scale mirrors them; both are drawn
    as given (the game would do the same), with a warning.
    """
    def bones(mask) -> str:
        names = [skeleton.names[b] for b in np.flatnonzero(mask)]
        return ", ".join(repr(n) for n in names[:5]) + (f" and {len(names) - 5} more" if len(names) > 5 else "")

    out = []
    if zero.any():
        out.append(f"zero scale on {bones(zero)}: the bones below collapse onto the joint")
    if negative.any():
        out.append(f"negative scale on {bones(negative)}: the bones below are mirrored")
    if farthest > FAR:
        if math.isfinite(farthest):
            out.append(f"joints reach {farthest:.3g} units from the origin; the fitted picture will show the "
                       f"figure tiny")
    elif single_point:
        out.append("every joint is at the same point in every frame: the picture shows a single dot")
    return out
