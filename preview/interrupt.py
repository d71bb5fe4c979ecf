"""Ctrl-C, SIGTERM and SIGHUP win whenever they arrive, start-up included, but never cut a commit in two.

    SIGINT / SIGTERM / SIGHUP ──handler──▶ KeyboardInterrupt in the main thread (exit 130, outputs cleaned up)
    … inside committing() ──held──▶ the output goes in place whole; the command ends as a success and says so

SIGHUP (a terminal closed, an SSH session gone) is handled as SIGTERM is.

Python's own SIGINT handler raises KeyboardInterrupt wherever the main thread
is. That goes wrong during an import: trimesh imports its optional modules
inside ``except BaseException`` (the interrupt is swallowed and the render
goes on to the end), and a module interrupted half-way stays half-imported
(the next import fails with a misleading error). So the handler looks at
where the main thread is: inside the import machinery it only notes the
signal and delivers it again a few milliseconds later, until the import is
over, and the same inside a ctypes argument conversion (PyOpenGL's
``from_param``, where the interrupt would come out as ``ctypes.ArgumentError``).
Inside a finalizer (``__del__``, where Python prints a raised exception as
"Exception ignored" and drops it) it is held the same way. Once raised,
further signals within :data:`REPEAT_S` are ignored so that the clean-up
runs to the end; should a raised interrupt still be swallowed somewhere (a C
callback, a library's ``except BaseException``), the frame loops call
:func:`check`, which raises it again. Before the command's ``try`` is entered
(:func:`arm` runs first thing, :func:`deliver` inside the ``try``), it only
notes it, and :func:`deliver` raises it. Only the standard library is used,
so arming costs nothing.

A commit (a file renamed over the earlier output, a directory swapped in and
the old one removed, the encoding process finishing its file) runs inside
:func:`committing`: a signal then is only noted, as during an import, so
the output is never half put in place. Once the commit is done the output is
the new one, and a signal noted since is not an interrupt of it: the command
ends as a success and :func:`finish` says which signal came. The next
piece of work (a new output, the next job of a batch: :func:`resume`, which
:func:`check` and :func:`preview.files.atomic.atomic_output` call) raises it.
A step that must not be cut in two but commits nothing (a batch's worker
handing back what it staged) runs inside :func:`holding`: a signal there is
noted too, and raised as the block ends.
"""

from __future__ import annotations

import os
import signal
import threading
import time

SIGNALS = (signal.SIGINT, signal.SIGTERM, *((signal.SIGHUP,) if hasattr(signal, "SIGHUP") else ()))
#: How often a signal noted during an import is delivered again (seconds).
RETRY_S = 0.005
#: A signal this soon after the last one raised is ignored, so the clean-up it started can finish;
#: a later one is raised again (seconds).
REPEAT_S = 5.0
_IMPORT_MACHINERY = ("<frozen importlib._bootstrap>", "<frozen importlib._bootstrap_external>")
#: Functions Python runs where a raised exception is printed and dropped, not propagated.
_FINALIZERS = ("__del__",)

class _State:
    """Where this process's command stands with the signals (one per process, as the handlers are)."""

    pending: int | None = None    # a signal noted, not raised yet
    live = False                  # signals raise KeyboardInterrupt (deliver() has run)
    raised = 0.0                  # when KeyboardInterrupt was last raised (time.monotonic), 0: not yet
    held = 0                      # how many committing() blocks the main thread is inside
    settled: str | None = None    # the output just committed (signals are only noted until resume())
    last: int | None = None       # the signal last raised as KeyboardInterrupt
    epoch = 0                     # counts arm() calls: a block entered before the last one is stale


_state = _State()
_retrying = threading.Event()


def arm() -> None:
    """Install the handler for SIGINT and SIGTERM (main thread only; elsewhere nothing happens).

    A signal noted before (during start-up) stays noted for :func:`deliver`.
    """
    _state.live, _state.raised, _state.held, _state.settled = False, 0.0, 0, None
    _state.epoch += 1
    if threading.current_thread() is not threading.main_thread():
        return
    for signum in SIGNALS:
        signal.signal(signum, _handler)


