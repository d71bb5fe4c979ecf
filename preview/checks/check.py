"""The check as a library call: CheckRequest ──check──▶ CheckResult.

    motion + skeleton or model ──draw──▶ frames ──compare with the golden set──▶ verdict, report
                                                 (or with ``update``: ──golden──▶ the set written)

What ``mot-preview check`` does for one motion, the same for the command
line, its batches and the pytest plugin: each makes a :class:`CheckRequest`
and reads the :class:`CheckResult`. A problem with the input (a broken
motion, a missing golden set, options that do not go together) raises the
library's :class:`~preview.errors.PreviewError` (:class:`StaleGoldenError`
when the set was made with other settings than the request asks for);
nothing here prints or exits, and warnings go to :mod:`preview.log`.

    >>> result = check(CheckRequest("walk.mot", golden="golden/walk", skeleton="bones.json"))
    >>> result.passed, result.lines[-1]
    (True, 'walk.mot: match: 3/3 frames within tolerance')
"""

from __future__ import annotations

import math
import numbers
import os
from dataclasses import dataclass, fields, replace

import numpy as np

from preview.checks.compare import DEFAULT_MAX_SHARE, DEFAULT_MIN_SSIM, DEFAULT_TOLERANCE, Comparison
from preview.checks.draw import Progress, check_frames, load_drawn, read_motion, selected_times
from preview.checks.golden import GoldenError
from preview.checks.verdict import FAIL, OK
from preview.errors import UsageError
from preview.view.options import RenderOptions, default_azimuth

#: Joint positions (frames × bones) golden.json keeps for naming the bones that moved: about 8 MB of it,
#: half of what a golden.json may be (preview.checks.golden.MAX_META_BYTES).
MAX_RECORDED_JOINTS = 100_000


class StaleGoldenError(GoldenError):
    """The golden set was made with other settings than a check asks for (``settings``: their names)."""

    def __init__(self, message: str, *, settings: list[str] | None = None, file: str | None = None):
        super().__init__(message, file=file)
        self.settings = settings or []


@dataclass(frozen=True)
class CheckRequest:
    """One motion checked against its golden set, or with ``update`` the golden set written.

    Each field is an option of ``mot-preview check`` (``index_map`` is ``--index-map``):

    - ``motion``: a ``.mot``, ``ARCHIVE.dat:MEMBER`` or a ``.bvh`` (posed on its own
      hierarchy unless ``skeleton`` or ``model`` is given); ``golden``: the set's directory
      (with ``golden_per_renderer``, the directory holding one per renderer);
    - what is drawn: ``skeleton`` and/or ``model`` (``bones``: the stick figure over the mesh),
      ``entry``, ``index_map``, ``skin``, ``root``, ``up``, ``scale``; how the motion is read:
      ``any_magic``, ``strict``, ``game``, ``bvh_positions``;
    - the picture, which an update records: ``options`` (None: the defaults, a model seen
      from :data:`preview.view.options.MODEL_AZIMUTH`) and the motion frames: ``frames``, else
      ``start`` to ``end`` at ``options.frame_rate``, played at ``speed``. A check draws what
      the set recorded; given ``options``, it first makes sure the set was made with them (and
      with these frames, ``up``, ``scale`` and ``bones``), else :class:`StaleGoldenError`;
    - the limits of :func:`preview.checks.compare.compare_images`: ``tolerance``,
      ``max_share``, ``min_ssim``; ``refit``: draw under the view fitted now, not the recorded one;
    - ``report``: where a failing check's pictures and summary go (cleared first).
    """

    motion: str
    golden: str
    skeleton: str | None = None
    model: str | None = None
    bones: bool = False
    entry: int | None = None
    index_map: str | None = None
    skin: int | None = None
    root: str | None = None
    up: str | None = None
    scale: float | None = None
    any_magic: bool = False
    strict: bool = False
    game: str | None = None
    bvh_positions: str | None = None
    options: RenderOptions | None = None
    frames: tuple[float, ...] | None = None
    start: float = 0.0
    end: float | None = None
    speed: float = 1.0
    tolerance: int = DEFAULT_TOLERANCE
    max_share: float = DEFAULT_MAX_SHARE
    min_ssim: float = DEFAULT_MIN_SSIM
    update: bool = False
    refit: bool = False
    golden_per_renderer: bool = False
    report: str = "check-report"

    def __post_init__(self):
        from preview.convert.bvh_motion import POSITION_MODES
        from preview.mot.layout import GAMES
        from preview.render.platform import BACKENDS

        for name, choices in (("up", ("y", "z")), ("game", tuple(GAMES)), ("bvh_positions", POSITION_MODES)):
            if getattr(self, name) is not None and getattr(self, name) not in choices:
                raise UsageError(f"{name} {getattr(self, name)!r}: expected one of {', '.join(choices)}")
        if self.options is not None:
            if not isinstance(self.options, RenderOptions):
                raise UsageError(f"options: expected RenderOptions, found {type(self.options).__name__}")
            if self.options.backend not in BACKENDS:
                raise UsageError(f"backend {self.options.backend!r}: expected one of {', '.join(BACKENDS)}")
        if isinstance(self.tolerance, bool) or not isinstance(self.tolerance, numbers.Integral):
            raise UsageError(f"tolerance {self.tolerance!r}: expected a whole number of levels (0-255)")
        for name in ("max_share", "min_ssim", "start", "speed", "end", "scale"):
            value = getattr(self, name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, numbers.Real)):
                raise UsageError(f"{name} {value!r}: expected a number")
        if self.frames is not None:
            times = tuple(self.frames)
            if not times or not all(isinstance(t, numbers.Real) and not isinstance(t, bool) and math.isfinite(t)
                                    for t in times):
                raise UsageError(f"frames {self.frames!r}: expected at least one finite frame number")
            object.__setattr__(self, "frames", tuple(float(t) for t in times))


