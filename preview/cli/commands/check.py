"""``check``: Motion + skeleton ──pipeline──▶ frames ──compare──▶ verdict (or --update ──golden──▶ set)."""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import dataclass

import numpy as np

from preview.batch.jobs import Job, JobResult
from preview.checks.verdict import FAIL, OK
from preview.cli.common import (
    EXIT_MISMATCH,
    EXIT_OK,
    archive_model_default,
    bvh_skeleton_default,
    load_drawn,
    load_motion,
    parse_frames,
    printing_warnings,
    progress,
    render_options,
    report_place,
    selected_times,
    warn,
)
from preview.cli.parser import refuse_picture_options
from preview.errors import UsageError


def check_file(args) -> tuple[bool, list[str], str]:
    """Check (or with --update, write) the golden set ``args.golden`` of ``args.motion``.

    Returns ``(passed, lines, summary)``: the verdict lines a check prints
    (or the one line saying what --update wrote), and the same in a few
    words for a batch's summary line (``5/5 frames within tolerance``).

    A check draws under the view the golden set recorded (camera, light,
    joint sizes, floor), so a changed bone changes only the pixels around
    it; a view the motion would be fitted with now that differs is a
    finding of its own. ``--refit`` draws under the view fitted now.
    """
    from preview.checks.accept import check_details
    from preview.checks.compare import compare_sequences, verdict_lines, write_failure_pictures, write_report
    from preview.checks.findings import moved_bones, moved_words, skeleton_digest, view_changes
    from preview.checks.glinfo import gl_info, renderer_golden_dir, renderer_note
    from preview.checks.golden import check_frames_present, iter_frames, load_meta, options_from_settings, save_golden
    from preview.checks.report import clear_motion_report
    from preview.view.plan import view_record

    if not args.update:
        clear_motion_report(args.report)   # nothing of an earlier run may pass for this one's
    motion = load_motion(args.motion, args)
    if args.update:
        skeleton, model = load_drawn(args)
        options = render_options(args)
        times = frames_in_motion(parse_frames(args.frames), motion) if args.frames else selected_times(motion, args)
        if args.golden_per_renderer:
            args.golden = renderer_golden_dir(args.golden, options.backend)
        drawn = check_frames(args, motion, skeleton, model, times, options)
        view = {k: getattr(args, k) for k in ("up", "scale") if getattr(args, k) is not None}
        extra = {**model_settings(args), "view": view_record(drawn.view), "bones": drawn.names,
                 "skeleton_sha256": skeleton_digest(drawn.skeleton)}
        details = None
        if drawn.joints.shape[0] * drawn.joints.shape[1] <= MAX_RECORDED_JOINTS:
            details = [{"joints": np.round(joints, 6).tolist()} for joints in drawn.joints]
        else:
            warn(f"{args.motion}: {drawn.joints.shape[0]} frames of {drawn.joints.shape[1]} bones are more joints "
                 f"than golden.json keeps ({MAX_RECORDED_JOINTS}); a check of this set cannot name the bones "
                 f"that moved (fewer --frames can)")
        save_golden(args.golden, drawn.frames, times, options, motion=args.motion, skeleton=args.skeleton or "",
                    view=view, renderer=gl_info(options.backend), extra=extra, frame_details=details)
        said = f"updated golden set {args.golden}: {len(drawn.frames)} frames"
        return True, [said], said
    refuse_picture_options(args)
    if args.golden_per_renderer:
        args.golden = renderer_golden_dir(args.golden)
    meta = load_meta(args.golden)
    apply_model_settings(args, meta)
    # --up / --scale change the picture: like the render settings, they come from the golden set.
    view = meta.get("skeleton_view") if isinstance(meta.get("skeleton_view"), dict) else {}
    skeleton, model = load_drawn(argparse.Namespace(**{**vars(args), "up": view.get("up"), "scale": view.get("scale")}))
    options = options_from_settings(meta["render"])
    times = [entry["time"] for entry in meta["frames"]]
    check_frames_present(args.golden, meta)        # a broken set is an error before any rendering
    labels = [f"{t:g}" for t in times]

    def failed(result, expected, actual):          # its pictures now, while they are at hand
        write_failure_pictures(result, expected, actual, args.report, labels[result.index], args.tolerance)

    recorded = meta.get("view")
    # One golden and one rendered frame at a time: memory flat however long the set is.
    drawn = check_frames(args, motion, skeleton, model, times, options, pin=None if args.refit else recorded,
                         keep=False)
    try:
        comparison = compare_sequences(iter_frames(args.golden, meta), drawn.frames, on_failure=failed,
                                       tolerance=args.tolerance, max_share=args.max_share, min_ssim=args.min_ssim)
    finally:
        drawn.frames.close()       # a comparison that stopped early (a size mismatch) lets GL go now
    notes = []
    if recorded is None:
        notes.append("the golden set records no view (an older set): the camera was fitted again, so a change of "
                     "the figure's extent moves the whole picture; refresh the set with --update")
    elif args.refit:
        notes.append("drawn under the view fitted now (--refit), not the one the golden set recorded")
    else:
        comparison.findings = view_changes(recorded, view_record(drawn.fitted), options.size[1])
    note = skeleton_note(meta, drawn.skeleton, args.skeleton or args.model)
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
    if not comparison.passed:
        # The failing frames' joints, for --accept-failing to record with their pictures.
        joints = {str(f.index): np.round(drawn.joints[f.index], 6).tolist() for f in comparison.failed}
        write_report(comparison, None, None, args.report, labels,
                     extra={**check_details(args.motion, args.skeleton, args.golden, meta), "renderer": renderer,
                            "golden_renderer": meta.get("renderer"), "notes": notes, "bones": drawn.names,
                            "actual_joints": joints})
    verdicts = verdict_lines(comparison, labels)
    lines = [f"{args.motion}: {line}" for line in verdicts]
    summary = verdicts[-1].split(": ", 1)[1]
    if comparison.moved_text and not comparison.passed:
        summary = f"{comparison.moved_text}; {summary}"
    for finding in comparison.findings:
        summary += f"; {finding}"
    for note in notes:
        lines.insert(-1, f"{args.motion}: note: {note}")
        summary += f"; note: {note}"
    if comparison.problem:
        summary = f"{comparison.problem}; {summary}"
    if not comparison.passed:
        lines.append(f"{args.motion}: report in {args.report}")
        summary += f"; report in {args.report}"
    return comparison.passed, lines, summary


