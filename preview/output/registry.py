"""Write rendered frames: animated GIF, APNG, WebP, MP4, numbered PNGs or a contact sheet.

    pixels (H, W, 3) uint8, one frame at a time ──WRITERS[kind]──▶ .gif / .png / .apng / .webp / .mp4

Every output kind is a :class:`~preview.output.writer.Writer` (frames in order, then
``commit()`` or ``abort()``): GIF and PNG frames here, MP4 in :mod:`preview.output.mp4`
and WebP in :mod:`preview.output.webp` (both through ffmpeg, :mod:`preview.output.ffmpeg`),
APNG in :mod:`preview.output.apng`, the contact sheet in
:mod:`preview.output.sheet`, all found in one table, :data:`WRITERS`, whose class attributes tell
the command line what the kind needs (a palette, the loop flag, an even
size) and what it holds (:meth:`Writer.held_bytes`). GIF, MP4, WebP and PNG
frames are streamed: the writer never holds more than the frame in hand (the
GIF writer keeps one palettized frame to compute what changed; ffmpeg encodes
MP4 and WebP from a pipe), so memory does not grow with the motion's length.
Pillow builds an APNG from all its frames at once, so that writer keeps
every frame (as Pillow images, W·H·4 bytes each, which Pillow's APNG writer
copies once more); a contact sheet holds its own picture.
Both are refused before rendering by :func:`check_output_fits` beyond
:data:`MAX_BUFFERED_BYTES`. Nothing appears at the target path until the last
frame is written: output goes through :func:`preview.files.atomic.atomic_output` (a
temporary file beside the target, renamed into place on success, removed on
any failure or interrupt).
"""

from __future__ import annotations

import os
import queue
import re
import threading
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from preview import interrupt
from preview.errors import OutputError
from preview.files.oserror import output_error
from preview.output.apng import ApngWriter
from preview.output.gif import GifWriter
from preview.output.mp4 import Mp4Writer
from preview.output.png import PngPatternWriter, PngWriter, StillPngWriter
from preview.output.sheet import SheetWriter
from preview.output.webp import WebpWriter
from preview.output.writer import Writer

# --------------------------------------------------------------------------
# Output paths


def output_kind(target: str, format: str | None = None) -> str:
    """The writer a target needs, one of :data:`FORMATS`; ``format`` (``--format``) overrides.

    ``"gif"``, ``"apng"`` (``.apng``, or ``.png`` with ``format="apng"``),
    ``"webp"``, ``"mp4"``, ``"png-dir"`` (a directory), ``"png-pattern"``
    (``out_%04d.png``) or ``"png"`` (one still picture).
    """
    if format:
        if format not in FORMATS:
            raise OutputError(f"unknown output format {format!r}; expected one of {', '.join(FORMATS)}",
                              file=target)
        return format
    if target.endswith(os.sep) or os.path.isdir(target):
        return "png-dir"
    suffix = Path(target).suffix.lower()
    if suffix in (".gif", ".webp", ".mp4", ".apng"):
        return suffix[1:]
    if suffix == ".png":
        return "png-pattern" if re.search(r"%0?\d*d", target) else "png"
    raise OutputError(f"cannot tell the output format from the extension {suffix or '(none)'!r}; "
                      "expected .gif, .apng, .webp, .mp4, .png, a %04d pattern or a directory", file=target)



def check_output_path(target: str, kind: str, inputs: Iterable[str] = ()) -> None:
    """Refuse, before any rendering, an output that cannot be written or would overwrite an input."""
    directory = target if kind == "png-dir" else os.path.dirname(os.path.abspath(target))
    if kind == "png-dir":
        parent = os.path.dirname(os.path.abspath(target.rstrip(os.sep)))
        if not os.path.isdir(target) and not os.path.isdir(parent):
            raise OutputError(f"the directory {parent} does not exist", file=target)
        directory = target if os.path.isdir(target) else parent
    elif os.path.isdir(target):
        raise OutputError("is a directory; expected a file name", file=target)
    if not os.path.isdir(directory):
        raise OutputError(f"the directory {directory} does not exist", file=target)
    if not os.access(directory, os.W_OK | os.X_OK):
        raise OutputError(f"cannot write in {directory}: permission denied", file=target)
    real = os.path.realpath(target)
    for path in inputs:
        if path and os.path.realpath(path) == real:
            raise OutputError("is one of the input files; refusing to overwrite it", file=target)




#: The writer of each output kind: the one table the command line, batches and the checks
#: below look up. Keys are the ``--format`` choices and ``"sheet"`` (``--sheet N``).
WRITERS: dict[str, type[Writer]] = {cls.kind: cls for cls in (
    GifWriter, PngWriter, PngPatternWriter, StillPngWriter, ApngWriter, WebpWriter, Mp4Writer, SheetWriter)}

#: Output kinds (the ``--format`` choices) and the extension each writes when a batch names the
#: files itself (``out/<stem><extension>``; a directory for png-dir).
FORMATS = {kind: cls.extension for kind, cls in WRITERS.items() if kind != "sheet"}