def catch(signum: int):
    """Handle ``signum`` as SIGINT and SIGTERM are (e.g. SIGHUP, for a command that runs until stopped);
    returns its handler before, for the caller to put back. A signal the process ignores (started
    under ``nohup``) stays ignored. Main thread only; elsewhere nothing happens (returns None)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    previous = signal.getsignal(signum)
    if previous != signal.SIG_IGN:
        signal.signal(signum, _handler)
    return previous


def deliver() -> None:
    """From here on a signal raises KeyboardInterrupt; one that came earlier is raised now."""
    _state.live = True
    if _state.pending is not None:
        _state.pending, _state.raised = None, time.monotonic()
        raise KeyboardInterrupt


def _inside(frame, found) -> bool:
    """Whether ``found(code)`` holds for the code of ``frame`` or of any frame it was called from."""
    while frame is not None:
        if found(frame.f_code):
            return True
        frame = frame.f_back
    return False


def in_import(frame) -> bool:
    """Whether ``frame`` (the main thread's, as a handler gets it) is inside an import."""
    return _inside(frame, lambda code: code.co_filename in _IMPORT_MACHINERY)


def in_finalizer(frame) -> bool:
    """Whether ``frame`` is inside a ``__del__``, where a raised KeyboardInterrupt would be dropped."""
    return _inside(frame, lambda code: code.co_name in _FINALIZERS)


def in_argument_conversion(frame) -> bool:
    """Whether ``frame`` is inside a ``from_param``, which ctypes calls to convert a foreign
    function's argument (PyOpenGL converts every GL call's arrays so): an exception raised there
    comes out of the call as ``ctypes.ArgumentError``, not as itself."""
    return _inside(frame, lambda code: code.co_name == "from_param")


def raised() -> bool:
    """Whether KeyboardInterrupt has been raised in this run (the process is stopping)."""
    return bool(_state.raised)


def check() -> None:
    """Raise KeyboardInterrupt again if one was raised in this run and the caller is still going.

    Called once a frame by the loops that render and write: reaching it after an
    interrupt was raised means something between swallowed it.
    """
    if _state.live and _state.raised:
        raise KeyboardInterrupt
    if _state.settled is not None and not _state.held:
        resume()


def committing(target: str) -> _Committing:
    """``with committing(target):`` a signal inside the block is noted, not raised, so the commit in
    it (renames, an fsync, removing what it replaced) runs to the end.

    Left normally, ``target`` counts as written: a signal noted in the block or
    after it is not raised until :func:`resume` (the next piece of work starts),
    and :func:`finish` names it. Left by an exception, the commit did not
    happen and a signal noted is raised by the next :func:`check` or :func:`resume`.
    Blocks nest; only the outermost one counts. An interrupt raised before the
    block and swallowed since is raised on entering it, before anything is committed.
    """
    return _Committing(target)


class _Committing:
    def __init__(self, target: str):
        self.target = target

    def __enter__(self):
        check()
        self.epoch = _state.epoch
        _state.held += 1
        return self

    def __exit__(self, kind, value, traceback):
        if self.epoch != _state.epoch:
            return      # entered before the command was armed again (a generator closed late, by the GC)
        if _state.held == 1 and kind is None:
            _state.settled = str(self.target)      # before the hold ends: a signal now finds it written
        _state.held = max(0, _state.held - 1)


def holding() -> _Holding:
    """``with holding():`` a signal inside the block is noted, not raised, and raised (KeyboardInterrupt)
    on leaving it: for a step that must not be cut in two but puts no output in place (a batch's
    worker handing back the outputs it staged, the parent taking them). Blocks nest with
    :func:`committing`; leaving an inner one raises nothing, nor does leaving one once an output
    was committed (the signal then waits for :func:`resume`, as after any commit)."""
    return _Holding()


class _Holding:
    def __enter__(self):
        self.epoch = _state.epoch
        _state.held += 1
        return self

    def __exit__(self, kind, value, traceback):
        if self.epoch != _state.epoch:
            return      # as _Committing's
        _state.held = max(0, _state.held - 1)
        if not _state.held and _state.settled is None:
            resume()


def resume() -> None:
    """Back to work after a commit: a signal noted since is raised now (KeyboardInterrupt), later
    ones as usual. Nothing happens inside a :class:`committing` block."""
    if _state.held:
        return
    _state.settled = None
    if _state.live and _state.pending is not None:
        _state.pending, _state.raised = None, time.monotonic()
        raise KeyboardInterrupt


def finish() -> str | None:
    """The command is over: from here on a signal is only noted (the process is about to exit), and
    the state of this run is cleared (a library caller may run another command in this process).

    Returns a line for the user when a signal came once the command's output
    was committed (the command still succeeds: the output is whole and new), else None.
    """
    late = _state.pending if _state.settled is not None else None
    line = f"{signal.Signals(late).name} came after {_state.settled} was written; it is complete" if late else None
    _state.live, _state.raised, _state.settled, _state.pending = False, 0.0, None, None
    return line


def _handler(signum, frame):
    state = _state
    if state.held or state.settled is not None:
        state.pending = signum      # a commit is under way or done: noted, raised by the next resume()
        return
    if state.raised and time.monotonic() - state.raised < REPEAT_S:
        return  # already stopping: a second signal right after the first must not cut the clean-up short
    if state.live and not in_import(frame) and not in_finalizer(frame) and not in_argument_conversion(frame):
        # A later one is raised again: the first may have landed in a __del__, where Python
        # prints and drops exceptions.
        state.pending, state.raised, state.last = None, time.monotonic(), signum
        raise KeyboardInterrupt
    state.pending = signum
    if state.live and not _retrying.is_set():
        _retrying.set()
        threading.Thread(target=_redeliver, name="mot-preview-interrupt", daemon=True).start()


def _redeliver():
    # Sends the noted signal again until the handler has raised it (outside the import).
    try:
        state = _state
        while state.pending is not None and not state.held and state.settled is None:
            time.sleep(RETRY_S)
            if state.pending is not None and not state.held and state.settled is None:
                os.kill(os.getpid(), state.pending)
    finally:
        _retrying.clear()
