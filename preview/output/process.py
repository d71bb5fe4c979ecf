"""Smoothing and encoding in a second process, while the first one draws: both cores busy without a shared GIL.

    frames as GL drew them (pixels, edge box) ──EncodingProcess.add──▶ a shared ring (/dev/shm)
        ──python -m preview.output.process: smooth_edges → WRITERS[kind].add … commit──▶ the output file(s)

Why a process: on two cores a command's frame is drawing (the main thread and
llvmpipe's), smoothing its edges and encoding it. As threads of one process
the three share one GIL; each hands it over thousands of times a frame (every
numpy call on a few thousand edge pixels), which costs more CPU than it
saves: measured in one process, drawing and smoothing together took 4.9 ms of
CPU a frame against 2.3 + 1.4 ms apart. In its own process the smoothing and
the writer run beside the drawing with nothing shared but the frames.

Only for outputs that stream (GIF, PNG frames, MP4, WebP: the writer keeps no
frames), and only for outputs large enough to repay starting a Python
(:data:`MIN_PIXELS`); :func:`preview.output.registry.write_frames` does the rest in
threads of one process, and so does a command whose second process cannot
start (:class:`EncoderUnavailable`: it warns and goes on).

The child is ``python -m preview.output.process SOCKET SHARED TAG`` (two inherited
file descriptors and a name for its temporary files), in a session of its own,
with its stderr kept aside. Should it die while writing, the parent removes
the temporary files it had made (their names carry TAG: :func:`preview.files.atomic.remove_tagged`). The
messages run over a socket pair (a :class:`multiprocessing.connection.Connection`
on each end); the frames themselves go through a ring of slots in a shared,
unlinked file in ``/dev/shm``, a copy into memory both processes map where
the socket would copy twice through the kernel (0.4–0.7 ms a 480 × 480
frame in the drawing process). Where ``/dev/shm`` cannot hold the ring in
any way (read-only, out of inodes, full, too small), frames go over the
socket, and a warning says so once.

The child sends ``("ready",)`` once its imports are done. The parent sends
``("open", kind, target, options)``, at the first frame ``("ring", slots,
shape)``, then per frame ``("frame", slot, box)`` once the pixels are in the
slot (``("bytes", shape, box)`` and the raw pixels without a ring), then
``("commit", staging)``. The child copies each frame out and answers ``("free",
slot)``; a library warning in it is ``("warn", message)``, which the parent
reports as its own; at the end it answers ``("done", count, size, staged)``:
with ``staging`` (the parent runs a batch's job, :func:`preview.files.atomic.staging`)
the child has finished the output beside its target without renaming it, and
``staged`` (a :class:`preview.files.atomic.Staged`) hands it to the parent; else None. An
error is ``("error", exception)``, sent when it happens; the child then reads
and drops frames until the parent, which looks before every frame, stops.
To abort, the parent just closes its end: the child, reading end-of-file
(also when the parent was killed), aborts its writer (its temporary files
go) and exits. The child ignores SIGINT, SIGTERM and SIGHUP and is in a process
group of its own: an interrupt is the parent's to handle, and must not kill
the child before it has cleaned up.
"""

from __future__ import annotations

import os
import signal
import sys
import tempfile

import numpy as np

from preview.output.child import child_environment, keep_freed_memory, leave

#: Least work (frames × pixels a frame) an output needs before it is encoded in a second
#: process: starting one (a Python, numpy, Pillow) costs about 0.3 s of CPU, and smoothing and
#: encoding a 480 × 480 frame about 2.5 ms, so it pays from about 120 such frames (4 s of
#: output); less than that is done in threads, as fast.
MIN_PIXELS = 120 * 480 * 480
#: Frames that may wait for the child, in the shared ring: at most this many, and no more than
#: RING_BYTES of them (but at least one).
RING_SLOTS = 4
RING_BYTES = 64 * 2**20
#: How long the parent waits for the child to say it has started, seconds (it takes about 0.3).
READY_WAIT_S = 60.0
#: How long the parent waits for the child to finish cleaning up after an abort, seconds.
ABORT_WAIT_S = 30.0


class EncoderUnavailable(Exception):
    """The encoding process could not start (its Python or this package is not at hand there);
    the caller encodes in its own process instead."""