@dataclass(frozen=True)
class CheckResult:
    """What a check came to.

    ``verdict``: ``"ok"`` or ``"FAIL"`` (:data:`preview.checks.verdict.OK`, ``FAIL``: the statuses
    of a run report; a check that cannot be made raises instead). ``lines``: what the check says,
    one line each, starting with the motion: a failing frame, a finding, a note, then the verdict
    (an update: the one line saying what it wrote). ``summary``: the same in a few words (a
    batch's line: ``5/5 frames within tolerance``). ``golden``: the set checked or written (its
    renderer's folder with ``golden_per_renderer``). ``comparison``: frame by frame (None for an
    update). ``report``: the directory a failing check wrote its report to (None when it passed).
    ``written``: the files written (the set's frames and golden.json; the report's files).
    """

    motion: str
    verdict: str
    lines: tuple[str, ...]
    summary: str
    golden: str
    comparison: Comparison | None = None
    report: str | None = None
    written: tuple[str, ...] = ()
    updated: bool = False

    @property
    def passed(self) -> bool:
        return self.verdict == OK


def check(request: CheckRequest, *, progress: Progress | None = None) -> CheckResult:
    """Check ``request.motion`` against its golden set (or with ``request.update``, write the set).

    A check draws under the view the golden set recorded (camera, light,
    joint sizes, floor), so a changed bone changes only the pixels around
    it; a view the motion would be fitted with now that differs is a
    finding of its own. ``request.refit`` draws under the view fitted now.
    ``progress(frames, total, label)`` wraps the frames as they are drawn (a
    progress bar). Raises :class:`~preview.errors.PreviewError` for what
    cannot be checked.
    """
    if request.skeleton is None and request.model is None:
        if not request.motion.lower().endswith(".bvh"):
            raise UsageError("a check needs a skeleton or a model", file=request.motion)
        request = replace(request, skeleton=request.motion)     # a .bvh is posed on its own hierarchy
    if request.update:
        return _update(request, progress)
    return _check(request, progress)


def _update(request: CheckRequest, progress: Progress | None) -> CheckResult:
    from preview.checks.findings import skeleton_digest
    from preview.checks.glinfo import gl_info, renderer_golden_dir
    from preview.checks.golden import GOLDEN_FILE, save_golden
    from preview.log import warn
    from preview.view.plan import view_record

    motion = read_motion(request)
    skeleton, model = load_drawn(request)
    options = request.options or RenderOptions(azimuth=default_azimuth(bool(request.model)))
    times = selected_times(motion, request, options.frame_rate)
    golden = renderer_golden_dir(request.golden, options.backend) if request.golden_per_renderer else request.golden
    drawn = check_frames(request, motion, skeleton, model, times, options, progress=progress)
    view = skeleton_view(request)
    extra = {**model_settings(request), "view": view_record(drawn.view), "bones": drawn.names,
             "skeleton_sha256": skeleton_digest(drawn.skeleton)}
    details = None
    if drawn.joints.shape[0] * drawn.joints.shape[1] <= MAX_RECORDED_JOINTS:
        details = [{"joints": np.round(joints, 6).tolist()} for joints in drawn.joints]
    else:
        warn(f"{request.motion}: {drawn.joints.shape[0]} frames of {drawn.joints.shape[1]} bones are more joints "
             f"than golden.json keeps ({MAX_RECORDED_JOINTS}); a check of this set cannot name the bones "
             f"that moved (fewer --frames can)")
    pictures = save_golden(golden, drawn.frames, times, options, motion=request.motion,
                           skeleton=request.skeleton or "", view=view, renderer=gl_info(options.backend),
                           extra=extra, frame_details=details)
    said = f"updated golden set {golden}: {len(drawn.frames)} frames"
    return CheckResult(request.motion, OK, (said,), said, golden, updated=True,
                       written=(*pictures, os.path.join(golden, GOLDEN_FILE)))