#: Joint positions (frames × bones) golden.json keeps for naming the bones that moved: about 8 MB of it,
#: half of what a golden.json may be (preview.checks.golden.MAX_META_BYTES).
MAX_RECORDED_JOINTS = 100_000


def skeleton_note(meta: dict, skeleton, given: str | None) -> str | None:
    """A note when the skeleton drawn now is not, by content, the one the golden set was made with."""
    from preview.checks.findings import skeleton_digest

    made = meta.get("skeleton_sha256")
    if not isinstance(made, str) or made == skeleton_digest(skeleton):
        return None
    was = meta.get("skeleton") or "its skeleton"
    return (f"the skeleton differs from the one the golden set was made with ({was}, sha256 {made[:12]}…; "
            f"now {os.path.basename(given or '')}, sha256 {skeleton_digest(skeleton)[:12]}…)")


def frames_in_motion(times: list[float], motion) -> list[float]:
    """``--frames`` checked against the motion: every one within its frames 0..N-1, or UsageError.
    A single pose (one frame) is held: every frame shows it."""
    if motion.frame_count <= 1:
        return times
    last = motion.frame_count - 1
    outside = [t for t in times if not 0 <= t <= last]
    if outside:
        listed = ", ".join(f"{t:g}" for t in outside)
        raise UsageError(f"--frames {listed}: outside the motion, whose frames are 0..{last}")
    return times


@dataclass
class Drawn:
    """What a check drew: the pictures, the view they were drawn under and the one fitted to the
    motion now (the same unless pinned), and the drawn bones' joints at each frame."""

    frames: list[np.ndarray]     # or a generator of them (check_frames keep=False)
    view: object                 # preview.view.plan.View drawn under
    fitted: object               # the View fitted to the motion now
    skeleton: object             # the Skeleton that was posed
    names: list[str]             # (D,) the drawn bones
    parents: np.ndarray          # (D,) their parents among them, -1 for roots
    joints: np.ndarray           # (F, D, 3) world metres