def worthwhile(frames: int, width: int, height: int) -> bool:
    """Whether an output of ``frames`` frames of ``width`` × ``height`` is worth a second process:
    enough work (:data:`MIN_PIXELS`), a second core to run it on, and not inside a ``--jobs``
    worker (a daemon process, which may not start one; its siblings keep the cores busy anyway)."""
    if frames * width * height < MIN_PIXELS:
        return False               # before importing multiprocessing, which a short output never needs
    import multiprocessing

    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:                   # not Linux
        cores = os.cpu_count() or 1
    return cores >= 2 and not multiprocessing.current_process().daemon


class EncodingProcess:
    """A writer in a second process: :meth:`open` it like :func:`preview.output.registry.open_writer`, then
    :meth:`add` frames as GL drew them (smoothed there when a box is given), then :meth:`commit`;
    :meth:`abort` (or any exception in a ``with`` block) drops the output.

    Start it early: the process imports while the caller does its own start-up.
    ``target``, ``count`` and ``size`` read as a :class:`~preview.output.writer.Writer`'s do once
    :meth:`commit` has returned, and :meth:`summary` is the writer's.
    """

    def __init__(self):
        import secrets
        import socket
        import subprocess
        from multiprocessing.connection import Connection

        ours, theirs = socket.socketpair()
        # The frames travel through a shared file (in memory where /dev/shm is), unlinked from the
        # start so that nothing stays behind however either process ends; sized at the first frame.
        self._shared, self._no_ring = None, None
        self._shm = "/dev/shm" if os.path.isdir("/dev/shm") else tempfile.gettempdir()
        try:
            self._shared = tempfile.TemporaryFile(dir=self._shm)
        except OSError as exc:           # read-only, or no inode left: the socket carries the frames
            self._no_ring = exc
        # Its own Python, not multiprocessing's "spawn", which would run the caller's main
        # module again (a script without a __main__ guard would start over). Its own session
        # too: a Ctrl-C at the terminal reaches this process, which then aborts it.
        env = child_environment()
        try:
            fds = (theirs.fileno(), *([self._shared.fileno()] if self._shared is not None else []))
            # Its stderr is kept aside: it has nothing to say while it works (warnings and errors come
            # over the socket), and if it cannot start, its last line goes into one message.
            self._stderr = tempfile.TemporaryFile()
            self._tag = f"enc{secrets.token_hex(4)}"
            arguments = [str(theirs.fileno()), str(fds[1] if len(fds) > 1 else -1), self._tag]
            self._process = subprocess.Popen([sys.executable, "-m", "preview.output.process", *arguments],
                                             pass_fds=fds, env=env, start_new_session=True,
                                             stdin=subprocess.DEVNULL, stderr=self._stderr)
        finally:
            theirs.close()
        self._conn = Connection(ours.detach())
        self._ring = None            # (H, W, 3) uint8 views of the shared file's slots
        self._free: list[int] = []   # slots the child has read
        self._writer_class = None
        self._kept: set[str] = set()  # temporary files of the child's that it staged for this process
        self.target = None
        self.count = 0
        self.size = None

    def open(self, target: str, kind: str, **options) -> EncodingProcess:
        """Open the writer of ``kind`` in the child (:func:`preview.output.registry.open_writer`'s arguments)."""
        from preview.output.registry import writer_class

        self._writer_class = writer_class(kind, target)
        self.target = target
        ready = None
        try:
            if self._conn.poll(READY_WAIT_S):
                ready = self._conn.recv()             # sent once its imports are done
                self._conn.send(("open", kind, target, options))
        except (EOFError, OSError):
            pass
        if ready != ("ready",):
            if self._process.poll() is None:
                self._process.kill()
            raise EncoderUnavailable(f"the encoding process did not start ({self._stopped()})")
        return self

    def add(self, pixels: np.ndarray, box=None) -> None:
        """Send the next frame, (H, W, 3) uint8, to be smoothed inside ``box`` (None: as it is) and
        written; raises the child's error if it has had one. Waits while every slot of the ring is
        still unread (at most :data:`RING_BYTES` of frames, at least one, wait for the child)."""
        pixels = np.asarray(pixels, dtype=np.uint8)
        if self._ring is None:
            self._make_ring(pixels.shape)
        ringed = len(self._ring) and pixels.shape == self._ring.shape[1:]
        while self._conn.poll() or (ringed and not self._free):
            self._take(self._receive())
        if ringed:
            slot = self._free.pop()
            np.copyto(self._ring[slot], pixels)
            self._conn.send(("frame", slot, box))
        else:                        # no ring, or another size (the writer will say so): the socket
            pixels = np.ascontiguousarray(pixels)
            self._conn.send(("bytes", pixels.shape, box))
            self._conn.send_bytes(pixels.reshape(-1))        # flat: a memoryview counts the first axis
        self.count += 1

    def _make_ring(self, shape) -> None:
        import mmap

        nbytes = int(np.prod(shape))
        slots = max(1, min(RING_SLOTS, RING_BYTES // max(nbytes, 1)))
        try:
            if self._shared is None:
                raise self._no_ring
            # Reserved now: a full /dev/shm (Docker's is 64 MiB) would otherwise kill the process
            # with SIGBUS at the first write into a page it cannot hold. (Where the call is
            # missing, macOS, the file is only sized; its temporary directory is on disk.)
            reserve = getattr(os, "posix_fallocate", None)
            if reserve is not None:
                reserve(self._shared.fileno(), 0, slots * nbytes)
            else:
                self._shared.truncate(slots * nbytes)
            memory = mmap.mmap(self._shared.fileno(), slots * nbytes)
        except OSError as exc:
            from preview.files.oserror import describe
            from preview.log import warn

            warn(f"{self._shm}: cannot hold {slots * nbytes // 2**20 or 1} MiB of frames for the encoding process "
                 f"({describe(exc)}); sending them over its socket instead")
            self._ring = np.empty((0, *shape), dtype=np.uint8)      # no ring: every frame over the socket
            return
        self._ring = np.frombuffer(memory, dtype=np.uint8).reshape(slots, *shape)
        self._free = list(range(slots))
        self._conn.send(("ring", slots, tuple(shape)))

    def _take(self, reply) -> None:
        """Act on one message from the child: a slot read, a warning (passed on), its error (raised)."""
        if reply[0] == "free":
            self._free.append(reply[1])
        elif reply[0] == "warn":
            from preview.log import warn
            warn(reply[1])
        elif reply[0] == "error":
            raise reply[1]

    def commit(self) -> None:
        """Finish the output in the child and wait for it; raises what the child raised. A signal
        meanwhile waits until the child is done (:func:`preview.interrupt.committing`): once it
        has sent "commit", the child renames the output whatever this process does. Inside
        :func:`preview.files.atomic.staging` (a batch's job) the child stages the output instead, finished
        beside its target, and hands it to this process's staged outputs."""
        from preview import interrupt
        from preview.files.atomic import current_staging

        staging = current_staging()
        with interrupt.committing(self.target):
            try:
                self._conn.send(("commit", staging is not None))
                while True:
                    reply = self._receive()
                    if reply[0] == "done":
                        _, self.count, self.size, staged = reply
                        if staging is not None:
                            self._kept = staged.paths()    # this process's now: not the child's leftovers
                            staging.take(staged)
                        break
                    self._take(reply)
            except BaseException:
                self.abort()
                raise
            self._close()

    def abort(self) -> None:
        """Drop the output: the child removes its temporary files and exits. Never raises."""
        self._close()

    def summary(self, fps: float, loop: bool) -> str:
        """The writer's :meth:`~preview.output.writer.Writer.summary` of what the child wrote."""
        return self._writer_class.summary_of(self.count, self.size, fps, loop)

    def _receive(self):
        try:
            return self._conn.recv()
        except (EOFError, OSError):
            from preview.errors import OutputError
            raise OutputError(f"the encoding process stopped ({self._stopped()})", file=self.target) from None

    def _stopped(self) -> str:
        """How the child ended, for a message: its exit status and the last line it wrote."""
        try:
            code = self._process.wait(5)
        except Exception:  # noqa: BLE001  (still running: say so)
            code = None
        self._stderr.seek(0)
        lines = self._stderr.read().decode("utf-8", "replace").strip().splitlines()
        said = f": {lines[-1].strip()}" if lines else ""
        return ("still running" if code is None else f"exit status {code}") + said

    def _close(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        self._ring = None
        for file in ("_shared", "_stderr"):
            if getattr(self, file, None) is not None:
                getattr(self, file).close()
                setattr(self, file, None)
        if self._process is not None:
            try:
                self._process.wait(ABORT_WAIT_S)
            except Exception:  # noqa: BLE001  (stuck, or interrupted while waiting: it cannot clean up now)
                self._process.kill()
                self._process.wait()
                raise
            finally:
                self._process = None
                self._remove_leftovers()

    def _remove_leftovers(self) -> None:
        """What the child made and did not commit or remove (it died while writing: killed, out of
        memory): its hidden temporary file or directory beside the target, a pattern's frame parts."""
        from preview.files.atomic import remove_tagged

        if self.target is None:
            return
        target = self.target.rstrip(os.sep) or self.target
        for directory in {os.path.dirname(os.path.abspath(target)), os.path.dirname(os.path.realpath(target))}:
            remove_tagged(directory, self._tag, keep=self._kept)

    def __enter__(self):
        return self

    def __exit__(self, kind, value, traceback):
        if kind is None:
            self.commit()
        else:
            self.abort()

    def __del__(self):
        try:
            self._close()
        except Exception:  # noqa: BLE001  (interpreter shutdown)
            pass


def _serve(conn, shared_fd: int) -> None:
    """The child: open the writer, smooth and add each frame, commit; abort on end-of-file."""
    import mmap

    from preview.files import atomic as swap
    from preview.files.atomic import Staged
    from preview.output.registry import open_writer
    from preview.render.antialias import smooth_edges

    writer, failed, ring = None, False, None
    _forward_warnings(conn)
    try:
        conn.send(("ready",))
        while True:
            message = conn.recv()
            if message[0] == "open":
                _, kind, target, options = message
                try:
                    writer = open_writer(target, kind, **options)
                except BaseException as exc:  # noqa: BLE001  (handed to the parent)
                    _send_error(conn, exc)
                    failed = True
            elif message[0] == "ring":
                _, slots, shape = message
                nbytes = slots * int(np.prod(shape))
                ring = np.frombuffer(mmap.mmap(shared_fd, nbytes), dtype=np.uint8).reshape(slots, *shape)
            elif message[0] in ("frame", "bytes"):
                if message[0] == "frame":
                    _, slot, box = message
                    pixels = ring[slot].copy()              # a new array each frame: a writer may keep it
                    conn.send(("free", slot))
                else:
                    _, shape, box = message
                    pixels = np.empty(shape, dtype=np.uint8)
                    conn.recv_bytes_into(pixels.reshape(-1))   # a flat view: the size is counted in items
                if failed:
                    continue
                try:
                    if box is not None:
                        smooth_edges(pixels, box, out=pixels)
                    writer.add(pixels)
                except BaseException as exc:  # noqa: BLE001
                    writer.abort()
                    _send_error(conn, exc)
                    failed = True
            elif message[0] == "commit":
                _, staging = message
                if not failed:
                    staged = Staged() if staging else None      # the parent's, once it has them
                    try:
                        with swap.staging(staged):
                            writer.commit()
                    except BaseException as exc:  # noqa: BLE001
                        _send_error(conn, exc)
                    else:
                        conn.send(("done", writer.count, writer.size, staged))
                return
    except (EOFError, OSError):       # the parent closed the pipe (an abort) or is gone
        if writer is not None:
            writer.abort()
    finally:
        conn.close()


def _forward_warnings(conn) -> None:
    """Send the child's library warnings (the ``preview`` logger) to the parent, which reports
    them as its own: the user sees them as the command's, in order with its other output."""
    import logging

    from preview.log import logger

    class Forward(logging.Handler):
        def emit(self, record):
            conn.send(("warn", record.getMessage()))

    logger.addHandler(Forward(logging.WARNING))
    logger.propagate = False


def _send_error(conn, exc: BaseException) -> None:
    """Send ``exc`` to the parent, as itself if it pickles, else as a RuntimeError saying what it was."""
    try:
        conn.send(("error", exc))
    except Exception:  # noqa: BLE001  (an exception that does not pickle)
        conn.send(("error", RuntimeError(f"{type(exc).__name__}: {exc}")))


def write_drawn(drawn, process: EncodingProcess) -> int:
    """Send every ``(pixels, box)`` of ``drawn`` to ``process`` and commit; on any failure or
    interrupt, abort and re-raise (an OSError as one line naming the output), as
    :func:`preview.output.registry.write_frames` does. Returns the frames written."""
    from preview.output.registry import write_through

    return write_through(drawn, lambda item: process.add(*item), process)


if __name__ == "__main__":          # the child: python -m preview.output.process SOCKET_FD SHARED_FD TAG
    from preview.interrupt import SIGNALS

    for _signal in SIGNALS:
        signal.signal(_signal, signal.SIG_IGN)
    from multiprocessing.connection import Connection

    from preview.files.atomic import tag_temporaries

    tag_temporaries(sys.argv[3])
    keep_freed_memory()

    _serve(Connection(int(sys.argv[1])), int(sys.argv[2]))
    leave()
