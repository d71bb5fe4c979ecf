"""Compare rendered frames with expected ones and report the differences.

    pixels, pixels ──compare_sequences──▶ Comparison ──write_report──▶ expected/actual/diff PNGs + summary

A frame passes when few pixels differ by more than a per-channel tolerance
and the structural similarity (SSIM, scikit-image) stays high. The defaults
absorb what llvmpipe does differently between machines — a few levels per
channel along anti-aliased edges — and catch what a person would call a
different picture: a bone a few degrees off, a joint in another colour.
"""

from __future__ import annotations

import itertools
import json
import os
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field

import numpy as np

# Defaults, chosen with the golden tests (tests/test_golden.py): llvmpipe
# rounding differs by 1–3 levels on edge pixels between CPUs and Mesa versions;
# a bone rotated by 3° at 128×128 changes well over 0.1 % of the pixels by more
# than 40 levels.
DEFAULT_TOLERANCE = 16  # levels per channel (0–255) that count as "the same"
DEFAULT_MAX_SHARE = 0.0005  # share of pixels allowed beyond the tolerance (0.05 %)
# SSIM punishes faint noise in flat areas (±3 levels everywhere gives 0.94)
# and barely notices a small moved limb, so it only guards against pictures
# that changed as a whole; the changed share is what catches a moved bone.
DEFAULT_MIN_SSIM = 0.90


@dataclass
class FrameResult:
    """How one frame compares. ``share``: pixels beyond ``tolerance`` / all pixels."""

    index: int
    share: float
    max_diff: int
    ssim: float
    passed: bool
    changed_pixels: int = 0
    files: dict = field(default_factory=dict)
    box: list | None = None      # [left, top, right, bottom) of the pixels beyond tolerance, None if none
    boxes: list = field(default_factory=list)   # the same for each place they cluster in, largest first


@dataclass
class Comparison:
    """A whole sequence: ``passed`` only when counts and sizes match and every frame passes."""

    passed: bool
    frames: list[FrameResult]
    problem: str | None = None  # a count or size mismatch, said in words
    tolerance: int = DEFAULT_TOLERANCE
    max_share: float = DEFAULT_MAX_SHARE
    min_ssim: float = DEFAULT_MIN_SSIM
    #: What else a check found, one sentence each (the view it fits now is not the recorded one); any fails it.
    findings: list[str] = field(default_factory=list)
    #: ``[bone, pixels]`` of the bones that moved between golden and actual, most first.
    moved: list = field(default_factory=list)
    #: "head, neck: up to 14 px": the first of :attr:`moved`, in words ("" for none).
    moved_text: str = ""

    @property
    def failed(self) -> list[FrameResult]:
        return [f for f in self.frames if not f.passed]


def _rgb(image) -> np.ndarray:
    a = np.asarray(image)
    if a.ndim == 2:
        a = np.repeat(a[..., None], 3, axis=2)
    return a[..., :3].astype(np.uint8, copy=False)


def compare_images(expected, actual, *, index: int = 0, tolerance: int = DEFAULT_TOLERANCE,
                   max_share: float = DEFAULT_MAX_SHARE, min_ssim: float = DEFAULT_MIN_SSIM) -> FrameResult:
    """Compare two (H, W, 3) uint8 pictures of the same size."""
    from skimage.metrics import structural_similarity

    e, a = _rgb(expected), _rgb(actual)
    diff = np.abs(e.astype(np.int16) - a.astype(np.int16)).max(axis=2)
    changed = int(np.count_nonzero(diff > tolerance))
    share = changed / diff.size
    # SSIM needs a 7×7 window; tiny pictures fall back to exact-within-tolerance.
    ssim = (float(structural_similarity(e, a, channel_axis=2, data_range=255))
            if min(e.shape[:2]) >= 7 else float(changed == 0))
    passed = share <= max_share and ssim >= min_ssim
    mask = diff > tolerance
    return FrameResult(index, share, int(diff.max(initial=0)), ssim, passed, changed, box=changed_box(mask),
                       boxes=changed_places(mask))


#: Changed pixels closer than this many pixels are one place; a report names at most PLACES of them.
PLACE_GAP, PLACES = 3, 4