def _check(request: CheckRequest, progress: Progress | None) -> CheckResult:
    from preview.checks.accept import check_details
    from preview.checks.compare import compare_sequences, write_failure_pictures, write_report
    from preview.checks.findings import moved_bones, moved_words, view_changes
    from preview.checks.glinfo import gl_info, renderer_golden_dir, renderer_note
    from preview.checks.golden import check_frames_present, iter_frames, load_meta, options_from_settings
    from preview.checks.report import clear_motion_report
    from preview.view.plan import view_record

    clear_motion_report(request.report)    # nothing of an earlier run may pass for this one's
    motion = read_motion(request)
    golden = renderer_golden_dir(request.golden) if request.golden_per_renderer else request.golden
    meta = load_meta(golden)
    bones = recorded_bones(request, meta, golden)
    if request.options is not None:
        stale = settings_differ(request, meta, motion, bones)
        if stale:
            raise StaleGoldenError(f"the golden set {golden} was made with other settings ({', '.join(stale)})",
                                   settings=stale, file=request.motion)
    # up / scale change the picture: like the render settings, they come from the golden set.
    view = meta.get("skeleton_view") if isinstance(meta.get("skeleton_view"), dict) else {}
    drawing = replace(request, up=view.get("up"), scale=view.get("scale"), bones=bones)
    skeleton, model = load_drawn(drawing)
    options = options_from_settings(meta["render"])
    times = [entry["time"] for entry in meta["frames"]]
    check_frames_present(golden, meta)        # a broken set is an error before any rendering
    labels = [f"{t:g}" for t in times]

    def failed(result, expected, actual):          # its pictures now, while they are at hand
        write_failure_pictures(result, expected, actual, request.report, labels[result.index], request.tolerance)

    recorded = meta.get("view")
    # One golden and one rendered frame at a time: memory flat however long the set is.
    drawn = check_frames(drawing, motion, skeleton, model, times, options, pin=None if request.refit else recorded,
                         keep=False, progress=progress)
    try:
        comparison = compare_sequences(iter_frames(golden, meta), drawn.frames, on_failure=failed,
                                       tolerance=request.tolerance, max_share=request.max_share,
                                       min_ssim=request.min_ssim)
    finally:
        drawn.frames.close()       # a comparison that stopped early (a size mismatch) lets GL go now
    notes = []
    if recorded is None:
        notes.append("the golden set records no view (an older set): the camera was fitted again, so a change of "
                     "the figure's extent moves the whole picture; refresh the set with --update")
    elif request.refit:
        notes.append("drawn under the view fitted now (--refit), not the one the golden set recorded")
    else:
        comparison.findings = view_changes(recorded, view_record(drawn.fitted), options.size[1])
    note = skeleton_note(meta, drawn.skeleton, request.skeleton or request.model)
    if note:
        notes.append(note)
    golden_joints = [entry.get("joints") for entry in meta["frames"]]
    if meta.get("bones") and None not in golden_joints:
        comparison.moved = moved_bones(np.array(golden_joints, dtype=np.float64), meta["bones"], drawn.joints,
                                       drawn.names, drawn.parents, drawn.view.poses, yfov=drawn.view.yfov,
                                       size=options.size)
        comparison.moved_text = moved_words(comparison.moved)
    comparison.passed = comparison.passed and not comparison.findings
    renderer = gl_info(options.backend)
    note = renderer_note(meta.get("renderer"), renderer)
    if note:
        notes.append(note)
    written: tuple[str, ...] = ()
    if not comparison.passed:
        # The failing frames' joints, for accepting them later (preview.checks.accept) with their pictures.
        joints = {str(f.index): np.round(drawn.joints[f.index], 6).tolist() for f in comparison.failed}
        write_report(comparison, None, None, request.report, labels,
                     extra={**check_details(request.motion, request.skeleton, golden, meta), "renderer": renderer,
                            "golden_renderer": meta.get("renderer"), "notes": notes, "bones": drawn.names,
                            "actual_joints": joints})
        written = (*(path for f in comparison.failed for path in f.files.values()),
                   *(os.path.join(request.report, name) for name in ("summary.json", "summary.txt")))
    lines, summary = _verdict(request, comparison, labels, notes)
    return CheckResult(request.motion, OK if comparison.passed else FAIL, lines, summary, golden, comparison,
                       report=None if comparison.passed else request.report, written=written)


