"""What a ``--jobs`` worker needs before its first job, imported once by the process workers are
forked from (multiprocessing's "forkserver", started by :class:`preview.batch.workers.Pool`).

    forkserver ──imports this──▶ numpy, trimesh, pyrender for the batch's GL platform, our renderer ──fork──▶ workers

Each worker then starts in milliseconds instead of the second these imports
take. The pool adds the module of the jobs' own work (the command line's
render or check), imported by the server after this one.
The GL platform is the one ``PYOPENGL_PLATFORM`` names in the server's
environment: the pool starts the server with it set to the batch's backend.
Nothing here makes a GL context (those are made by each worker, after the
fork). A failure here (a missing system library) is not reported: the worker
imports again and its job's error says what to install, as without a server.
"""

from __future__ import annotations

import os
import signal


def _preload() -> None:
    # The server outlives a signal to the whole group (^C at a terminal, SIGTERM when a CI job is
    # cancelled) and ends when the batch's own process does (end of file on a pipe). Until then
    # the batch waits for its workers through it: a server that died first would report every
    # worker gone while they still clean up. multiprocessing ignores SIGINT once the server
    # serves; from here on (this module, then the pool's others) it ignores SIGINT, SIGTERM and
    # SIGHUP (a terminal closed). A worker arms its own handlers first thing.
    from preview.interrupt import SIGNALS

    for sig in SIGNALS:
        signal.signal(sig, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, SIGNALS)   # started blocked: held ones are dropped now
    try:
        from tqdm import tqdm  # noqa: F401  (a worker sets its lock first)

        from preview.render.platform import BACKENDS, load_pyrender

        backend = os.environ.get("PYOPENGL_PLATFORM")
        if backend in BACKENDS:
            load_pyrender(backend)
    except Exception:           # left for the job to report (see above)
        pass


_preload()