def changed_places(mask: np.ndarray) -> list[list[int]]:
    """:func:`changed_box` of each place the True pixels of ``mask`` cluster in (pixels within
    :data:`PLACE_GAP` of each other), the largest first, at most :data:`PLACES` (the rest in the last):
    a turned head and its shadow on the floor are two places."""
    from scipy import ndimage

    if not mask.any():
        return []
    labels, count = ndimage.label(ndimage.binary_dilation(mask, iterations=PLACE_GAP))
    labels = np.where(mask, labels, 0)
    sizes = np.bincount(labels.ravel(), minlength=count + 1)[1:]
    order = [int(i) + 1 for i in np.argsort(-sizes, kind="stable") if sizes[i]]
    kept, rest = order[:PLACES - 1], order[PLACES - 1:]
    places = [changed_box(labels == label) for label in kept]
    if rest:
        places.append(changed_box(np.isin(labels, rest)))
    return places


def changed_box(mask: np.ndarray) -> list[int] | None:
    """``[left, top, right, bottom]`` (right and bottom exclusive) of the True pixels of ``mask`` (H, W),
    None when there are none."""
    rows, columns = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if not rows.size:
        return None
    return [int(columns[0]), int(rows[0]), int(columns[-1]) + 1, int(rows[-1]) + 1]


def compare_sequences(expected: Iterable, actual: Iterable, *, on_failure=None, **options) -> Comparison:
    """Compare frame by frame, one expected and one actual frame at a time (iterables of (H, W, 3) uint8:
    memory stays at two frames however many there are). A count or size mismatch fails with
    ``problem`` set, never raises. ``on_failure(result, expected_frame, actual_frame)`` is called for
    each failing frame while its pictures are at hand (:func:`write_failure_pictures`)."""
    settings = {k: options.get(k, d) for k, d in
                (("tolerance", DEFAULT_TOLERANCE), ("max_share", DEFAULT_MAX_SHARE), ("min_ssim", DEFAULT_MIN_SSIM))}
    expected, actual = iter(expected), iter(actual)
    results = []
    for i in itertools.count():
        e = next(expected, None)
        a = next(actual, None)
        if e is None or a is None:
            if e is None and a is None:
                break
            counts = (i + (e is not None) + sum(1 for _ in expected), i + (a is not None) + sum(1 for _ in actual))
            return Comparison(False, [], f"expected {counts[0]} frames, got {counts[1]}", **settings)
        if np.shape(e)[:2] != np.shape(a)[:2]:
            return Comparison(False, results, f"frame {i}: expected size {np.shape(e)[1]}×{np.shape(e)[0]}, "
                                              f"got {np.shape(a)[1]}×{np.shape(a)[0]}", **settings)
        results.append(compare_images(e, a, index=i, **settings))
        if on_failure is not None and not results[-1].passed:
            on_failure(results[-1], e, a)
    return Comparison(all(r.passed for r in results), results, None, **settings)


def diff_image(expected, actual, tolerance: int = DEFAULT_TOLERANCE) -> np.ndarray:
    """A picture of what changed: the expected frame faded to grey, changed pixels in magenta.

    Pixels beyond ``tolerance`` are full magenta; smaller differences are a
    faint tint, so drift is visible without hiding the real change.
    """
    e, a = _rgb(expected).astype(np.float32), _rgb(actual).astype(np.float32)
    diff = np.abs(e - a).max(axis=2)
    grey = e.mean(axis=2, keepdims=True) * 0.25 + 191
    out = np.repeat(grey, 3, axis=2)
    magenta = np.array([255, 0, 255], np.float32)
    faint = (diff > 0) & (diff <= tolerance)
    out[faint] = out[faint] * 0.6 + magenta * 0.4
    out[diff > tolerance] = magenta
    # A frame one pixel outside each place that changed, so a small change is found at a glance.
    height, width = diff.shape
    frame = np.zeros(diff.shape, dtype=bool)
    for box in changed_places(diff > tolerance):
        left, top = max(box[0] - 1, 0), max(box[1] - 1, 0)
        right, bottom = min(box[2], width - 1), min(box[3], height - 1)
        frame[top:bottom + 1, [left, right]] = True
        frame[[top, bottom], left:right + 1] = True
    out[frame & ~(diff > tolerance)] = BOX_COLOR
    return out.astype(np.uint8)


#: The rectangle around the changed pixels on a diff picture: a blue that neither grey nor magenta is.
BOX_COLOR = (0, 120, 255)


