"""What the encoding child is started with and sets for itself: its environment (single-threaded
BLAS, the package on its path), its heap kept between frames, and an exit without teardown.

    child_environment() ──python -m preview.output.process──▶ keep_freed_memory ──_serve──▶ leave()
"""

from __future__ import annotations

import os
import sys

#: glibc's malloc in the child (see :func:`keep_freed_memory`): blocks up to this size come from the
#: heap, not from a mapping of their own (glibc's largest, 32 MiB on 64-bit) ...
MMAP_THRESHOLD = 32 * 2**20


#: ... and the heap gives memory back to the system only once this much at its top is free.
TRIM_THRESHOLD = 128 * 2**20


#: Environment variables the command and its encoding child start with unless set already: OpenBLAS
#: (numpy's and scipy's) with no threads of its own (see :func:`child_environment`).
SINGLE_THREADED_BLAS = {"OPENBLAS_NUM_THREADS": "1"}


def child_environment(environ=None) -> dict:
    """The environment the encoding child is started with: ``environ`` (default ``os.environ``) with
    the directory above ``preview/`` first on ``PYTHONPATH``, so that the child imports this package
    as the parent did, installed or not, and :data:`SINGLE_THREADED_BLAS` where not set.

    Why BLAS without threads: OpenBLAS starts a worker per core at numpy's import, and after each call
    into it (the few small matrix products of a frame) its workers spin a while before they sleep. On
    two cores shared by drawing, smoothing and encoding that spinning is CPU taken from them: 0.10 CPU s
    in the child's worker and 0.21 s in the drawing process's two (numpy's and scipy's) over 600
    frames, for matrices too small to gain anything from a second thread.
    """
    environ = os.environ if environ is None else environ
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))   # above preview/
    env = {**SINGLE_THREADED_BLAS, **environ}
    env["PYTHONPATH"] = os.pathsep.join(filter(None, (root, environ.get("PYTHONPATH"))))
    return env


def keep_freed_memory() -> bool:
    """Have glibc's malloc keep the memory freed in this process for the next allocation instead of
    handing it back to the system (``mallopt``: :data:`MMAP_THRESHOLD`, :data:`TRIM_THRESHOLD`).
    True where that was set (glibc), False elsewhere. For the encoding child only: process-wide.

    The child makes the same large arrays every frame (the frame copied out of the ring, the
    smoothing's gathers, the writer's own). With glibc's defaults a block of a frame's size is
    mapped and unmapped each time, or the heap grows and is trimmed again around it, and every
    page is faulted in and zeroed by the kernel again: for 600 frames of 480 × 480 the child spent
    0.6 of its 1.8 CPU s in the kernel (do_user_addr_fault, zap_vma_range); with the memory kept,
    1.1-1.3 CPU s in all, 0.15 of it in the kernel. Its resident memory stays at its high-water
    mark, a few frames.
    """
    import ctypes

    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):        # no mallopt here (not glibc), or no C library to load
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    m_trim_threshold, m_mmap_threshold = -1, -3         # malloc.h
    return bool(mallopt(m_mmap_threshold, MMAP_THRESHOLD)) and bool(mallopt(m_trim_threshold, TRIM_THRESHOLD))


def leave() -> None:
    """End the child once :func:`_serve` has returned (the output committed, or aborted and its
    temporary files gone), without the interpreter's teardown: the parent waits for this exit
    before its command ends, and freeing numpy and every module took 30-100 ms of that wait
    (9 ms without, at load 7). The exit handlers still run and the streams are flushed. Measured
    from the parent, 60 frames of 480 × 480 at load 6: commit took 90 against 135 ms for an MP4,
    69 against 123 ms for a WebP (medians of 7 and 5, alternated)."""
    import atexit

    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(0)