def writer_class(kind: str, target: str = "") -> type[Writer]:
    """:data:`WRITERS`\\ [kind]; an OutputError naming ``target`` for a kind there is none of."""
    try:
        return WRITERS[kind]
    except KeyError:
        raise OutputError(f"unknown output format {kind!r}; expected one of {', '.join(FORMATS)}",
                          file=target) from None


def check_output_fits(kind: str, width: int, height: int, frames: int, target: str) -> None:
    """Refuse, before rendering, an output of ``frames`` frames of width × height pixels that its kind
    cannot take: more frames than it holds (:attr:`Writer.max_frames`: one for a still PNG), or more
    than :data:`MAX_BUFFERED_BYTES` kept in memory until it is written (:meth:`Writer.held_bytes`:
    every frame for APNG, which Pillow encodes in one go, the whole picture for a contact
    sheet, nothing for the streamed GIF, MP4, WebP and PNG). One OutputError naming ``target``, what it
    would take and what to do instead."""
    writer_class(kind, target).check_fits(width, height, frames, target)


def open_writer(target: str, kind: str, *, fps: float, loop: bool, palette_frames=None, first_number: int = 0,
                labels: list[str] | None = None) -> Writer:
    """The writer for an output kind from :func:`output_kind` (or ``"sheet"`` with ``labels``).

    ``fps``: output frames per second; ``loop``: animations loop forever
    (GIF, WebP, APNG); ``palette_frames``: a few frames to choose the GIF
    palette from; ``first_number``: of numbered PNGs. Every writer has
    ``add(frame)``, ``commit()`` and ``abort()`` (see :class:`Writer` and :func:`write_frames`).
    """
    return writer_class(kind, target).open(target, kind, fps=fps, loop=loop, palette_frames=palette_frames,
                                            first_number=first_number, labels=labels)


_END = object()
#: Most bytes of frames waiting for the encoding thread (:func:`write_frames`), but at least one
#: frame: 4 frames of 480 × 480 wait, one of 4096 × 4096 or 8192 × 8192 (192 MiB).
QUEUE_BYTES = 64 * 2**20


def write_through(items: Iterable, add, writer) -> int:
    """``add(item)`` for every item in order, then ``writer.commit()``; on any failure or
    interrupt, ``writer.abort()`` and re-raise, an OSError as one line naming the output.
    ``writer``: anything with ``commit``, ``abort``, ``target`` and ``count`` (a :class:`Writer`,
    :class:`preview.output.process.EncodingProcess`). Returns the frames written."""
    try:
        for item in items:
            interrupt.check()
            add(item)
        writer.commit()
    except OSError as exc:
        writer.abort()
        raise output_error(exc, writer.target) from None
    except BaseException:
        writer.abort()
        raise
    return writer.count


def write_frames(frames: Iterable[np.ndarray], writer: Writer, *, background: bool = True,
                 queue_size: int = 4) -> int:
    """Feed every frame to ``writer`` and commit; on any failure or interrupt, abort and re-raise.

    With ``background`` (the default) encoding runs in a second thread while
    the next frame renders: zlib, LZW and Pillow's quantizer release the GIL,
    so on two cores encoding mostly hides behind rendering. At most
    ``queue_size`` frames wait, and no more than :data:`QUEUE_BYTES` of them
    (counted on the first frame), so memory stays flat in the frame count and
    a huge picture does not wait four times over.
    """
    if not background:
        return write_through(frames, writer.add, writer)

    pending: queue.Queue | None = None
    worker: threading.Thread | None = None
    failure: list[BaseException] = []
    stop = threading.Event()

    def encode():
        while True:
            # A timeout, not a bare get(): an interrupt that lands inside the main thread's put()
            # can leave the queue's condition with a waiter it has already woken, and a later
            # notify (the _END) would then wake nobody. Looking at ``stop`` now and then cannot hang.
            try:
                frame = pending.get(timeout=0.1)
            except queue.Empty:
                if stop.is_set():
                    return
                continue
            if frame is _END:
                return
            if stop.is_set():
                continue  # drain without work after a failure
            try:
                writer.add(frame)
            except BaseException as exc:  # handed to the main thread
                failure.append(exc)
                stop.set()

    try:
        for frame in frames:
            interrupt.check()
            if pending is None:         # the first frame says how many can wait
                depth = max(1, min(queue_size, QUEUE_BYTES // max(np.asarray(frame).nbytes, 1)))
                pending = queue.Queue(maxsize=depth)
                worker = threading.Thread(target=encode, name="mot-preview-encode", daemon=True)
                worker.start()
            if stop.is_set():
                break
            pending.put(frame)
        if worker is not None:
            pending.put(_END)
            worker.join()
        if failure:
            raise failure[0]
        writer.commit()
    except BaseException as exc:
        stop.set()
        if worker is not None and worker.is_alive():
            try:
                pending.put_nowait(_END)     # wakes it at once; else it sees ``stop`` within 0.1 s
            except queue.Full:
                pass
            worker.join()
        writer.abort()
        if isinstance(exc, OSError):   # a full disk midway: one line naming the output, not the input
            raise output_error(exc, writer.target) from None
        raise
    return writer.count
