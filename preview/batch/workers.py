"""Worker processes for ``--jobs N``, started and stopped under our control.

    jobs ──one at a time over a pipe──▶ N worker processes ──JobResult (and what it staged)──▶ the parent

The parent starts N workers, each holding one end of a
:func:`multiprocessing.Pipe`, and hands each a job whenever it is free. Only
pipes are used, no queues or locks (nor tqdm's lock): those are semaphores that
multiprocessing's resource tracker reports as leaked, in several lines, when a
worker is stopped.

A job's outputs are staged (:func:`preview.batch.jobs.run_staged_job`), for the
parent to put in place with the batch's others, and the worker removes them
itself until the result carrying them is sent: the sending is held whole
(:func:`preview.interrupt.holding`), and so is the parent's reading of it, so
that every staged output is always either the worker's or the parent's to remove.

How workers start: never forked from the parent (a forked child would inherit
its GL state and threads) but from multiprocessing's "forkserver", a clean
process that has imported :mod:`preview.batch.preload` (numpy, trimesh, pyrender for
the batch's backend: about a second of imports) and made no GL context. A
worker is then ready in milliseconds, where a "spawn" worker imports it all
again. Where there is no forkserver (Windows), or the process's server was
started for another backend, workers are spawned.

How a batch stops:

* **the parent is interrupted** (Ctrl-C, SIGTERM, SIGHUP): it sends SIGTERM to every
  worker (again every :data:`RESEND_S` seconds while it runs), reads the
  results they still send, waits :data:`STOP_WAIT_S` for them and kills what
  is left, then raises KeyboardInterrupt. A worker handles SIGTERM like the
  command does (:mod:`preview.interrupt`): the job's writer removes its
  temporary file, an earlier output stays as it was;
* **the parent dies** (SIGKILL, a crash): each worker has asked the kernel
  for SIGTERM when the process that forked it goes (Linux
  ``prctl(PR_SET_PDEATHSIG)``), and a watchdog thread waits for the parent's
  end (other systems, and the moment before the ``prctl``), then sends
  SIGTERM every :data:`WATCH_S` seconds until the job stops;
* **the whole group is signalled** (Ctrl-C in a terminal, a CI job
  cancelled): each process stops by itself as above. The forkserver ignores
  SIGINT, SIGTERM and SIGHUP (:mod:`preview.batch.preload`) and ends when the parent does:
  the parent learns of its workers' ends through it, and waits for them.
"""

from __future__ import annotations

import contextlib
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
#: How often the parent sends SIGTERM again to a worker that has not stopped yet (seconds): a worker
#: still starting ignores the first (it is forked from the forkserver, which ignores them), so this is
#: how long a batch stopped at its start may take to end. A worker that is stopping already ignores
#: the repeats for preview.interrupt.REPEAT_S, so its clean-up is not cut short.
RESEND_S = 0.5
#: How often a worker's watchdog sends SIGTERM again after its parent went, until the job stops (seconds).
WATCH_S = 0.5
PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    """SIGTERM to this process when the parent is gone: the kernel's promise where there is one,
    and a watchdog thread everywhere.

    The kernel's promise is for the process that forked this one: the parent
    itself for a spawned worker, the forkserver otherwise, which ends when the
    parent does. The watchdog waits on multiprocessing's sentinel for the
    parent (a pipe whose writing end only the parent holds: it reads end of
    file once the parent has exited, reaped or not)."""
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        except (OSError, AttributeError):
            pass

    sentinel = multiprocessing.parent_process().sentinel

    def watch():
        from preview import interrupt

        multiprocessing.connection.wait([sentinel])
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


