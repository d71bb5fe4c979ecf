"""Worker processes for ``--jobs N``, started and stopped under our control.

    jobs ──one at a time over a pipe──▶ N "spawn" worker processes ──JobResult──▶ the parent

The parent starts N workers with multiprocessing's "spawn" method (a forked
child would inherit the parent's GL state), each holding one end of a
:func:`multiprocessing.Pipe`, and hands each a job whenever it is free. Only
pipes are used, no queues or locks (nor tqdm's lock): those are semaphores that
multiprocessing's resource tracker reports as leaked, in several lines, when a
worker is stopped.

How a batch stops:

* **the parent is interrupted** (Ctrl-C, SIGTERM): it sends SIGTERM to every
  worker (again every :data:`RESEND_S` seconds while it runs), waits
  :data:`STOP_WAIT_S` for them and kills what is left, then
  raises KeyboardInterrupt. A worker handles SIGTERM like the command does
  (:mod:`preview.interrupt`): the job's writer removes its temporary file,
  an earlier output stays as it was;
* **the parent dies** (SIGKILL, a crash): each worker has asked the kernel
  for SIGTERM when its parent goes (Linux ``prctl(PR_SET_PDEATHSIG)``), and a
  watchdog thread checks the parent's pid every :data:`WATCH_S` seconds
  (other systems, and the moment before the ``prctl``);
* **the whole group is signalled** (Ctrl-C in a terminal, a CI job
  cancelled): each process stops by itself as above.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import multiprocessing.connection
import os
import signal
import sys
import threading
import time

#: Seconds the parent waits for interrupted workers before it kills them.
STOP_WAIT_S = 10.0
#: How often the parent sends SIGTERM again to a worker that has not stopped yet (seconds).
RESEND_S = 3.0
#: How often a worker's watchdog looks for its parent (seconds).
WATCH_S = 0.5
PR_SET_PDEATHSIG = 1


def _die_with_parent(parent: int) -> None:
    """SIGTERM to this process when ``parent`` is gone: the kernel's promise where there is one,
    and a watchdog thread everywhere."""
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        except (OSError, AttributeError):
            pass

    def watch():
        from . import interrupt

        while os.getppid() == parent:
            time.sleep(WATCH_S)
        # Until the interrupt has been raised (a signal held during an import is sent again by
        # preview.interrupt itself), but not after: one more while the job cleans up would cut its
        # clean-up short and leave its temporary file. As a last resort, after STOP_WAIT_S, go.
        deadline = time.monotonic() + STOP_WAIT_S
        while time.monotonic() < deadline:
            if not interrupt.raised():
                os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(WATCH_S)
        os._exit(130)

    threading.Thread(target=watch, name="mot-preview-parent-watch", daemon=True).start()


def worker_main(conn, parent: int) -> None:
    """A worker's life: jobs from ``conn`` until None (or the pipe closes), a JobResult back for each."""
    from . import interrupt
    from .batch import run_job

    interrupt.arm()
    try:
        interrupt.deliver()
        _die_with_parent(parent)
        # tqdm makes a multiprocessing lock (a semaphore) for its bars unless given one; a worker
        # draws no bar, and a semaphore of a stopped worker is what the resource tracker reports.
        from tqdm import tqdm

        tqdm.set_lock(threading.RLock())
        if os.getppid() != parent:      # it went before the watch began
            raise KeyboardInterrupt
        while True:
            try:
                job = conn.recv()
            except EOFError:
                return
            if job is None:
                return
            conn.send(run_job(job))
    except KeyboardInterrupt:
        sys.exit(130)    # quietly: the writer has removed its temporary file on the way out
    except BrokenPipeError:
        sys.exit(130)    # the parent went away
    finally:
        conn.close()


class Pool:
    """N worker processes; :meth:`run` yields ``(index, JobResult or None)`` as jobs finish (None: the
    worker died on it). Use as a context manager: leaving it stops every worker."""

    def __init__(self, workers: int):
        self.context = multiprocessing.get_context("spawn")
        self.size = workers
        self.workers: dict = {}          # connection → (process, job index or None)

    def _start(self):
        parent_end, child_end = self.context.Pipe()
        process = self.context.Process(target=worker_main, args=(child_end, os.getpid()), daemon=True,
                                       name="mot-preview-worker")
        process.start()
        child_end.close()
        self.workers[parent_end] = (process, None)
        return parent_end

    def run(self, jobs: list):
        waiting = list(range(len(jobs)))[::-1]
        for _ in range(min(self.size, len(jobs))):
            self._start()
        for conn in list(self.workers):
            self._give(conn, jobs, waiting)
        while any(index is not None for _, index in self.workers.values()):
            for conn in multiprocessing.connection.wait([c for c, (_, i) in self.workers.items() if i is not None]):
                process, index = self.workers[conn]
                try:
                    result = conn.recv()
                except (EOFError, OSError):
                    result = None
                    conn.close()
                    process.join()
                    del self.workers[conn]
                    if waiting:
                        conn = self._start()
                if conn in self.workers:
                    self.workers[conn] = (self.workers[conn][0], None)
                    self._give(conn, jobs, waiting)
                yield index, result

    def _give(self, conn, jobs, waiting):
        if not waiting:
            return
        index = waiting.pop()
        process, _ = self.workers[conn]
        conn.send(jobs[index])
        self.workers[conn] = (process, index)

    def __enter__(self):
        return self

    def __exit__(self, kind, value, traceback):
        self.stop(interrupted=kind is not None)

    def stop(self, interrupted: bool) -> None:
        """Finish: idle workers are told to go; with ``interrupted``, busy ones get SIGTERM."""
        for conn, (process, _) in list(self.workers.items()):
            try:
                if interrupted and process.is_alive():
                    os.kill(process.pid, signal.SIGTERM)
                else:
                    conn.send(None)
            except (OSError, ValueError):
                pass
        deadline = time.monotonic() + STOP_WAIT_S
        while time.monotonic() < deadline and any(p.is_alive() for p, _ in self.workers.values()):
            for process, _ in self.workers.values():
                process.join(min(RESEND_S, max(0.0, deadline - time.monotonic())))
                if interrupted and process.is_alive():
                    # Again: a SIGTERM that lands in a __del__ is dropped (preview.interrupt.REPEAT_S).
                    os.kill(process.pid, signal.SIGTERM)
        for conn, (process, _) in list(self.workers.items()):
            if process.is_alive():
                process.kill()
            process.join()
            conn.close()
        self.workers.clear()
