"""``python -m preview`` is the same as ``mot-preview``."""

import os
import sys

# First, before the heavy imports: a signal during start-up is noted and raised once the
# command runs, so an interrupt always means exit 130 (preview.interrupt).
from preview.interrupt import SIGNALS, arm

arm()

# Then, before numpy loads: OpenBLAS without worker threads, which would only spin beside the
# drawing on a frame's few small matrix products (preview.output.child.SINGLE_THREADED_BLAS); what
# the caller set is kept. The command's own setting, not the library's: nothing else imports this.
from preview.output.child import SINGLE_THREADED_BLAS  # noqa: E402

for _name, _value in SINGLE_THREADED_BLAS.items():
    os.environ.setdefault(_name, _value)

from preview.cli.main import main  # noqa: E402


def run() -> None:
    """The ``mot-preview`` console script: the command, then :func:`leave` with its status."""
    leave(main())


def leave(code) -> None:
    """End the process with exit status ``code`` once the command is done, without the
    interpreter's teardown.

    After a render, freeing every module and running the GL libraries' own exit handlers
    (llvmpipe's threads, LLVM's destructors) took about 0.2 s of a one-second command, for
    nothing: every output is committed and closed and every child process waited for by now.
    What Python would still do that matters is done here: the exit handlers registered with
    :mod:`atexit` run (logging's flush, multiprocessing's, a tool's such as coverage or
    ``bench/peak.py``), then stdout and stderr are flushed (a reader gone away is not an error
    of ours, as in the command itself; another failure is status 120, as Python gives it).
    """
    import atexit
    import logging
    import os
    import signal

    for sig in SIGNALS:                              # nothing left to stop
        signal.signal(sig, signal.SIG_IGN)
    code = 0 if code is None else int(code)
    atexit._run_exitfuncs()
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        pass
    except (OSError, ValueError):
        code = code or 120
    try:
        sys.stderr.flush()
    except (OSError, ValueError):
        pass
    logging.shutdown()
    os._exit(code)


# Guarded: worker processes of `--jobs` import this module again (multiprocessing's spawn and
# forkserver start methods both import the parent's main module).
if __name__ == "__main__":
    leave(main())
