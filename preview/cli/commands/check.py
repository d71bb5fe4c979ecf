"""``check``: Motion + skeleton ──pipeline──▶ frames ──compare──▶ verdict (or --update ──golden──▶ set)."""

from __future__ import annotations

import argparse
import os

from ...batch import FAIL, OK, JobResult
from ...errors import UsageError
from ..common import (
    EXIT_MISMATCH,
    EXIT_OK,
    archive_model_default,
    bvh_skeleton_default,
    load_drawn,
    load_motion,
    parse_frames,
    printing_warnings,
    render_options,
    report_place,
    selected_times,
    warn,
)
from ..parser import refuse_picture_options


def check_file(args) -> tuple[bool, list[str], str]:
    """Check (or with --update, write) the golden set ``args.golden`` of ``args.motion``.

    Returns ``(passed, lines, summary)``: the verdict lines a check prints
    (or the one line saying what --update wrote), and the same in a few
    words for a batch's summary line (``5/5 frames within tolerance``).
    """
    from ...accept import check_details
    from ...compare import compare_sequences, verdict_lines, write_failure_pictures, write_report
    from ...glinfo import gl_info, renderer_golden_dir, renderer_note
    from ...golden import check_frames_present, iter_frames, load_meta, options_from_settings, save_golden
    from ...report import clear_motion_report

    if not args.update:
        clear_motion_report(args.report)   # nothing of an earlier run may pass for this one's
    motion = load_motion(args.motion, args)
    if args.update:
        skeleton, model = load_drawn(args)
        options = render_options(args)
        times = parse_frames(args.frames) if args.frames else selected_times(motion, args)
        if args.golden_per_renderer:
            args.golden = renderer_golden_dir(args.golden, options.backend)
        frames = check_frames(args, motion, skeleton, model, times, options)
        view = {k: getattr(args, k) for k in ("up", "scale") if getattr(args, k) is not None}
        save_golden(args.golden, frames, times, options, motion=args.motion, skeleton=args.skeleton or "", view=view,
                    renderer=gl_info(options.backend), extra=model_settings(args))
        said = f"updated golden set {args.golden}: {len(frames)} frames"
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

    # One golden and one rendered frame at a time: memory flat however long the set is.
    actual = check_frames(args, motion, skeleton, model, times, options, keep=False)
    try:
        comparison = compare_sequences(iter_frames(args.golden, meta), actual, on_failure=failed,
                                       tolerance=args.tolerance, max_share=args.max_share, min_ssim=args.min_ssim)
    finally:
        actual.close()             # a comparison that stopped early (a size mismatch) lets GL go now
    renderer = gl_info(options.backend)
    note = renderer_note(meta.get("renderer"), renderer)
    if not comparison.passed:
        write_report(comparison, None, None, args.report, labels,
                     extra={**check_details(args.motion, args.skeleton, args.golden, meta), "renderer": renderer,
                            "golden_renderer": meta.get("renderer"), "notes": [note] if note else []})
    verdicts = verdict_lines(comparison, labels)
    lines = [f"{args.motion}: {line}" for line in verdicts]
    summary = verdicts[-1].split(": ", 1)[1]
    if note:
        lines.insert(-1, f"{args.motion}: note: {note}")
        summary += f"; note: {note}"
    if comparison.problem:
        summary = f"{comparison.problem}; {summary}"
    if not comparison.passed:
        lines.append(f"{args.motion}: report in {args.report}")
        summary += f"; report in {args.report}"
    return comparison.passed, lines, summary


def check_frames(args, motion, skeleton, model, times, options, keep: bool = True):
    """The pictures a check compares: the stick figure, or with --model the skinned mesh; a list, or
    with ``keep=False`` an iterable that renders each frame as it is asked for."""
    from ...pipeline import render_model_motion, render_motion

    if model is None:
        frames = render_motion(motion, skeleton, times, options, warn=warn, source=args.motion)
    else:
        frames = render_model_motion(motion, model, times, options, skeleton=skeleton, bones=args.bones, warn=warn,
                                     source=args.motion, model_source=args.model)
    return list(frames) if keep else frames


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
    from ...golden import GoldenError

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
    from ...write import check_output_path

    if args.update and args.accept_failing:
        raise UsageError("--update rewrites whole golden sets and --accept-failing only failing frames; give one")
    junit = getattr(args, "junit", None)
    if junit:
        if args.update or args.accept_failing:
            raise UsageError("--junit records a check's verdict; --update and --accept-failing check nothing")
        check_output_path(junit, "junit", inputs=list(args.motions) + [args.skeleton, args.index_map])


def cmd_check(args) -> int:
    bvh_skeleton_default(args)
    hint = archive_model_default(args)
    if not args.skeleton and not args.model:
        raise UsageError("check needs --skeleton FILE or --model FILE" + hint)
    check_report_options(args)
    from ...batch import expand_archives

    args.motions, from_archive = expand_archives(args.motions)
    if args.accept_failing:
        from .accept import accept_command

        return accept_command(args)
    if len(args.motions) > 1 or from_archive or args.shard:
        from ..batch import run_batch

        return run_batch(args, check_job)
    args.motion = args.motions[0]
    passed, lines, summary = check_file(args)
    for line in lines:
        print(line)
    if not args.update:
        from ...report import write_single_report

        write_single_report(args.motion, passed, summary, **report_place(args))
    return EXIT_OK if passed else EXIT_MISMATCH


def check_job(args) -> JobResult:
    """A batch's ``check`` (or ``check --update``) of one motion (preview.cli.batch); its warnings name
    the motion."""
    with printing_warnings(args.motion):
        passed, _, summary = check_file(args)
    return JobResult(args.motion, OK if passed else FAIL, summary)
