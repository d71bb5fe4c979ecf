"""A job's work that reports the worker process it ran in (tests/test_workers.py).

A module of its own: a worker finds a job's work by module and name."""

from __future__ import annotations

import os

from preview.batch.jobs import JobResult
from preview.checks.verdict import OK


def what_the_worker_had_loaded(args) -> JobResult:
    """Which GL platform PyOpenGL had loaded before this job (None: none yet), then whether the
    job's own backend loads, and the worker's pid and parent pid."""
    from preview.render.platform import load_pyrender, loaded_backend

    before = loaded_backend()
    load_pyrender(args.backend)
    return JobResult(args.motion, OK, f"{before} {loaded_backend()} {os.getpid()} {os.getppid()}")


def environment_value(args) -> JobResult:
    """The worker's value of the environment variable ``args.variable`` ("-" when unset)."""
    return JobResult(args.motion, OK, os.environ.get(args.variable, "-"))


def whose_child(args) -> JobResult:
    """The worker's pid and its parent's, and nothing loaded for it."""
    return JobResult(args.motion, OK, f"{os.getpid()} {os.getppid()}")


def blocked_signals(args) -> JobResult:
    """The signals the worker has blocked while it runs a job (numbers, space-separated)."""
    import signal

    blocked = sorted(signal.pthread_sigmask(signal.SIG_BLOCK, []))
    return JobResult(args.motion, OK, " ".join(str(int(s)) for s in blocked))


def signal_when_closing(args) -> JobResult:
    """From now on, closing a connection in this worker first sends it SIGTERM (its handler runs
    inside the close): a signal that comes as the worker closes its pipe, its last step."""
    import signal
    from multiprocessing import connection

    real = connection.Connection.close

    def close(self):
        os.kill(os.getpid(), signal.SIGTERM)
        real(self)

    connection.Connection.close = close
    return JobResult(args.motion, OK, str(os.getpid()))
