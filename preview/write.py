"""Write rendered frames: animated GIF, APNG, WebP, MP4, numbered PNGs or a contact sheet.

    pixels (H, W, 3) uint8, one frame at a time ──WRITERS[kind]──▶ .gif / .png / .apng / .webp / .mp4

Every output kind is a :class:`~preview.writer.Writer` (frames in order, then
``commit()`` or ``abort()``): GIF and PNG frames here, MP4 in :mod:`preview.mp4`
and WebP in :mod:`preview.webp` (both through ffmpeg, :mod:`preview.ffmpeg`),
APNG in :mod:`preview.animation`, the contact sheet in
:mod:`preview.sheet`, all found in one table, :data:`WRITERS`, whose class attributes tell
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
frame is written: output goes through :func:`preview.swap.atomic_output` (a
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

from . import interrupt
from .animation import ApngWriter
from .errors import OutputError
from .log import warn
from .mp4 import Mp4Writer, even_size  # noqa: F401  (importable from here, as before)
from .oserror import output_error
from .sheet import MAX_SHEET_TILES, SheetWriter, sheet_layout  # noqa: F401
from .swap import AtomicOutput, atomic_output, carry_over, current_staging, fsync_directory, remove_on_commit
from .webp import WebpWriter
from .writer import MAX_BUFFERED_BYTES, Writer  # noqa: F401

GIF_PALETTE_SIZE = 255  # one index left free so a future transparent colour fits


def gif_delay_cs(index: int, fps: float) -> int:
    """GIF delay of frame ``index`` in whole centiseconds, keeping the running sum on ``n / fps``.

    GIF cannot store 33.3 ms; 30 frames/s becomes 3, 4, 3 cs (average 33.3 ms).
    Each delay is at least 2 cs: browsers slow smaller ones down to 10 cs.
    """
    return max(round((index + 1) * 100.0 / fps) - round(index * 100.0 / fps), 2)


def gif_delays_cs(n_frames: int, fps: float) -> list[int]:
    """:func:`gif_delay_cs` of frames 0 … n_frames − 1."""
    return [gif_delay_cs(i, fps) for i in range(n_frames)]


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


def make_output_directory(directory: str) -> None:
    """Create output directory ``directory`` (an existing one is fine) inside a parent that exists;
    an OutputError naming it when the parent is missing or the directory cannot be made."""
    parent = os.path.dirname(os.path.abspath(directory.rstrip(os.sep)))
    if not os.path.isdir(parent):
        raise OutputError(f"the directory {parent} does not exist", file=directory)
    try:
        os.makedirs(directory, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the directory: {exc.strerror or exc}", file=directory) from None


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


def write_bytes_atomically(target: str, data: bytes) -> None:
    """Write ``data`` to ``target`` all at once (:func:`preview.swap.atomic_output`): a temporary file
    beside it, flushed and renamed into place. On any failure the temporary file is removed, ``target``
    is left as it was and an OSError becomes an OutputError naming ``target``.
    """
    try:
        with atomic_output(target, suffix=os.path.splitext(target)[1]) as tmp:
            with open(tmp, "wb") as fh:
                fh.write(data)
    except OSError as exc:
        raise output_error(exc, target) from None


# --------------------------------------------------------------------------
# Writers: open with the target, add frames in order, then commit() or abort().


class GifWriter(Writer):
    """Streams frames into an animated GIF with one palette for the whole animation.

    ``palette_frames``: a few representative frames (e.g. spread over the
    motion) from which the global palette is chosen once; every frame is then
    mapped to it without dithering (the figure has a handful of flat colours,
    dithering would only add noise and size). Only the rectangle that changed
    since the previous frame is stored.
    """

    kind, extension, loops, palette_samples = "gif", ".gif", True, 8

    def __init__(self, target: str, fps: float, loop: bool, palette_frames: list[np.ndarray]):
        from PIL import Image

        self.target = target
        self.fps = fps
        self.loop = loop
        stacked = np.concatenate([np.asarray(f, np.uint8) for f in palette_frames], axis=0)
        self._palette = Image.fromarray(stacked).quantize(
            colors=GIF_PALETTE_SIZE, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
        self._previous: np.ndarray | None = None
        # The temporary file is made by the first add(), inside write_frames'
        # clean-up, so an interrupt can never leave it behind.
        self._output: AtomicOutput | None = None
        self._fh = None

    @classmethod
    def open(cls, target, kind, *, fps, loop, palette_frames=None, **_):
        return cls(target, fps, loop, palette_frames or [])

    @property
    def _tmp(self) -> str | None:
        """The temporary file being written (None before the first frame)."""
        return self._output.path if self._output is not None else None

    def _quantize(self, frame: np.ndarray):
        from PIL import Image

        return Image.fromarray(frame).quantize(palette=self._palette, dither=Image.Dither.NONE)

    def _add(self, frame: np.ndarray) -> None:
        from PIL import GifImagePlugin

        height, width = frame.shape[:2]
        delay_cs = gif_delay_cs(self.count, self.fps)
        if self._fh is None:
            image = self._quantize(frame)
            self._output = atomic_output(self.target, suffix=".gif")
            self._fh = self._output.own(open(self._output.path, "wb"))
            info = {"loop": 0} if self.loop else {}
            header, _ = GifImagePlugin.getheader(image, info=info)
            self._fh.write(b"".join(header))
            box = (0, 0, width, height)
            self._previous = np.empty_like(frame)
        else:
            # Only the rectangle whose colours changed is quantized and stored: each pixel maps to
            # the palette on its own, so the pixels outside it would map as they did before.
            changed = np.not_equal(frame, self._previous).reshape(height, 3 * width)
            rows = np.flatnonzero(changed.any(axis=1))
            if len(rows) == 0:  # identical frame: still needs its own delay
                box = (0, 0, 1, 1)
            else:
                cols = np.flatnonzero(changed[rows[0]:rows[-1] + 1].any(axis=0)) // 3
                box = (int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1)
            del changed
            image = self._quantize(np.ascontiguousarray(frame[box[1]:box[3], box[0]:box[2]]))
        np.copyto(self._previous, frame)           # a copy: the caller may reuse its array
        # Disposal 1: leave the frame in place, the next one draws only what changed over it.
        chunks = GifImagePlugin.getdata(image, offset=box[:2], duration=delay_cs * 10, disposal=1)
        self._fh.write(b"".join(chunks))

    def _commit(self) -> None:
        self._fh.write(b";")  # GIF trailer
        self._fh = None
        self._output.commit()

    def _abort(self) -> None:
        self._fh = None
        if self._output is not None:
            self._output.abort()


class PngWriter(Writer):
    """Numbered PNGs into a directory (``frame_0000.png`` …) or after a ``%04d`` pattern, or
    (``kind="png"``) one still picture.

    A directory is written whole beside its final place and swapped in with one
    rename (:func:`preview.swap.atomic_output`, as a golden set is): a reader
    sees the earlier frames or the new ones, never a mix, and a failed run
    leaves the earlier directory as it was. What else it held (notes, another
    program's files) is carried over; frames of an earlier, longer run past this
    run's last are not, and a warning says so. A pattern's frames live among
    other files, so each frame goes to a temporary file beside its final name,
    and all are renamed into place, as one commit, once the last one is written.
    """

    kind, extension = "png-dir", ""

    def __init__(self, target: str, kind: str, first_number: int = 0):
        self.target = target
        self.first_number = first_number
        self.directory = kind == "png-dir"
        self._output: AtomicOutput | None = None   # the directory being written (png-dir)
        self.pattern = os.path.join(target, "frame_%04d.png") if self.directory else target
        self.single = kind == "png"
        if self.single:
            self.max_frames = 1
        self._pending: list[AtomicOutput] = []

    @classmethod
    def open(cls, target, kind, *, first_number=0, **_):
        return cls(target, kind, first_number)

    def name(self, i: int) -> str:
        return self.pattern if self.single else self.pattern % (self.first_number + i)

    @classmethod
    def _too_many(cls) -> str:
        return "one .png holds one frame; use a directory or a %04d pattern for several"

    def _add(self, frame: np.ndarray) -> None:
        from .png import encode_png

        # Unfiltered, zlib level 1 (preview.png): a third of Pillow's time, and no larger for flat figures.
        data = encode_png(frame)
        if self.directory:
            if self._output is None:      # made by the first add(), inside write_frames' clean-up
                self._output = atomic_output(self.target, directory=True, fsync=False)
            path = os.path.join(self._output.path, os.path.basename(self.name(self.count)))
        else:
            # One fsync a frame would cost more than encoding it; the directory is flushed once, at the end.
            output = atomic_output(self.name(self.count), suffix=".png", fsync=False)
            self._pending.append(output)
            path = output.path
        with open(path, "wb") as fh:
            fh.write(data)

    def _commit(self) -> None:
        stale = self._stale(self.target if self.directory else os.path.dirname(os.path.abspath(self.pattern)))
        if self.directory:
            numbered = self._numbered()

            def replaced(entry) -> bool:       # this run's frames and those past its last: not carried over
                number = numbered(entry)
                return number is not None and number >= self.first_number
            carry_over(self.target, self._output.path, replaced)
            fsync_directory(self._output.path)
            self._output.commit()
            fsync_directory(os.path.dirname(os.path.realpath(self.target)))
        else:
            for output in self._pending:
                output.commit()
            self._pending = []
            for _, path in stale:
                remove_on_commit(path)      # with the new frames: in a batch, once every output is in
            directories = {os.path.dirname(os.path.abspath(self.name(i))) for i in {0, self.count - 1}}
            for directory in directories:
                fsync_directory(directory)
        if stale:
            numbers = sorted(n for n, _ in stale)
            frames = (f"{len(stale)} frames of an earlier, longer run "
                      f"({os.path.basename(self.name(numbers[0] - self.first_number))} … "
                      f"{os.path.basename(self.name(numbers[-1] - self.first_number))})")
            if current_staging() is None:
                warn(f"{self.target}: removed {frames}")
            else:                 # a batch's job: nothing is in place, or removed, until the batch is done
                warn(f"{self.target}: {frames} go once the batch's outputs are in place")

    def _numbered(self):
        """A function of an :class:`os.DirEntry`: the frame number when the entry is a file named
        exactly as this writer names a frame, else None."""
        pattern = os.path.basename(self.pattern)
        match = re.search(r"%0?\d*d", pattern)
        number = re.compile(re.escape(pattern[:match.start()]) + r"(\d+)" + re.escape(pattern[match.end():]))

        def numbered(entry) -> int | None:
            found = number.fullmatch(entry.name)
            if found and pattern % int(found.group(1)) == entry.name and entry.is_file(follow_symlinks=False):
                return int(found.group(1))
            return None
        return numbered

    def _stale(self, directory: str) -> list[tuple[int, str]]:
        """(number, path) of the frames an earlier, longer run left in ``directory`` under this
        writer's names, past this run's last: a sequence must not go on with another motion's
        frames. Only files named exactly as this writer names a frame count."""
        if self.single or not os.path.isdir(directory):
            return []
        numbered, last = self._numbered(), self.first_number + self.count - 1
        with os.scandir(directory) as entries:
            return [(n, entry.path) for entry in entries if (n := numbered(entry)) is not None and n > last]

    def _abort(self) -> None:
        for output in self._pending:
            output.abort()
        self._pending = []
        if self._output is not None:
            self._output.abort()


class PngPatternWriter(PngWriter):
    """Numbered PNGs named after a ``%04d`` pattern (``out_%04d.png``)."""

    kind, extension = "png-pattern", "_%04d.png"

    def __init__(self, target: str, kind: str = "png-pattern", first_number: int = 0):
        super().__init__(target, kind, first_number)


class StillPngWriter(PngWriter):
    """One still picture (``still.png``): the motion must show one frame."""

    kind, extension, max_frames = "png", ".png", 1

    def __init__(self, target: str, kind: str = "png", first_number: int = 0):
        super().__init__(target, kind, first_number)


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
    :class:`preview.encoder.EncodingProcess`). Returns the frames written."""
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
