"""Evaluate curves at any frames.

    Motion ──sample_channels──▶ Channels: values (F, C) at frames (F,)

Every animated curve is a cubic Hermite spline through its keys
(``mot-format.md``, "Values and interpolation"); single-pose curves are
constant; before the first key and after the last the value is held.
Frames may be integers or fractions and are evaluated all at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from preview.mot.layout import FPS
from preview.mot.motion import Curve, Motion


def hermite(key_frames, p, m0, m1, frames) -> np.ndarray:
    """Evaluate one Hermite curve at ``frames``.

    ``key_frames`` (K,) increasing; ``p``, ``m0`` (incoming tangent), ``m1``
    (outgoing tangent) (K,); ``frames`` any shape. Tangents are per unit of
    t = (f − f_k) / (f_{k+1} − f_k), not per frame. Returns float64 of
    ``frames``' shape; values are held outside [f_0, f_{K-1}]. Non-finite keys
    give NaN or inf where they take part, without a numpy warning: the reader
    and :func:`preview.posing.posed.pose_motion` report them in their own words.
    """
    key_frames = np.asarray(key_frames, dtype=np.float64)
    p = np.asarray(p, dtype=np.float64)
    f = np.asarray(frames, dtype=np.float64)
    if len(key_frames) == 1:
        return np.full(f.shape, p[0])
    k = np.clip(np.searchsorted(key_frames, f, side="right") - 1, 0, len(key_frames) - 2)
    f0 = key_frames[k]
    t = np.clip((f - f0) / (key_frames[k + 1] - f0), 0.0, 1.0)
    t2 = t * t
    t3 = t2 * t
    with np.errstate(invalid="ignore", over="ignore"):  # 0 · inf at a key is NaN, on purpose
        return ((2 * t3 - 3 * t2 + 1) * p[k] + (t3 - 2 * t2 + t) * np.asarray(m1)[k]
                + (-2 * t3 + 3 * t2) * p[k + 1] + (t3 - t2) * np.asarray(m0)[k + 1])


def sample_curve(curve: Curve, frames) -> np.ndarray:
    """Values of one known curve at ``frames`` (any shape), float64 in the channel's unit."""
    if curve.family == "single":
        return np.full(np.shape(frames), curve.values[0], dtype=np.float64)
    return hermite(curve.frames, curve.values, curve.tangent_in, curve.tangent_out, frames)


@dataclass(eq=False)
class Channels:
    """Sampled curves of a motion.

    ``frames`` (F,) float64 frame numbers; ``keys`` one ``(bone, channel)``
    per column; ``values`` (F, C) float64; ``curves`` the source curve of
    each column (for family and code).
    """

    frames: np.ndarray
    keys: list[tuple[int, int]]
    values: np.ndarray
    curves: list[Curve]


def default_frames(motion: Motion) -> np.ndarray:
    """Frames 0 … frame_count − 1 (at least one frame), float64."""
    return np.arange(max(motion.frame_count, 1), dtype=np.float64)


def sample_channels(motion: Motion, frames=None) -> Channels:
    """Sample every known curve of ``motion`` at ``frames`` (default: each frame once).

    Unknown property codes are skipped (they are listed in ``motion.unknown``).
    When two curves animate the same bone and channel, both columns are kept;
    posing lets the later one win, as the game would overwrite the value.
    """
    frames = default_frames(motion) if frames is None else np.asarray(frames, dtype=np.float64).reshape(-1)
    curves = motion.known
    values = np.empty((len(frames), len(curves)))
    for c, curve in enumerate(curves):
        values[:, c] = sample_curve(curve, frames)
    return Channels(frames, [(c.bone, c.channel) for c in curves], values, curves)


MAX_OUTPUT_FRAMES = 100_000


def frame_times(frame_count: int, *, start: float = 0.0, end: float | None = None,
                fps: float = FPS, speed: float = 1.0) -> np.ndarray:
    """The motion frames (float64, (N,)) that the output frames show.

    Output frame i shows motion frame ``start + i · speed · 30 / fps``, up to
    ``end`` inclusive (default: the last frame, ``frame_count − 1``). With
    ``fps`` other than 30 the curves are resampled (they are continuous);
    ``speed`` 2 plays twice as fast. Raises ValueError for an empty or absurd
    range.
    """
    last = max(frame_count - 1, 0) if end is None else float(end)
    if not (np.isfinite(start) and np.isfinite(last)):
        raise ValueError("start and end must be finite")
    if not (fps > 0 and np.isfinite(fps)):
        raise ValueError(f"fps must be positive, got {fps}")
    if not (speed > 0 and np.isfinite(speed)):
        raise ValueError(f"speed must be positive, got {speed}")
    if last < start:
        raise ValueError(f"end frame {last:g} is before start frame {start:g}")
    step = speed * FPS / fps
    count = int(np.floor((last - start) / step + 1e-9)) + 1
    if count > MAX_OUTPUT_FRAMES:
        raise ValueError(f"{count} output frames is more than the limit of {MAX_OUTPUT_FRAMES}")
    return start + step * np.arange(count, dtype=np.float64)
