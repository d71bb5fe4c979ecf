"""Smoothing and encoding in a second process, while the first one draws: both cores busy without a shared GIL.

    frames as GL drew them (pixels, edge box) ──EncodingProcess.add──▶ pipe
        ──second process: smooth_edges → WRITERS[kind].add … commit──▶ the output file(s)

Why a process: on two cores a command's frame is drawing (the main thread and
llvmpipe's), smoothing its edges and encoding it. As threads of one process
the three share one GIL; each hands it over thousands of times a frame (every
numpy call on a few thousand edge pixels), which costs more CPU than it
saves: measured in one process, drawing and smoothing together took 4.9 ms of
CPU a frame against 2.3 + 1.4 ms apart. In its own process the smoothing and
the writer run beside the drawing with nothing shared but a pipe.

Only for outputs that stream (GIF, PNG frames, MP4: the writer keeps no
frames), and only for motions long enough to repay starting a Python
(:data:`MIN_FRAMES`); :func:`preview.write.write_frames` does the rest in
threads of one process.

The protocol, over one :func:`multiprocessing.Pipe`: the parent sends
``("open", kind, target, options)``, then per frame ``("frame", shape,
box)`` followed by the pixels as raw bytes, then ``("commit",)``; the child
answers ``("done", count, size)`` or ``("error", exception)``. An error in the
child is sent when it happens; the child then reads and drops frames until
the parent, which looks before every frame, stops. To abort, the parent just
closes its end: the child, reading end-of-file (also when the parent was
killed), aborts its writer (its temporary files go) and exits. The child
ignores SIGINT and SIGTERM: an interrupt is the parent's to handle, and a
Ctrl-C that reaches the whole process group must not kill the child before
it has cleaned up.
"""

from __future__ import annotations

import multiprocessing
import os
import signal

import numpy as np

#: Fewest frames an output needs before it is encoded in a second process: starting one (a
#: Python, numpy, Pillow) costs about 0.3 s of CPU, on the core the start-up leaves idle.
MIN_FRAMES = 48
#: How long the parent waits for the child to finish cleaning up after an abort, seconds.
ABORT_WAIT_S = 30.0


