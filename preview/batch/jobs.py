"""Several motions in one command: ``render a.mot b.mot -o out/`` and ``check a.mot b.mot --golden DIR``.

    motions ──job_arguments──▶ one Job each ──run_job (in this process, or --jobs N worker processes)──▶ JobResult

The jobs and their results live here; the command line's runner
(:mod:`preview.cli.batch`) gives each job its ``work`` and ``task`` and prints the lines.

Each motion is a job of its own: a broken file, a failed check or even a bug
in one job is reported on that job's line and the others carry on. Worker
processes (:mod:`preview.batch.workers`) are never forked from the parent, whose
GL state (OSMesa/EGL contexts are not fork-safe) a child would inherit, but
from a clean forkserver.

Summary lines go to stdout, one per motion and in the order given::

    a.mot: ok (wrote out/a.gif: 25 frames, 480×480, 0.83 s, loops)
    b.mot: FAIL (3/5 frames within tolerance; report in check-report/b)
    c.mot: error: byte 24: quantized key data truncated: …

The command exits 2 if any job had an error, else 1 if any check failed, else 0.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from preview.checks.verdict import ERROR
from preview.errors import PreviewError, UsageError


@dataclass
class JobResult:
    """What one motion's job came to: ``status`` ok / FAIL / error and the text after it."""

    motion: str
    status: str
    text: str
    seconds: float = 0.0         # how long the job took
    golden: str | None = None    # the golden set a check used (its renderer's folder with --golden-per-renderer)
    staged: object = None        # a worker's preview.files.atomic.Staged outputs, for the batch to put in place

    def line(self) -> str:
        from preview.files.oserror import one_line

        if self.status == ERROR:
            return one_line(f"{self.motion}: error: {self.text}")
        return one_line(f"{self.motion}: {self.status} ({self.text})")


@dataclass(frozen=True)
class Job:
    """One motion of a batch, and what it writes: a render's ``output`` file, or a check's golden
    set and report directory.

    ``work(job)`` does it and returns its :class:`JobResult` (a module-level function, so a worker
    process finds it by name); ``task`` is what it works from (a check's
    :class:`preview.checks.check.CheckRequest`, a render's settings).
    """

    motion: str
    output: str | None = None        # render: the file it writes
    golden: str | None = None        # check: the motion's golden set
    report: str | None = None        # check: its report directory
    work: Callable[[Job], JobResult] | None = None
    task: Any = None
    staging: bool = False            # its outputs staged for the batch to put in place (run_staged_job)
    temporaries: str = ""            # the tag its temporary files carry, so the batch can remove them


def batch_outputs(motions: list[str], output: str, kind: str) -> list[str]:
    """The file each motion writes in directory ``output``: ``<output>/<stem><extension of kind>``.

    ``kind``: an output kind of :data:`preview.output.registry.WRITERS` (``"sheet"``: a
    ``.png``). Raises :class:`UsageError` when two motions share a stem.
    """
    from preview.output.registry import writer_class

    extension = writer_class(kind, output).extension
    return [os.path.join(output, stem + extension) for stem in _stems(motions)]


def expand_archives(motions: list[str]) -> tuple[list[str], bool]:
    """Motions with each ``.dat`` archive replaced by its motions (``ARCHIVE.dat:0001.mot`` …).

    Returns the motions and whether any archive was expanded (its motions are
    a batch even when there is one). Raises for an archive without motions.
    """
    from preview.model.archive import is_archive_path, load_archive, motion_specs

    out, expanded = [], False
    for motion in motions:
        if not is_archive_path(motion):
            out.append(motion)
            continue
        specs = motion_specs(motion, load_archive(motion))
        if not specs:
            raise UsageError(f"{motion}: the archive holds no motions (MOT members); see mot-preview list {motion}")
        out += specs
        expanded = True
    return out, expanded


def _stems(motions: list[str]) -> list[str]:
    from preview.model.archive import is_member_spec

    seen: dict[str, str] = {}
    stems = []
    for motion in motions:
        stem = Path(motion.rpartition(":")[2] if is_member_spec(motion) else motion).stem
        if stem in seen:
            raise UsageError(f"{seen[stem]} and {motion} would both write {stem!r}; give motions with "
                             "different file names")
        seen[stem] = motion
        stems.append(stem)
    return stems


def prepare_output_directory(output: str) -> None:
    """Make sure ``output`` is (or can become) the directory of a batch's files; create it."""
    if os.path.isdir(output):
        return
    if os.path.exists(output) or (Path(output).suffix and not output.endswith(os.sep)):
        raise UsageError(f"-o {output}: several motions write one file each; expected a directory")
    from preview.files.atomic import make_output_directory

    make_output_directory(output)


def run_job(job: Job) -> JobResult:
    """One motion of a batch. Never raises for a problem of that motion: it becomes an error result.

    ``job.work(job)`` does the job and returns its :class:`JobResult`."""
    import dataclasses
    import time

    from preview import interrupt
    from preview.files.atomic import tagged

    interrupt.resume()        # a signal that came once the last job's output was written stops this one
    start = time.perf_counter()
    try:
        # Its temporary files named for the batch, which removes what a job that died left (run_batch).
        with tagged(getattr(job, "temporaries", "")):
            result = job.work(job)
        return dataclasses.replace(result, seconds=time.perf_counter() - start)
    except PreviewError as exc:
        parts = [exc.where, exc.message] if exc.file == job.motion else [str(exc)]
        return JobResult(job.motion, ERROR, ": ".join(p for p in parts if p))
    except OSError as exc:  # a write that failed midway: name what was being written, not the .mot
        from preview.files.oserror import describe

        written = job.output if job.output is not None else job.golden
        return JobResult(job.motion, ERROR, f"{exc.filename or written}: {describe(exc)}")
    except Exception as exc:  # a bug; it must not stop the other motions
        return JobResult(job.motion, ERROR, f"internal error: {type(exc).__name__}: {exc}")


def run_staged_job(job: Job, into) -> JobResult:
    """:func:`run_job`, the outputs it commits staged instead (:func:`preview.files.atomic.staging`: finished
    beside their targets, not in place) and added to ``into`` (a :class:`preview.files.atomic.Staged`),
    which the batch puts in place once every job is done. Those of a job that ended in an error go;
    interrupted, what the job staged is in ``into`` for the batch to drop."""
    from preview.files.atomic import Staged, staging

    mine = Staged()
    try:
        with staging(mine):
            result = run_job(job)
        if result.status == ERROR:
            mine.abort()
    finally:
        into.take(mine)
    return result


def job_arguments(motions: list[str], *, output: str | None = None, kind: str | None = None,
                  golden: str | None = None, report: str | None = None) -> list[Job]:
    """One job per motion: with ``output`` (a render), the file of ``kind`` it writes in that directory;
    else (a check) its golden set and report directory in ``golden`` and ``report``."""
    jobs = []
    if output is not None:
        prepare_output_directory(output)
        outputs = batch_outputs(motions, output, kind)
        for motion, path in zip(motions, outputs):
            jobs.append(Job(motion, output=path))
        return jobs
    for motion, stem in zip(motions, _stems(motions)):
        jobs.append(Job(motion, golden=os.path.join(golden, stem), report=os.path.join(report, stem)))
    return jobs
