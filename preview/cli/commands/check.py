"""``check``: argv ──check_request──▶ CheckRequest ──preview.checks.check.check──▶ lines and an exit status."""

from __future__ import annotations

import time

from preview.batch.jobs import Job, JobResult
from preview.checks.check import CheckRequest, check
from preview.checks.verdict import FAIL, OK
from preview.cli.common import (
    EXIT_MISMATCH,
    EXIT_OK,
    archive_model_default,
    bvh_skeleton_default,
    parse_frames,
    printing_warnings,
    progress,
    render_options,
    report_place,
)
from preview.cli.parser import refuse_picture_options
from preview.errors import UsageError


def check_request(args, motion: str, golden: str, report: str) -> CheckRequest:
    """The command line's check of ``motion`` against the set ``golden`` (its report in ``report``) as
    the library's request. Without --update, a picture option given is refused: a check draws what
    its golden set recorded."""
    if not args.update:
        refuse_picture_options(args)
    return CheckRequest(
        motion, golden, skeleton=args.skeleton, model=args.model, bones=args.bones, entry=args.entry,
        index_map=args.index_map, skin=args.skin, root=args.root, up=args.up, scale=args.scale,
        any_magic=args.any_magic, strict=args.strict, game=args.game, bvh_positions=args.bvh_positions,
        options=render_options(args) if args.update else None,
        frames=tuple(parse_frames(args.frames)) if args.update and args.frames else None,
        start=args.start, end=args.end, speed=args.speed, tolerance=args.tolerance, max_share=args.max_share,
        min_ssim=args.min_ssim, update=args.update, refit=args.refit, golden_per_renderer=args.golden_per_renderer,
        report=report)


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

        return run_batch(args, check_job, lambda job: check_request(args, job.motion, job.golden, job.report))
    motion = args.motions[0]
    start = time.perf_counter()
    request = check_request(args, motion, args.golden, args.report)
    result = check(request, progress=lambda frames, total, label: progress(frames, total, args.quiet, label))
    for line in result.lines:
        print(line)
    if not args.update:
        from preview.checks.report import write_single_report

        write_single_report(motion, result.passed, result.summary, **{**report_place(args), "golden": result.golden},
                            seconds=time.perf_counter() - start)
    return EXIT_OK if result.passed else EXIT_MISMATCH


def check_job(job: Job) -> JobResult:
    """A batch's ``check`` (or ``check --update``) of one motion (preview.cli.batch): ``job.task``, its
    CheckRequest; its warnings name the motion."""
    with printing_warnings(job.motion):
        result = check(job.task)
    return JobResult(job.motion, OK if result.passed else FAIL, result.summary, golden=result.golden)
