"""Pose values into ``.mot`` curves: each channel in the smallest family that stays within ``max_error``.

    pose values (F, B, 9) at 30 fps ──encode_pose──▶ Encoded (Motion, the error of every curve)
    BVH (preview.convert.bvh_motion: bvh_local_pose, resample) ──▶ pose values ──encode_pose──▶ .mot

What a BVH frame means (the Biovision convention, [kin] in ``docs/mot-format.md``
terms: how every BVH reader and writer we know poses it): a joint's local
transform is ``T(OFFSET + position channels) · R`` (or ``T(position channels)
· R`` where the channels restate the OFFSET: :func:`position_mode`) with ``R`` the product of
its rotation channels **in the order they are listed** (``Zrotation Xrotation
Yrotation`` is ``Rz · Rx · Ry``, intrinsic axes), angles in degrees. The
``.mot`` holds Euler XYZ about fixed axes (R = Rz·Ry·Rx), so every frame's
rotation is converted through scipy's :class:`~scipy.spatial.transform.Rotation`
and the angles are made continuous from frame to frame: each frame takes,
of the two Euler triples of its rotation, the one nearest the frame before,
shifted by whole turns (no 2π jumps, no flips through gimbal lock), so a spline
between keys turns the short way.

Then, per bone and channel, with a key at every output frame:

* a channel equal to the bone's rest value in every frame needs no curve
  (posing keeps the rest value); one that is constant becomes a single-pose
  record;
* the others become Hermite curves, tangents from the samples (central
  differences per frame; a key every frame makes that the tangent per unit t);
* ``family="auto"`` takes, for each curve, the smallest family (quantized, then
  semi, then full) whose decoded curve stays within ``max_error`` of the
  source, measured on the written and read-back bytes at every frame and
  half-way between frames.

A ``.mot`` holds at most 254 records: past that, channels that vary by less
than ``max_error`` become single-pose records too (with a warning), and if that
is not enough :class:`EncodeError` says how many there are.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from preview.errors import PreviewError
from preview.mot.layout import FPS
from preview.mot.motion import Curve, Motion
from preview.mot.read import read_mot
from preview.mot.write import write_mot

if TYPE_CHECKING:
    pass

# scipy is imported where a rotation is made: the command line takes FAMILIES and DEFAULT_MAX_ERROR
# from here for every command's parser, and scipy.spatial costs ``info`` most of a second.

#: The ``--family`` choices.
FAMILIES = ("auto", "full", "semi", "quantized")
#: Smallest first, by bytes per key (quantized 4, semi 8, full 16).
AUTO_ORDER = ("quantized", "semi", "full")
#: Default ``--max-error``, in the channel's unit (radians; model units for positions).
DEFAULT_MAX_ERROR = 1e-3
#: The record count of a ``.mot`` is a u8 and the terminator is one of them.
MAX_CURVES = 254
#: The quantized family's pghalf base and step cannot go past this magnitude.
PGHALF_MAX = 65472.0


class EncodeError(PreviewError):
    """A motion that a ``.mot`` cannot hold (too many curves, too many frames, values out of range)."""


@dataclass(eq=False)
class Encoded:
    """The result of :func:`encode_bvh`.

    ``motion``: the curves, as :func:`preview.mot.read.read_mot` reads them back
    from ``data``, the ``.mot`` bytes (for a motion made ``written=False``,
    the curves as made, and ``data`` empty). ``index_map``: ``{bone name: .mot
    index}`` of the bones the curves address. ``families``: how many curves
    of each family. ``worst``: the largest difference between a decoded curve
    and its source, in the channel's unit. ``joint_error``: the largest
    distance between a joint posed by the decoded motion and by the source,
    at any frame, as a share of the figure's size (the largest extent of its
    rest pose); set by :func:`encode_bvh`. ``notes``: what was decided for
    the user, one line each.
    """

    motion: Motion
    data: bytes
    index_map: dict[str, int]
    families: dict[str, int]
    worst: float
    notes: list[str] = field(default_factory=list)
    joint_error: float | None = None


# --------------------------------------------------------------------------
# BVH frames -> local transforms


# --------------------------------------------------------------------------
# Local pose -> curves


def encode_pose(skeleton, pose: np.ndarray, channels: dict[int, list[int]], *, family: str = "auto",
                max_error: float = DEFAULT_MAX_ERROR, warn: Callable[[str], None] | None = None,
                source: str | None = None, written: bool = True) -> Encoded:
    """Curves for a local pose sampled at every frame.

    ``pose``: (F, B, 9) float64 in ``.mot`` channel order (translation, Euler
    XYZ radians, scale) at frames 0 … F − 1; ``channels``: for each bone
    position, the channels (0–8) the source animates. Bones without a ``.mot``
    index get no curves. Raises :class:`EncodeError` (naming ``source``) for
    what a ``.mot`` cannot hold. ``written``: False for a motion kept in memory
    (a preview): then it may hold more than :data:`MAX_CURVES` curves, since
    no record count has to fit a byte, ``motion`` is the curves as made, not
    read back, and ``data`` is empty.
    """
    from preview.skeletons.limits import NO_INDEX

    if family not in FAMILIES:
        raise ValueError(f"family must be one of {FAMILIES}, got {family!r}")
    frames_n = len(pose)
    if frames_n > 0xFFFF:
        raise EncodeError(f"{frames_n} frames at {FPS} fps; a .mot holds at most 65535", file=source)
    notes: list[str] = []
    say = notes.append
    moves = {b for b, cs in channels.items()
             if any(not np.array_equal(pose[:, b, c], np.full(frames_n, skeleton.rest[b, c])) for c in cs)}
    lost = sorted(b for b in moves if skeleton.indices[b] == NO_INDEX)
    if lost:
        names = ", ".join(repr(skeleton.names[b]) for b in lost[:3]) + (" …" if len(lost) > 3 else "")
        say(f"{len(lost)} animated joints have no .mot index, so their motion is not encoded ({names}); "
            "--index-map chooses which joints get one")
    # (bone position, channel, values (F,)) of every channel that differs from the rest pose somewhere.
    wanted = []
    for b in sorted(moves):
        if skeleton.indices[b] == NO_INDEX:
            continue
        for c in channels[b]:
            values = pose[:, b, c]
            if not np.array_equal(values, np.full(frames_n, skeleton.rest[b, c])):
                wanted.append((b, c, values))
    constant = [np.ptp(v) == 0 for _, _, v in wanted]
    if written and len(wanted) > MAX_CURVES:
        # Records are what is limited, not keys, so a single-pose record saves nothing here:
        # only leaving a channel to the rest pose does, which is fair for one within max_error of it.
        near = [k for k, (b, c, v) in enumerate(wanted) if np.abs(v - skeleton.rest[b, c]).max() <= max_error]
        if near:
            keep = set(range(len(wanted))) - set(near[:len(wanted) - MAX_CURVES])
            say(f"{len(wanted) - len(keep)} channels within --max-error {max_error:g} of the rest pose are left "
                f"to the rest pose, to fit the {MAX_CURVES} records a .mot holds")
            wanted = [wanted[k] for k in sorted(keep)]
            constant = [np.ptp(v) == 0 for _, _, v in wanted]
    if written and len(wanted) > MAX_CURVES:
        raise EncodeError(f"{len(wanted)} animated channels need {len(wanted)} curves; a .mot holds at most "
                          f"{MAX_CURVES} records. --index-map can give fewer joints a .mot index, or "
                          "--max-error can let more channels rest", file=source)

    frames = np.arange(frames_n, dtype=np.int64)
    candidates = AUTO_ORDER if family == "auto" else (family,)
    chosen: list[Curve | None] = [None] * len(wanted)
    errors = np.full(len(wanted), np.inf)
    for k, ((b, c, values), flat) in enumerate(zip(wanted, constant)):
        if flat:
            chosen[k] = Curve.make(int(skeleton.indices[b]), "single", c, [0], [values[0]])
    for name in candidates:
        todo = [k for k in range(len(wanted)) if chosen[k] is None]
        if not todo:
            break
        trial = {k: _curve(int(skeleton.indices[wanted[k][0]]), name, wanted[k][1], frames, wanted[k][2])
                 for k in todo}
        if name == "quantized":
            # pghalf stores base and step; past its range the family cannot hold the curve at all.
            trial = {k: cv for k, cv in trial.items()
                     if max(np.abs(cv.values).max(), np.abs(cv.tangent_in).max()) * 2 < PGHALF_MAX}
        measured = _decoded_errors(list(trial.values()), [wanted[k][2] for k in trial], frames_n)
        last = name == candidates[-1]
        for (k, curve), error in zip(trial.items(), measured):
            if error <= max_error or last:
                chosen[k], errors[k] = curve, error
    if any(curve is None for curve in chosen):
        k = chosen.index(None)
        b, c, _ = wanted[k]
        raise EncodeError(f"joint {skeleton.names[b]!r} channel {c}: values beyond ±{PGHALF_MAX:g}, which the "
                          "quantized family cannot hold; use --family semi or full", file=source)
    for k, curve in enumerate(chosen):
        if curve.family == "single":
            errors[k] = float(np.abs(np.float32(curve.values[0]) - wanted[k][2]).max())

    motion = Motion(frame_count=frames_n, loop=False, curves=list(chosen))
    data = write_mot(motion) if written else b""
    back = read_mot(data, name=source) if written else motion
    counts: dict[str, int] = {}
    for curve in chosen:
        counts[curve.family] = counts.get(curve.family, 0) + 1
    index_map = {skeleton.names[b]: int(skeleton.indices[b]) for b in range(len(skeleton))
                 if skeleton.indices[b] != NO_INDEX}
    worst = float(errors.max(initial=0.0))
    if family != "auto" and worst > max_error:
        say(f"the {family} family stays within {worst:.3g} of the source, more than --max-error {max_error:g}")
    for note in notes if warn else ():
        warn(note)
    return Encoded(back, data, index_map, counts, worst, notes)


def _curve(bone: int, family: str, channel: int, frames: np.ndarray, values: np.ndarray) -> Curve:
    """A Hermite curve keyed at every frame, tangents from the samples (per frame = per unit t)."""
    tangent = np.gradient(values) if len(values) > 1 else np.zeros_like(values)
    return Curve.make(bone, family, channel, frames, values, tangent, tangent)


def _decoded_errors(curves: list[Curve], sources: list[np.ndarray], frames_n: int) -> np.ndarray:
    """Per curve, the largest |decoded − intended| after writing and reading back: at every frame
    against the source samples, half-way between frames against the unquantized spline."""
    from preview.posing.sample import hermite, sample_curve

    if not curves:
        return np.zeros(0)
    back = Motion(frame_count=frames_n, loop=False)
    for first in range(0, len(curves), MAX_CURVES):           # as many as a .mot holds at a time
        part = curves[first:first + MAX_CURVES]
        back.curves += read_mot(write_mot(Motion(frame_count=frames_n, loop=False, curves=part))).curves
    at = np.arange(frames_n, dtype=np.float64)
    mid = at[:-1] + 0.5
    out = np.empty(len(curves))
    for k, (mine, read, src) in enumerate(zip(curves, back.curves, sources)):
        on_keys = np.abs(sample_curve(read, at) - src).max()
        between = np.abs(sample_curve(read, mid) - hermite(mine.frames, mine.values, mine.tangent_in,
                                                           mine.tangent_out, mid)).max(initial=0.0)
        out[k] = max(on_keys, between)
    return out


# --------------------------------------------------------------------------
# The whole arrow


def joint_error(motion: Motion, skeleton, pose: np.ndarray) -> float:
    """Largest joint distance between ``motion`` posed on ``skeleton`` and the source ``pose`` (F, B, 9),
    over the figure's size (the largest extent of its rest pose; 1 for a figure that is a point)."""
    from preview.posing.pose import Pose
    from preview.posing.posed import pose_motion

    source = Pose.of(skeleton, pose).joints()
    decoded = pose_motion(motion, skeleton, warn=None, drawable=False)
    rest = Pose.rest(skeleton).joints()[0]
    size = float(np.ptp(rest, axis=0).max(initial=0.0)) or 1.0
    return float(np.linalg.norm(decoded - source, axis=-1).max(initial=0.0)) / size
