"""Several motions in one command, as the command line runs them (preview.batch.jobs holds the jobs).

    motions ──job_arguments──▶ one job each ──run_job (here, or --jobs N workers)──▶ one summary line each
            ──(every job done)──▶ all outputs put in place at once

All or nothing: each job's output (a render, a golden set with --update) is
staged beside its place (:func:`preview.files.atomic.staging`), and once every job
is done all of them go in place in one commit: a signal then is held until
they are, and the batch succeeds. A batch stopped before that replaces no
output, and every staged one goes, those the workers had handed back too.

Exit status: 2 if any job had an error, else 1 if any check failed, else 0.
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import replace

from preview.batch.jobs import Job, JobResult, job_arguments, run_job, run_staged_job
from preview.checks.verdict import ERROR, FAIL, OK
from preview.cli.common import EXIT_MISMATCH, EXIT_OK, EXIT_USAGE, PROG, load_drawn, render_options, report_place
from preview.cli.parser import refuse_picture_options
from preview.errors import UsageError


def batch_jobs(args: argparse.Namespace, work, task=None) -> list[Job]:
    """:func:`preview.batch.jobs.job_arguments`, each job told what to do: ``work``, a module-level function
    of the job returning its :class:`JobResult` (a worker process finds it by name), from ``task(job)``
    (a check's CheckRequest); a render's task is a copy of ``args`` for its motion and output."""
    if args.command == "render":
        from preview.output.registry import output_kind

        kind = "sheet" if args.sheet is not None else output_kind("batch", args.format or "gif")
        jobs = job_arguments(args.motions, output=args.output, kind=kind)
        if task is None:
            def task(job):
                return argparse.Namespace(**{**vars(args), "motion": job.motion, "output": job.output,
                                             "quiet": True, "format": None if kind == "sheet" else kind})
    else:
        jobs = job_arguments(args.motions, golden=args.golden, report=args.report)
    return [replace(job, work=work, task=task(job)) for job in jobs]


def run_batch(args: argparse.Namespace, work, task=None) -> int:
    """Run ``render`` or ``check`` (``args.command``) for every motion of ``args.motions``, each by ``work``
    from ``task(job)`` (see :func:`batch_jobs`).

    Checks what all jobs share first (the skeleton, the picture options, the
    output directory), so that a mistake there is one error, not one per
    motion. Prints one summary line per motion as its job is done, puts every
    output in place once all are (see the module's note), and returns the exit status.
    """
    if args.jobs < 1:
        raise UsageError(f"--jobs {args.jobs}: expected at least 1")
    if args.command == "check" and not args.update:
        refuse_picture_options(args)
    render_options(args)                                       # a bad --size fails once, here
    load_drawn(args)                                           # so does a bad skeleton or model
    made = args.command == "render" and not os.path.isdir(args.output)
    jobs = batch_jobs(args, work, task)
    if getattr(args, "shard", None):
        from preview.batch.shard import shard_jobs

        jobs = shard_jobs(jobs, args.shard)
    try:
        return _run_jobs(args, jobs)
    finally:
        if made:
            _remove_if_empty(args.output)


def _remove_if_empty(directory: str) -> None:
    """A batch's output directory that it made and left empty (every job failed or it was stopped) goes."""
    try:
        os.rmdir(directory)
    except OSError:
        pass   # not empty, or already gone


def _run_jobs(args: argparse.Namespace, jobs: list[Job]) -> int:
    """Every job, then every output it staged put in place in one commit, then the total line;
    returns the exit status."""
    import dataclasses
    import secrets

    from preview.files.atomic import Staged

    # The outputs (renders, golden sets) are staged by each job and put in place together once the
    # last is done: a batch stopped before then replaces none of them (see the module's note).
    staging = args.command == "render" or args.update
    tag = f"b{secrets.token_hex(4)}"
    jobs = [dataclasses.replace(job, staging=staging, temporaries=tag) for job in jobs]
    staged = Staged()
    try:
        results = _results(args, jobs, staged)
        if staged:
            staged.commit(args.output if args.command == "render" else args.golden)
        else:
            from preview import interrupt

            interrupt.resume()     # nothing to put in place: a signal that came meanwhile stops the batch
    except BaseException:
        staged.abort()
        raise
    finally:
        _remove_leftovers(jobs, tag, per_renderer=bool(getattr(args, "golden_per_renderer", False)))
    if args.command == "check" and not args.update:
        from preview.checks.report import write_batch_report

        write_batch_report(jobs, results, **report_place(args))
    counts = {status: sum(r.status == status for r in results) for status in (OK, FAIL, ERROR)}
    if not getattr(args, "quiet", False):
        errors = f"{counts[ERROR]} error" + ("" if counts[ERROR] == 1 else "s")
        print(f"{PROG}: {len(results)} motions: {counts[OK]} ok, {counts[FAIL]} failed, {errors}",
              file=sys.stderr)
    if counts[ERROR]:
        return EXIT_USAGE
    return EXIT_MISMATCH if counts[FAIL] else EXIT_OK


def _results(args: argparse.Namespace, jobs: list[Job], staged) -> list[JobResult]:
    """Every job's result, in order, its line printed as soon as it and those before it are in;
    what the jobs stage goes into ``staged`` (a :class:`preview.files.atomic.Staged`), interrupted or not."""
    results: list[JobResult] = []
    if args.jobs == 1 or not jobs:
        for job in jobs:
            results.append(run_staged_job(job, staged) if job.staging else run_job(job))
            print(results[-1].line(), flush=True)
        return results
    from preview.batch.workers import Pool

    done: dict[int, JobResult] = {}
    pool = Pool(min(args.jobs, len(jobs)), args.backend, preload=(jobs[0].work.__module__,))
    try:
        with pool:
            for index, result in pool.run(jobs):
                done[index] = result or JobResult(jobs[index].motion, ERROR, "internal error: its worker process died")
                while len(results) in done:        # one line per motion, in the order given
                    results.append(done[len(results)])
                    print(results[-1].line(), flush=True)
    finally:
        for result in pool.handed_back.values():   # every worker stopped: what they handed back is ours
            staged.take(result.staged)
    return results


def _remove_leftovers(jobs: list[Job], tag: str, *, per_renderer: bool = False) -> None:
    """What jobs tagged ``tag`` left beside their outputs and did not stage (a worker killed while
    writing, or between staging its outputs and handing them back); ``per_renderer``: a check's golden
    sets are folders per renderer (``--golden-per-renderer``)."""
    from preview.files.atomic import remove_tagged

    directories = set()
    for job in jobs:
        target = (job.output if job.output is not None else job.golden).rstrip(os.sep)
        for place in (os.path.abspath(target), os.path.realpath(target)):
            directories.add(os.path.dirname(place))
            if job.output is None and per_renderer:
                directories.add(place)            # the renderer's folder is a set inside it
    for directory in directories:
        remove_tagged(directory, tag)