def worker_main(conn, environment: dict[str, str] | None = None) -> None:
    """A worker's life: jobs from ``conn`` until None (or the pipe closes), a JobResult back for each.

    ``environment``: the parent's, as it was when this worker was started (a forked worker has
    the forkserver's, which is the parent's when the server started; a spawned one has it anyway).
    """
    from preview import interrupt
    from preview.batch.jobs import run_job, run_staged_job
    from preview.files.atomic import Staged

    interrupt.arm()
    signal.pthread_sigmask(signal.SIG_UNBLOCK, interrupt.SIGNALS)     # started blocked (_stop_signals_blocked)
    if environment is not None:
        os.environ.clear()
        os.environ.update(environment)
    try:
        try:
            interrupt.deliver()
            _die_with_parent()
            # tqdm makes a multiprocessing lock (a semaphore) for its bars unless given one; a worker
            # draws no bar, and a semaphore of a stopped worker is what the resource tracker reports.
            from tqdm import tqdm

            tqdm.set_lock(threading.RLock())
            while True:
                try:
                    job = conn.recv()
                except EOFError:
                    return
                if job is None:
                    return
                staged = Staged()         # what the job stages is this worker's to remove until handed back
                try:
                    result = run_staged_job(job, staged) if getattr(job, "staging", False) else run_job(job)
                    result.staged = staged or None
                    with interrupt.holding():     # the hand-back whole: a signal now waits until it is sent
                        conn.send(result)
                        staged = None             # the parent's now
                finally:
                    if staged is not None:
                        staged.abort()
                interrupt.resume()   # the job's output is the parent's now: a signal since stops this worker
        finally:
            interrupt.finish()   # the worker is ending: from here on a signal is only noted
            conn.close()
    except KeyboardInterrupt:
        sys.exit(130)    # quietly: the writer has removed its temporary file on the way out
    except BrokenPipeError:
        sys.exit(130)    # the parent went away


class _Forkserver:
    """This process's forkserver: a process has one, and its imports are fixed when it starts."""

    #: The backend it was started for (None: not started by a Pool).
    backend: str | None = None


_FORKSERVER = _Forkserver()


def _context(backend: str, preload: tuple[str, ...]):
    """The forkserver context where there is one and it was not started for another backend, else spawn.
    ``preload``: more modules for a server that has yet to start to import (the jobs' work)."""
    server = _FORKSERVER
    if "forkserver" not in multiprocessing.get_all_start_methods() or server.backend not in (None, backend):
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    if server.backend is None:
        context.set_forkserver_preload(["preview.batch.preload", *preload])
        server.backend = backend
    return context


@contextlib.contextmanager
def _server_environment(context):
    """While a process starts (the first start starts the forkserver): the environment's
    ``PYOPENGL_PLATFORM`` names the backend :mod:`preview.batch.preload` imports pyrender for."""
    if context.get_start_method() != "forkserver":
        yield
        return
    before = os.environ.get("PYOPENGL_PLATFORM")
    os.environ["PYOPENGL_PLATFORM"] = _FORKSERVER.backend
    try:
        yield
    finally:
        if before is None:
            del os.environ["PYOPENGL_PLATFORM"]
        else:
            os.environ["PYOPENGL_PLATFORM"] = before


@contextlib.contextmanager
def _stop_signals_blocked():
    """While a process starts: SIGINT, SIGTERM and SIGHUP blocked, so that what starts (the forkserver,
    a spawned worker, and the workers forked from the server) inherits them blocked: the kernel
    holds a group's signal until that process ignores it (:mod:`preview.batch.preload`) or has its handler
    (:func:`worker_main`), instead of a KeyboardInterrupt traceback from its start-up. Here, a
    signal that came meanwhile is delivered when the block ends.

    multiprocessing starts its resource tracker with the first process it starts (the forkserver,
    or a spawned worker), and once the tracker is started it unblocks SIGINT and SIGTERM in this
    process, whatever was blocked before (CPython 3.11's ``ResourceTracker.ensure_running``): the
    process started right after would have them unblocked. So the tracker is started first, inside
    the block, and the block is made again."""
    from multiprocessing import resource_tracker

    from preview.interrupt import SIGNALS

    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)
    try:
        resource_tracker.ensure_running()      # nothing if it runs; else started, unblocking two signals
        signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)