def _verdict(request: CheckRequest, comparison: Comparison, labels: list[str],
             notes: list[str]) -> tuple[tuple[str, ...], str]:
    """A check's lines (each naming the motion) and its summary in a few words."""
    from preview.checks.compare import verdict_lines

    verdicts = verdict_lines(comparison, labels)
    lines = [f"{request.motion}: {line}" for line in verdicts]
    summary = verdicts[-1].split(": ", 1)[1]
    if comparison.moved_text and not comparison.passed:
        summary = f"{comparison.moved_text}; {summary}"
    for finding in comparison.findings:
        summary += f"; {finding}"
    for note in notes:
        lines.insert(-1, f"{request.motion}: note: {note}")
        summary += f"; note: {note}"
    if comparison.problem:
        summary = f"{comparison.problem}; {summary}"
    if not comparison.passed:
        lines.append(f"{request.motion}: report in {request.report}")
        summary += f"; report in {request.report}"
    return tuple(lines), summary


def skeleton_view(request: CheckRequest) -> dict:
    """What golden.json records of ``up`` and ``scale`` (they change the picture): those given."""
    return {k: getattr(request, k) for k in ("up", "scale") if getattr(request, k) is not None}


def skeleton_note(meta: dict, skeleton, given: str | None) -> str | None:
    """A note when the skeleton drawn now is not, by content, the one the golden set was made with."""
    from preview.checks.findings import skeleton_digest

    made = meta.get("skeleton_sha256")
    if not isinstance(made, str) or made == skeleton_digest(skeleton):
        return None
    was = meta.get("skeleton") or "its skeleton"
    return (f"the skeleton differs from the one the golden set was made with ({was}, sha256 {made[:12]}…; "
            f"now {os.path.basename(given or '')}, sha256 {skeleton_digest(skeleton)[:12]}…)")


def model_settings(request: CheckRequest) -> dict:
    """What golden.json records of the model: ``{"model": {"file", "entry", "bones"}}``, or nothing without one."""
    if not request.model:
        return {}
    return {"model": {"file": os.path.basename(request.model), "entry": request.entry,
                      "bones": bool(request.bones)}}


def recorded_bones(request: CheckRequest, meta: dict, golden: str) -> bool:
    """A check draws what its golden set was made from: the model's mesh or the stick figure, and the
    stick figure over the mesh (``bones``, returned) as then. UsageError when the request draws
    something else."""
    where = os.path.join(golden, "golden.json")
    recorded = meta.get("model")
    if recorded is None:
        if request.model:
            raise UsageError(f"{where} was made from the stick figure, without --model; leave --model out or "
                             f"give --update")
        return request.bones
    if not isinstance(recorded, dict) or not isinstance(recorded.get("bones", False), bool):
        raise GoldenError('expected {"file": name, "entry": number or null, "bones": true or false}', file=where,
                          where="$.model")
    if not request.model:
        raise UsageError(f"{where} was made from the model {recorded.get('file')}; give it with --model FILE")
    if recorded.get("entry") != request.entry:
        made = "without --entry" if recorded.get("entry") is None else f"with --entry {recorded.get('entry')}"
        raise UsageError(f"{where} was made {made}; give the same to check it")
    return recorded.get("bones", False)


def settings_differ(request: CheckRequest, meta: dict, motion, bones: bool) -> list[str]:
    """What the request asks for that its golden set was not made with: the names of the RenderOptions
    fields, ``frames`` (the motion frames), ``up``, ``scale``, ``bones``; empty when they agree."""
    from preview.checks.golden import options_from_settings

    made = options_from_settings(meta["render"])
    differ = [f.name for f in fields(RenderOptions) if getattr(request.options, f.name) != getattr(made, f.name)]
    wanted = selected_times(motion, request, request.options.frame_rate)
    if [float(t) for t in wanted] != [float(e["time"]) for e in meta["frames"]]:
        differ.append("frames")
    view = meta.get("skeleton_view") if isinstance(meta.get("skeleton_view"), dict) else {}
    differ += [k for k in ("up", "scale") if getattr(request, k) != view.get(k)]
    if request.bones != bones:
        differ.append("bones")
    return differ