def worthwhile(frames: int) -> bool:
    """Whether an output of ``frames`` frames is worth a second process: long enough
    (:data:`MIN_FRAMES`), a second core to run it on, and not inside a ``--jobs`` worker (a
    daemon process, which may not start one; its siblings keep the cores busy anyway)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:                   # not Linux
        cores = os.cpu_count() or 1
    return frames >= MIN_FRAMES and cores >= 2 and not multiprocessing.current_process().daemon


class EncodingProcess:
    """A writer in a second process: :meth:`open` it like :func:`preview.write.open_writer`, then
    :meth:`add` frames as GL drew them (smoothed there when a box is given), then :meth:`commit`;
    :meth:`abort` (or any exception in a ``with`` block) drops the output.

    Start it early: the process imports while the caller does its own start-up.
    ``target``, ``count`` and ``size`` read as a :class:`~preview.writer.Writer`'s do once
    :meth:`commit` has returned, and :meth:`summary` is the writer's.
    """

    def __init__(self):
        context = multiprocessing.get_context("spawn")      # no fork of a process that holds GL threads
        self._conn, child = context.Pipe()
        self._process = context.Process(target=_serve, args=(child,), name="mot-preview-encode", daemon=False)
        self._process.start()
        child.close()
        self._writer_class = None
        self.target = None
        self.count = 0
        self.size = None

    def open(self, target: str, kind: str, **options) -> EncodingProcess:
        """Open the writer of ``kind`` in the child (:func:`preview.write.open_writer`'s arguments)."""
        from .write import writer_class

        self._writer_class = writer_class(kind, target)
        self.target = target
        self._conn.send(("open", kind, target, options))
        return self

    def add(self, pixels: np.ndarray, box=None) -> None:
        """Send the next frame, (H, W, 3) uint8, to be smoothed inside ``box`` (None: as it is) and
        written; raises the child's error if it has had one."""
        self._raise_sent_error()
        pixels = np.ascontiguousarray(pixels, dtype=np.uint8)
        self._conn.send(("frame", pixels.shape, box))
        self._conn.send_bytes(pixels.reshape(-1))            # flat: a memoryview counts the first axis
        self.count += 1

    def commit(self) -> None:
        """Finish the output in the child and wait for it; raises what the child raised."""
        try:
            self._conn.send(("commit",))
            while True:
                reply = self._receive()
                if reply[0] == "done":
                    _, self.count, self.size = reply
                    break
                if reply[0] == "error":
                    raise reply[1]
        except BaseException:
            self.abort()
            raise
        self._close()

    def abort(self) -> None:
        """Drop the output: the child removes its temporary files and exits. Never raises."""
        self._close()

    def summary(self, fps: float, loop: bool) -> str:
        """The writer's :meth:`~preview.writer.Writer.summary` of what the child wrote."""
        writer = self._writer_class.__new__(self._writer_class)
        writer.target, writer.count, writer.size = self.target, self.count, self.size
        return writer.summary(fps, loop)

    def _raise_sent_error(self) -> None:
        if self._conn.poll():
            reply = self._receive()
            if reply[0] == "error":
                raise reply[1]

    def _receive(self):
        try:
            return self._conn.recv()
        except (EOFError, OSError):
            code = self._process.exitcode if not self._process.is_alive() else None
            from .errors import OutputError
            raise OutputError(f"the encoding process stopped (exit status {code})", file=self.target) from None

    def _close(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        if self._process is not None:
            self._process.join(ABORT_WAIT_S)
            if self._process.is_alive():      # stuck: it cannot clean up now
                self._process.kill()
                self._process.join()
            self._process.close()
            self._process = None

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


def _serve(conn) -> None:
    """The child: open the writer, smooth and add each frame, commit; abort on end-of-file."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    from .render.antialias import smooth_edges
    from .write import open_writer

    writer, failed = None, False
    try:
        while True:
            message = conn.recv()
            if message[0] == "open":
                _, kind, target, options = message
                try:
                    writer = open_writer(target, kind, **options)
                except BaseException as exc:  # noqa: BLE001  (handed to the parent)
                    failed = _send_error(conn, exc)
            elif message[0] == "frame":
                _, shape, box = message
                pixels = np.empty(shape, dtype=np.uint8)   # a new array each frame: a writer may keep it
                conn.recv_bytes_into(pixels.reshape(-1))       # a flat view: the size is counted in items
                if failed:
                    continue
                try:
                    if box is not None:
                        smooth_edges(pixels, box, out=pixels)
                    writer.add(pixels)
                except BaseException as exc:  # noqa: BLE001
                    writer.abort()
                    failed = _send_error(conn, exc)
            elif message[0] == "commit":
                if not failed:
                    try:
                        writer.commit()
                    except BaseException as exc:  # noqa: BLE001
                        failed = _send_error(conn, exc)
                    else:
                        conn.send(("done", writer.count, writer.size))
                return
    except (EOFError, OSError):       # the parent closed the pipe (an abort) or is gone
        if writer is not None:
            writer.abort()
    finally:
        conn.close()


def _send_error(conn, exc: BaseException) -> bool:
    """Send ``exc`` to the parent, as itself if it pickles, else as a RuntimeError saying what it was."""
    try:
        conn.send(("error", exc))
    except Exception:  # noqa: BLE001  (an exception that does not pickle)
        conn.send(("error", RuntimeError(f"{type(exc).__name__}: {exc}")))
    return True


def write_drawn(drawn, process: EncodingProcess) -> int:
    """Send every ``(pixels, box)`` of ``drawn`` to ``process`` and commit; on any failure or
    interrupt, abort and re-raise (an OSError as one line naming the output), as
    :func:`preview.write.write_frames` does. Returns the frames written."""
    from . import interrupt
    from .oserror import output_error

    try:
        for pixels, box in drawn:
            interrupt.check()
            process.add(pixels, box)
        process.commit()
    except OSError as exc:
        process.abort()
        raise output_error(exc, process.target) from None
    except BaseException:
        process.abort()
        raise
    return process.count