class Pool:
    """N worker processes; :meth:`run` yields ``(index, JobResult or None)`` as jobs finish (None: the
    worker died on it). Use as a context manager: leaving it stops every worker.

    ``backend``: the GL platform the jobs render with (the forkserver imports pyrender for it);
    ``preload``: modules the jobs need besides :mod:`preview.batch.preload`, such as their work's."""

    def __init__(self, workers: int, backend: str = "osmesa", preload: tuple[str, ...] = ()):
        self.context = _context(backend, preload)
        self.size = workers
        self.workers: dict = {}          # connection → (process, job index or None)
        #: Every result a worker has handed back (job index → JobResult), yielded by :meth:`run`
        #: or taken while the pool stopped: what it staged (``.staged``) is the caller's to put in
        #: place or drop, whatever stopped the pool.
        self.handed_back: dict = {}

    def _start(self):
        while True:
            parent_end, child_end = self.context.Pipe()
            try:
                with _stop_signals_blocked(), _server_environment(self.context):
                    process = self.context.Process(target=worker_main, args=(child_end, dict(os.environ)),
                                                   daemon=True, name="mot-preview-worker")
                    process.start()
                    # Known to the pool before the block ends: a signal held meanwhile is raised
                    # then, and stop() must find this worker to stop it.
                    self.workers[parent_end] = (process, None)
                    child_end.close()
                break
            except (OSError, EOFError) as exc:   # no temporary directory for its socket, a server gone
                parent_end.close()
                child_end.close()
                if self.context.get_start_method() != "forkserver":
                    raise
                from preview.log import warn

                warn(f"cannot start a worker from the forkserver ({type(exc).__name__}: {exc}); "
                     "starting each worker as a new Python instead")
                self.context = multiprocessing.get_context("spawn")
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
                result = self._receive(conn, hold=True)
                if result is None:
                    conn.close()
                    process.join()
                    del self.workers[conn]
                    if waiting:
                        conn = self._start()
                if conn in self.workers:
                    self.workers[conn] = (self.workers[conn][0], None)
                    self._give(conn, jobs, waiting)
                yield index, result

    def _receive(self, conn, hold: bool):
        """The result a busy worker sent on ``conn``, kept in :attr:`handed_back`; None when the worker
        died first (the pipe closed). With ``hold``, a signal meanwhile waits until the result is
        kept (:func:`preview.interrupt.holding`): a message read half-way would be lost, and with it
        the outputs the job staged; without, while the pool stops (a second signal is not raised then)."""
        from preview import interrupt

        _, index = self.workers[conn]
        with interrupt.holding() if hold else contextlib.nullcontext():
            try:
                result = conn.recv()
            except (EOFError, OSError):
                return None
            self.handed_back[index] = result
        return result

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
        """Finish: idle workers are told to go; with ``interrupted``, busy ones get SIGTERM. Results
        busy workers send meanwhile are read (into :attr:`handed_back`), so that none waits on a full
        pipe; a worker still there after :data:`STOP_WAIT_S` is killed. Never waits longer."""
        for conn, (process, _) in list(self.workers.items()):
            try:
                if interrupted and process.is_alive():
                    os.kill(process.pid, signal.SIGTERM)
                else:
                    conn.send(None)
            except (OSError, ValueError):
                pass
        now = time.monotonic()
        deadline, resend = now + STOP_WAIT_S, now + RESEND_S
        while now < deadline and any(p.is_alive() for p, _ in self.workers.values()):
            busy = [c for c, (_, i) in self.workers.items() if i is not None]
            alive = [p.sentinel for p, _ in self.workers.values() if p.is_alive()]
            for ready in multiprocessing.connection.wait(busy + alive, max(0.0, min(resend, deadline) - now)):
                if ready in busy:
                    self._receive(ready, hold=False)
                    self.workers[ready] = (self.workers[ready][0], None)     # done, or gone
            now = time.monotonic()
            if interrupted and now >= resend:
                resend = now + RESEND_S
                for process, _ in self.workers.values():
                    if process.is_alive():
                        # Again: a SIGTERM that lands in a __del__ is dropped (preview.interrupt.REPEAT_S).
                        os.kill(process.pid, signal.SIGTERM)
        for conn, (process, index) in list(self.workers.items()):
            if process.is_alive():
                process.kill()
            process.join()
            try:
                if index is not None and conn.poll():
                    self._receive(conn, hold=False)
            except (EOFError, OSError):
                pass
            conn.close()
        self.workers.clear()