def write_report(comparison: Comparison, expected: list, actual: list, report_dir: str,
                 labels: list | None = None, extra: dict | None = None) -> dict:
    """Write expected/actual/diff PNGs of each failing frame and ``summary.txt``/``summary.json``.

    ``labels``: a name per frame for the files (default: the frame index).
    ``extra``: more keys for ``summary.json`` (what was checked against what).
    Returns the summary dict (also what ``summary.json`` holds).
    """
    from preview.files.atomic import write_bytes_atomically

    os.makedirs(report_dir, exist_ok=True)
    for result in comparison.failed:
        if not result.files:        # not written while comparing (on_failure)
            write_failure_pictures(result, expected[result.index], actual[result.index], report_dir,
                                   labels[result.index] if labels else result.index, comparison.tolerance)
    summary = {**summary_dict(comparison, labels), **(extra or {})}
    # summary.json is what --accept-failing trusts later: whole or not there.
    write_bytes_atomically(os.path.join(report_dir, "summary.json"), json.dumps(summary, indent=2).encode())
    write_bytes_atomically(os.path.join(report_dir, "summary.txt"),
                           ("\n".join(verdict_lines(comparison, labels)) + "\n").encode())
    return summary


def write_failure_pictures(result: FrameResult, expected, actual, report_dir: str, label,
                           tolerance: int = DEFAULT_TOLERANCE) -> None:
    """The expected, actual and diff PNGs of one failing frame in ``report_dir``
    (``frame_<label>_expected.png`` …), recorded in ``result.files``."""
    from PIL import Image

    from preview.files.atomic import atomic_output
    from preview.files.oserror import output_error

    os.makedirs(report_dir, exist_ok=True)
    stem = os.path.join(report_dir, f"frame_{label}")
    e, a = _rgb(expected), _rgb(actual)
    for kind, picture in (("expected", e), ("actual", a), ("diff", diff_image(e, a, tolerance))):
        path = f"{stem}_{kind}.png"
        try:
            with atomic_output(path, suffix=".png", fsync=False) as tmp:     # pictures to look at
                Image.fromarray(picture).save(tmp, format="PNG")
        except OSError as exc:          # a full disk: Pillow's error names no file
            raise output_error(exc, path) from None
        result.files[kind] = path


def summary_dict(comparison: Comparison, labels: list | None = None) -> dict:
    frames = []
    for r in comparison.frames:
        d = asdict(r)
        if labels:
            d["label"] = labels[r.index]
        frames.append(d)
    return {"passed": comparison.passed, "problem": comparison.problem,
            "tolerance": comparison.tolerance, "max_share": comparison.max_share, "min_ssim": comparison.min_ssim,
            "frames_compared": len(comparison.frames), "frames_failed": len(comparison.failed),
            "findings": list(comparison.findings), "moved": [list(m) for m in comparison.moved],
            "moved_text": comparison.moved_text, "frames": frames}


def verdict_lines(comparison: Comparison, labels: list | None = None) -> list[str]:
    """One line per failing frame (or the mismatch), then a one-line total."""
    lines = []
    if comparison.problem:
        lines.append(f"FAIL {comparison.problem}")
    if comparison.moved_text and not comparison.passed:
        lines.append(f"FAIL moved most: {comparison.moved_text}")
    for r in comparison.failed:
        label = labels[r.index] if labels else r.index
        where = f" — diff {r.files['diff']}" if "diff" in r.files else ""
        lines.append(f"FAIL frame {label}: {frame_words(asdict(r), comparison.tolerance)}{where}")
    lines.extend(f"FAIL view: {finding}" for finding in comparison.findings)
    verdict = "match" if comparison.passed else "MISMATCH"
    lines.append(f"{verdict}: {len(comparison.frames) - len(comparison.failed)}/{len(comparison.frames)} frames "
                 f"within tolerance")
    return lines


def frame_words(frame: dict, tolerance: int) -> str:
    """A failing frame of a summary (:func:`summary_dict`) in words: how much changed, and where."""
    words = (f"{frame['share']:.3%} of pixels differ by more than {tolerance} (max {frame['max_diff']}), "
             f"SSIM {frame['ssim']:.4f}")
    places = frame.get("boxes") or ([frame["box"]] if frame.get("box") else [])
    said = [f"x {b[0]}..{b[2] - 1}, y {b[1]}..{b[3] - 1}" for b in places]
    if len(said) == 1:
        words += f", within {said[0]}"
    elif said:
        words += f", in {len(said)} places: {'; '.join(said)}"
    return words