def check_frames(args, motion, skeleton, model, times, options, *, pin: dict | None = None,
                 keep: bool = True) -> Drawn:
    """The pictures a check compares (the stick figure, or with --model the skinned mesh), drawn
    under the recorded view ``pin`` when given; with a progress bar on a terminal unless -q. The
    frames are a list, or with ``keep=False`` a generator that renders each as it is asked for
    (close it to let the GL context go)."""
    from preview.posing.posed import PosedMotion, pose_motion
    from preview.render.motion import drawn_figure, figure_renderer, model_renderer

    # The drawn bones' joints first: nothing below may fail once a renderer holds a GL context.
    posed = skeleton if skeleton is not None else model.skeleton
    figure = drawn_figure(pose_motion(motion, posed, times, warn=None, source=args.motion), posed)
    names = [posed.names[k] for k in np.flatnonzero(posed.drawn)]
    quiet = getattr(args, "quiet", False)
    # A notice that the camera follows is for a view that is fitted; a recorded one is not.
    info = (lambda message: None) if pin is not None else None
    if model is None:
        renderer = figure_renderer(PosedMotion(motion, skeleton, times), skeleton, options, warn=warn,
                                   source=args.motion, pin=pin, info=info)
    else:
        renderer = model_renderer(motion, model, times, options, skeleton=skeleton, bones=args.bones, warn=warn,
                                  source=args.motion, model_source=args.model, pin=pin, info=info)
    frames = _frames(renderer, len(times), quiet, args.motion)
    if keep:
        frames = list(frames)
    return Drawn(frames, renderer.view, renderer.fitted_view, posed, names, np.asarray(figure.parents),
                 np.asarray(figure.positions))


def _frames(renderer, count: int, quiet: bool, name: str):
    """The renderer's frames as they are asked for; closing the generator (or reaching its end)
    closes the renderer, and with it the GL context."""
    with renderer:
        yield from progress(renderer.frames(), count, quiet, name)


def model_settings(args) -> dict:
    """What golden.json records of --model: ``{"model": {"file", "entry", "bones"}}``, or nothing without it."""
    if not args.model:
        return {}
    return {"model": {"file": os.path.basename(args.model), "entry": getattr(args, "entry", None),
                      "bones": bool(args.bones)}}


def apply_model_settings(args, meta: dict) -> None:
    """A check draws what its golden set was made from: the model's mesh or the stick figure, --bones as then."""
    where = os.path.join(args.golden, "golden.json")
    recorded = meta.get("model")
    if recorded is None:
        if args.model:
            raise UsageError(f"{where} was made from the stick figure, without --model; leave --model out or "
                             f"give --update")
        return
    from preview.checks.golden import GoldenError

    if not isinstance(recorded, dict) or not isinstance(recorded.get("bones", False), bool):
        raise GoldenError('expected {"file": name, "entry": number or null, "bones": true or false}', file=where,
                          where="$.model")
    if not args.model:
        raise UsageError(f"{where} was made from the model {recorded.get('file')}; give it with --model FILE")
    if recorded.get("entry") != getattr(args, "entry", None):
        made = "without --entry" if recorded.get("entry") is None else f"with --entry {recorded.get('entry')}"
        raise UsageError(f"{where} was made {made}; give the same to check it")
    args.bones = recorded.get("bones", False)


def check_report_options(args) -> None:
    """Refuse, before anything is rendered, report options that do not go together or cannot be written."""
    from preview.cli.common import check_file_beside

    if args.update and args.accept_failing:
        raise UsageError("--update rewrites whole golden sets and --accept-failing only failing frames; give one")
    junit = getattr(args, "junit", None)
    if junit:
        if args.update or args.accept_failing:
            raise UsageError("--junit records a check's verdict; --update and --accept-failing check nothing")
        check_file_beside(junit, args.report, "junit", inputs=list(args.motions) + [args.skeleton, args.index_map])


def cmd_check(args) -> int:
    bvh_skeleton_default(args)
    hint = archive_model_default(args)
    if not args.skeleton and not args.model:
        raise UsageError("check needs --skeleton FILE or --model FILE" + hint)
    check_report_options(args)
    from preview.batch.jobs import expand_archives

    args.motions, from_archive = expand_archives(args.motions)
    if args.accept_failing:
        from preview.cli.commands.accept import accept_command

        return accept_command(args)
    if len(args.motions) > 1 or from_archive or args.shard:
        from preview.cli.batch import run_batch

        return run_batch(args, check_job)
    args.motion = args.motions[0]
    start = time.perf_counter()
    passed, lines, summary = check_file(args)
    for line in lines:
        print(line)
    if not args.update:
        from preview.checks.report import write_single_report

        write_single_report(args.motion, passed, summary, **report_place(args), seconds=time.perf_counter() - start)
    return EXIT_OK if passed else EXIT_MISMATCH


def check_job(job: Job) -> JobResult:
    """A batch's ``check`` (or ``check --update``) of one motion (preview.cli.batch): ``job.task``, the
    command's arguments for that motion, its golden set and report; its warnings name the motion."""
    args = job.task
    with printing_warnings(job.motion):
        passed, _, summary = check_file(args)
    return JobResult(job.motion, OK if passed else FAIL, summary, golden=args.golden)
