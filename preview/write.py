"""Write rendered frames: animated GIF, APNG, WebP, MP4, numbered PNGs or a contact sheet.

    pixels (H, W, 3) uint8, one frame at a time ──WRITERS[kind]──▶ .gif / .png / .apng / .webp / .mp4

Every output kind is a :class:`Writer` (frames in order, then ``commit()`` or
``abort()``), found in one table, :data:`WRITERS`, whose class attributes tell
the command line what the kind needs (a palette, the loop flag, an even
size) and what it holds (:meth:`Writer.held_bytes`). GIF, MP4 and PNG frames
are streamed: the writer never holds more than the frame in hand (the GIF
writer keeps one palettized frame to compute what changed; ffmpeg encodes MP4
from a pipe), so memory does not grow with the motion's length. Pillow
builds an animated WebP or APNG from all its frames at once, so those two
writers keep every frame (as Pillow images, W·H·4 bytes each, and Pillow's
APNG writer copies them once more); a contact sheet holds its own picture.
Both are refused before rendering by :func:`check_output_fits` beyond
:data:`MAX_BUFFERED_BYTES`. Nothing appears at the target path until the last
frame is written: output goes through :func:`preview.swap.atomic_output` (a
temporary file beside the target, renamed into place on success, removed on
any failure or interrupt).
"""

from __future__ import annotations

import math
import os
import queue
import re
import threading
from collections.abc import Iterable
from pathlib import Path
from typing import ClassVar

import numpy as np

from .errors import OutputError
from .oserror import output_error
from .swap import AtomicOutput, atomic_output, fsync_directory

GIF_PALETTE_SIZE = 255  # one index left free so a future transparent colour fits

#: Most bytes an output may keep in memory until it is written (WebP and APNG frames, a contact sheet).
MAX_BUFFERED_BYTES = 2 * 1024**3
#: Most tiles a contact sheet holds.
MAX_SHEET_TILES = 400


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


def even_size(width: int, height: int) -> tuple[int, int]:
    """The picture size an H.264 yuv420p video can hold: each side rounded up to even (pixels)."""
    return width + width % 2, height + height % 2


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


class Writer:
    """What every output kind does, and what :func:`write_frames` (or a ``with`` block) relies on.

    ``add(frame)`` takes the frames in order, each (H, W, 3) uint8, all of the
    first one's size; ``commit()`` finishes the output and puts it in place;
    ``abort()`` drops it, leaving the target as it was (it never raises).
    ``with writer:`` commits on leaving normally and aborts on any exception.
    ``target`` is the output's path, ``count`` the frames taken, ``size`` the
    first frame's (width, height) in pixels.

    The checks every kind shares live here, so they read the same everywhere:
    a frame of another size, more frames than the kind holds
    (:attr:`max_frames`) and an output without frames ("no frames to write")
    are :class:`~preview.errors.OutputError` naming the target. A subclass
    writes ``_add``, ``_commit`` and ``_abort``, and says in class attributes
    what the command line needs to know (see :data:`WRITERS`).
    """

    #: The ``--format`` name (:data:`WRITERS` key); ``""`` for one that is not a ``--format`` choice.
    kind: ClassVar[str] = ""
    #: What a batch adds to a motion's stem (``out/<stem><extension>``; "" a directory).
    extension: ClassVar[str] = ""
    #: Whether ``--loop`` / ``--no-loop`` and the motion's loop flag apply.
    loops: ClassVar[bool] = False
    #: How many frames (spread over the motion) the writer wants before the first ``add``, to
    #: choose a palette from (``palette_frames``); 0: none.
    palette_samples: ClassVar[int] = 0
    #: Bytes a pixel of every frame taken stays in memory until ``commit`` (0: streamed, the
    #: writer holds frame-sized buffers only), and bytes a pixel of one frame the final encoding
    #: needs on top (measured: ``bench/frame_memory.py``); see :meth:`held_bytes`.
    held_bytes_per_pixel: ClassVar[int] = 0
    encoder_bytes_per_pixel: ClassVar[int] = 0
    #: Most frames the output holds (None: any number).
    max_frames: ClassVar[int | None] = None

    target: str
    count: int = 0
    size: tuple[int, int] | None = None

    def add(self, frame: np.ndarray) -> None:
        """Write (or keep) the next frame, (H, W, 3) uint8."""
        frame = np.ascontiguousarray(frame, np.uint8)
        height, width = frame.shape[:2]
        if self.max_frames is not None and self.count >= self.max_frames:
            raise OutputError(self._too_many(), file=self.target)
        if self.size is None:
            self.size = (width, height)
        elif (width, height) != self.size:
            raise OutputError(f"frame {self.count} is {width}×{height}, the first was "
                              f"{self.size[0]}×{self.size[1]}", file=self.target)
        self._add(frame)
        self.count += 1

    def commit(self) -> None:
        """Finish the output and put it in place; on any failure, :meth:`abort` and re-raise."""
        if self.count == 0:
            self.abort()
            raise OutputError("no frames to write", file=self.target)
        try:
            self._commit()
        except BaseException:
            self.abort()
            raise

    def abort(self) -> None:
        """Drop the output: temporary files go, the target stays as it was. Never raises."""
        self._abort()

    def summary(self, fps: float, loop: bool) -> str:
        """What was written, for the command's last line: ``25 frames, 480×480, 0.83 s, loops``
        (``fps``: the output's frames per second; ``loop``: whether it was asked to loop)."""
        width, height = self.size or (0, 0)
        return (f"{self.count} frames, {width}×{height}, {self.count / fps:.2f} s"
                + (", loops" if loop and self.loops else ""))

    @classmethod
    def open(cls, target: str, kind: str, *, fps: float, loop: bool, palette_frames=None, first_number: int = 0,
             labels: list[str] | None = None) -> Writer:
        """A writer of this class from :func:`open_writer`'s arguments (each takes those it needs)."""
        raise NotImplementedError

    @classmethod
    def note(cls, width: int, height: int) -> str | None:
        """A warning the command prints before rendering a picture of this size, or None."""
        return None

    @classmethod
    def held_bytes(cls, width: int, height: int, frames: int) -> int:
        """Bytes this kind keeps in memory until it is written, beyond frame-sized buffers, for
        ``frames`` frames of width × height pixels (0 for a streamed kind)."""
        if not cls.held_bytes_per_pixel:
            return 0
        return width * height * (frames * cls.held_bytes_per_pixel + cls.encoder_bytes_per_pixel)

    @classmethod
    def check_fits(cls, width: int, height: int, frames: int, target: str) -> None:
        """Raise OutputError (naming ``target``) when this kind cannot take ``frames`` frames of
        width × height: more than :attr:`max_frames`, or more than :data:`MAX_BUFFERED_BYTES` held."""
        if cls.max_frames is not None and frames > cls.max_frames:
            raise OutputError(cls._too_many(), file=target)
        held = cls.held_bytes(width, height, frames)
        if held > MAX_BUFFERED_BYTES:
            raise OutputError(cls._refusal(frames, width, height, held), file=target)

    @classmethod
    def _refusal(cls, frames: int, width: int, height: int, held: int) -> str:
        return (f"{frames} frames of {width}×{height} would hold {held / 2**30:.1f} GiB until Pillow encodes the "
                f"animated {cls.kind.upper()} in one go (at most {MAX_BUFFERED_BYTES // 2**30} GiB); use .mp4 "
                "or .gif, fewer frames or a smaller --size")

    @classmethod
    def _too_many(cls) -> str:
        return f"holds at most {cls.max_frames} frames"

    def _add(self, frame: np.ndarray) -> None:
        raise NotImplementedError

    def _commit(self) -> None:
        raise NotImplementedError

    def _abort(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if kind is None:
            self.commit()
        else:
            self.abort()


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

        image = self._quantize(frame)
        indices = np.asarray(image)
        delay_cs = gif_delay_cs(self.count, self.fps)
        if self._fh is None:
            self._output = atomic_output(self.target, suffix=".gif")
            self._fh = self._output.own(open(self._output.path, "wb"))
            info = {"loop": 0} if self.loop else {}
            header, _ = GifImagePlugin.getheader(image, info=info)
            self._fh.write(b"".join(header))
            box = (0, 0, indices.shape[1], indices.shape[0])
        else:
            changed = indices != self._previous
            rows, cols = np.flatnonzero(changed.any(axis=1)), np.flatnonzero(changed.any(axis=0))
            del changed
            if len(rows) == 0:  # identical frame: still needs its own delay
                box = (0, 0, 1, 1)
            else:
                box = (int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1)
        self._previous = indices
        part = image if box == (0, 0, indices.shape[1], indices.shape[0]) else image.crop(box)  # stays "P"
        # Disposal 1: leave the frame in place, the next one draws only what changed over it.
        chunks = GifImagePlugin.getdata(part, offset=box[:2], duration=delay_cs * 10, disposal=1)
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

    Each frame goes to a temporary file beside its final name; all are renamed
    into place only once the last frame is written, so a failed run leaves a
    directory of earlier frames as it was.
    """

    kind, extension = "png-dir", ""

    def __init__(self, target: str, kind: str, first_number: int = 0):
        self.target = target
        self.first_number = first_number
        self._made_directory = None
        if kind == "png-dir":
            if not os.path.isdir(target):
                os.mkdir(target)
                self._made_directory = target  # removed again if the run fails
            self.pattern = os.path.join(target, "frame_%04d.png")
        else:
            self.pattern = target  # a %04d pattern, or a single picture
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

        # One fsync a frame would cost more than encoding it; the directory is flushed once, at the end.
        output = atomic_output(self.name(self.count), suffix=".png", fsync=False)
        self._pending.append(output)
        # Unfiltered, zlib level 1 (preview.png): a third of Pillow's time, and no larger for flat figures.
        data = encode_png(frame)
        with open(output.path, "wb") as fh:
            fh.write(data)

    def _commit(self) -> None:
        for output in self._pending:
            output.commit()
        self._pending = []
        directories = {os.path.dirname(os.path.abspath(self.name(i))) for i in {0, self.count - 1}}
        for directory in directories:
            fsync_directory(directory)

    def _abort(self) -> None:
        for output in self._pending:
            output.abort()
        self._pending = []
        if self._made_directory:
            try:
                os.rmdir(self._made_directory)
            except OSError:
                pass  # something else was put in it meanwhile: leave it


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


class Mp4Writer(Writer):
    """Streams frames through ffmpeg (imageio-ffmpeg's binary) into an H.264 MP4, yuv420p, at ``fps``.

    yuv420p stores colour at half resolution, so both sides must be even: a
    frame of odd width or height is padded by repeating its last column or
    row (:func:`even_size`; ``padded`` says whether it was). ``crf`` is
    x264's constant rate factor (18: visually lossless for flat figures). The
    file is "fast start" (index first), so a browser plays it while loading.
    """

    kind, extension = "mp4", ".mp4"

    def __init__(self, target: str, fps: float, crf: int = 18):
        self.target = target
        self.fps = fps
        self.crf = crf
        self.padded = False
        # Made by the first add(), with ffmpeg, inside write_frames' clean-up.
        self._output: AtomicOutput | None = None
        self._encoder = None
        self._process = None

    @classmethod
    def open(cls, target, kind, *, fps, **_):
        return cls(target, fps)

    @classmethod
    def note(cls, width: int, height: int) -> str | None:
        pw, ph = even_size(width, height)
        if (pw, ph) == (width, height):
            return None
        return (f"H.264 video needs an even width and height; {width}×{height} is padded to {pw}×{ph} "
                f"by repeating the last {'column' if pw != width else 'row'}"
                f"{' and row' if pw != width and ph != height else ''}")

    def _open(self, width: int, height: int) -> None:
        self.padded = even_size(width, height) != (width, height)
        from .ffmpeg import encoder

        self._output = atomic_output(self.target, suffix=".mp4")
        try:
            self._encoder, self._process = encoder(
                self._output.path, even_size(width, height), fps=float(self.fps), codec="libx264",
                pix_fmt_in="rgb24", pix_fmt_out="yuv420p", quality=None, macro_block_size=1,
                ffmpeg_log_level="error",
                output_params=["-crf", str(self.crf), "-movflags", "+faststart", "-f", "mp4"])
        except (OSError, RuntimeError) as exc:
            raise OutputError(f"cannot start ffmpeg: {exc}", file=self.target) from None

    def _add(self, frame: np.ndarray) -> None:
        height, width = frame.shape[:2]
        if self._encoder is None:
            self._open(width, height)
        if self.padded:
            frame = np.pad(frame, ((0, height % 2), (0, width % 2), (0, 0)), mode="edge")
        try:
            self._encoder.send(frame)
        except (OSError, RuntimeError) as exc:
            from .ffmpeg import failure

            said = str(exc).splitlines()[0] if str(exc) else repr(exc)
            raise OutputError(f"ffmpeg stopped: {failure(self._process, said)}", file=self.target) from None

    def _commit(self) -> None:
        from .ffmpeg import failure

        try:
            self._encoder.close()  # waits for ffmpeg to finish the file
        except (OSError, RuntimeError) as exc:
            raise OutputError(f"ffmpeg failed: {failure(self._process, str(exc))}", file=self.target) from None
        self._encoder = None
        # imageio-ffmpeg does not look at the exit status: a file ffmpeg could not finish is not output.
        status = self._process.wait() if self._process is not None else 0
        if status != 0:
            raise OutputError(f"ffmpeg failed: {failure(self._process, f'exit status {status}')}",
                              file=self.target)
        self._output.commit()

    def _abort(self) -> None:
        if self._encoder is not None:
            try:
                self._encoder.close()
            except Exception:  # noqa: BLE001  (already failing: the first error is the one to report)
                pass
            self._encoder = None
        if self._output is not None:
            self._output.abort()


class _BufferedAnimation(Writer):
    """Collects frames for a Pillow writer that needs them all at once (WebP, APNG), as Pillow images."""

    suffix = ""
    loops = True

    def __init__(self, target: str, fps: float, loop: bool):
        self.target = target
        self.fps = fps
        self.loop = loop
        self._frames: list = []

    @classmethod
    def open(cls, target, kind, *, fps, loop, **_):
        return cls(target, fps, loop)

    def _add(self, frame: np.ndarray) -> None:
        from PIL import Image

        # Counted before rendering (check_output_fits); again here for a caller that did not.
        self.check_fits(frame.shape[1], frame.shape[0], self.count + 1, self.target)
        self._frames.append(Image.fromarray(frame))      # a copy: the array is not kept as well

    def durations_ms(self) -> list[float]:
        """Each frame's time on screen in milliseconds; fractions kept, the writers round on the timeline."""
        return [1000.0 / self.fps] * self.count

    def _save(self, images, tmp: str) -> None:
        raise NotImplementedError

    def _commit(self) -> None:
        try:
            with atomic_output(self.target, suffix=self.suffix) as tmp:
                self._save(self._frames, tmp)
        finally:
            self._frames = []

    def _abort(self) -> None:
        self._frames = []


class WebpWriter(_BufferedAnimation):
    """Animated WebP through Pillow, lossless (flat figure colours stay exact).

    Loops forever when ``loop``, else plays once. Frame times are kept on the
    exact timeline in whole milliseconds (33, 34, 33 ms at 30 fps).
    """

    kind, extension, suffix = "webp", ".webp", ".webp"
    # A Pillow RGB image keeps 4 bytes a pixel; libwebp's lossless animation encoder needs up to
    # 28 more a pixel of one frame (its ARGB canvases and candidate frames), measured at 1024² … 4096².
    held_bytes_per_pixel, encoder_bytes_per_pixel = 4, 28

    def _save(self, images, tmp: str) -> None:
        first, *rest = images
        first.save(tmp, format="WEBP", save_all=True, append_images=rest, duration=self.durations_ms(),
                   loop=0 if self.loop else 1, lossless=True, quality=50, method=0)


class ApngWriter(_BufferedAnimation):
    """Animated PNG through Pillow's APNG writer.

    Each frame's delay is stored as an exact fraction (1/30 s at 30 fps).
    Loops forever when ``loop``, else plays once. Pillow stores only the
    rectangle that changed, and merges a frame identical to the one before
    into it (its time added), so a reader may count fewer frames than were
    written, over the same total time.
    """

    kind, extension, suffix = "apng", ".png", ".png"
    # 4 as a Pillow image, and Pillow's APNG writer copies every frame once more; comparing each frame
    # with the one before takes up to 20 more a pixel of one frame (measured at 1024² … 4096²).
    held_bytes_per_pixel, encoder_bytes_per_pixel = 8, 20

    def _save(self, images, tmp: str) -> None:
        first, *rest = images
        first.save(tmp, format="PNG", save_all=True, append_images=rest, duration=self.durations_ms(),
                   loop=0 if self.loop else 1, default_image=False, compress_level=6)


def sheet_layout(count: int, tile: tuple[int, int], caption: int, gap: int = 4,
                 columns: int | None = None) -> tuple[tuple[int, int], list[tuple[int, int, int, int]]]:
    """Where a contact sheet's tiles go: ``((width, height), [(left, top, right, bottom), ...])`` in pixels.

    ``count`` tiles of ``tile`` (width, height), each with a caption strip
    ``caption`` pixels high under it, ``gap`` pixels apart, in ``columns``
    columns (default: the smallest number that makes the grid at least as
    tall as it is wide in tiles, ⌈√count⌉), filled row by row.
    """
    columns = columns or max(1, math.ceil(math.sqrt(count)))
    rows = max(1, math.ceil(count / columns))
    w, h = tile
    cell_h = h + caption
    size = (columns * w + (columns - 1) * gap, rows * cell_h + (rows - 1) * gap)
    boxes = []
    for i in range(count):
        r, c = divmod(i, columns)
        left, top = c * (w + gap), r * (cell_h + gap)
        boxes.append((left, top, left + w, top + h))
    return size, boxes


#: Height (pixels) of a contact sheet's caption strip with Pillow's default font, for counting a
#: sheet's bytes before anything is drawn; the writer measures the real one (a few pixels less).
SHEET_CAPTION_BOUND = 32


class SheetWriter(Writer):
    """A contact sheet: frames as tiles of one PNG, each captioned (Pillow's default font).

    ``labels``: one caption per tile, in order (e.g. ``"frame 12"``); the
    number of labels is the number of tiles. The tile size is the first
    frame's. The PNG's text chunk ``mot-preview`` holds the layout as JSON
    (tile size, columns, boxes, labels) for tools that cut it up again.
    """

    kind, extension = "sheet", ".png"

    def __init__(self, target: str, labels: list[str], *, gap: int = 4, background=(255, 255, 255)):
        if not 1 <= len(labels) <= MAX_SHEET_TILES:
            raise OutputError(f"a contact sheet holds 1..{MAX_SHEET_TILES} frames, not {len(labels)}", file=target)
        self.target = target
        self.labels = list(labels)
        self.max_frames = len(self.labels)
        self.gap = gap
        self.background = tuple(background)
        self._sheet = None
        self._boxes: list[tuple[int, int, int, int]] = []

    @classmethod
    def open(cls, target, kind, *, labels=None, **_):
        return cls(target, labels or [])

    @classmethod
    def held_bytes(cls, width: int, height: int, frames: int) -> int:
        """The sheet's own picture, ``frames`` tiles of width × height and their captions, as a Pillow
        RGB image (4 bytes a pixel), and up to 10 bytes a pixel of one tile more while it is pasted
        and saved (measured at 1024² … 4096²)."""
        (sheet_w, sheet_h), _ = sheet_layout(frames, (width, height), SHEET_CAPTION_BOUND)
        return sheet_w * sheet_h * 4 + width * height * 10

    @classmethod
    def _refusal(cls, frames: int, width: int, height: int, held: int) -> str:
        return (f"a contact sheet of {frames} tiles of {width}×{height} would be a {held / 2**30:.1f} GiB picture "
                f"(at most {MAX_BUFFERED_BYTES // 2**30} GiB); use fewer tiles (--sheet) or a smaller --size")

    def _too_many(self) -> str:
        return f"more frames than the {len(self.labels)} captions given"

    def _add(self, frame: np.ndarray) -> None:
        from PIL import Image, ImageDraw, ImageFont

        font = ImageFont.load_default()
        if self._sheet is None:
            text_height = max(font.getbbox(label)[3] for label in self.labels)
            self._caption = int(text_height) + 6
            size, self._boxes = sheet_layout(len(self.labels), (frame.shape[1], frame.shape[0]), self._caption,
                                             self.gap)
            self._sheet = Image.new("RGB", size, self.background)
            self._draw = ImageDraw.Draw(self._sheet)
        left, top, right, bottom = self._boxes[self.count]
        self._sheet.paste(Image.fromarray(frame), (left, top))
        label = self.labels[self.count]
        width = font.getlength(label)
        self._draw.text((left + (right - left - width) / 2, bottom + 3), label, fill=(40, 40, 40), font=font)

    def _commit(self) -> None:
        import json

        from PIL import PngImagePlugin

        info = PngImagePlugin.PngInfo()
        left, top, right, bottom = self._boxes[0]
        columns = sum(1 for box in self._boxes if box[1] == top)
        info.add_text("mot-preview", json.dumps({"tile": [right - left, bottom - top], "columns": columns,
                                                 "boxes": self._boxes[:self.count],
                                                 "labels": self.labels[:self.count]}))
        with atomic_output(self.target, suffix=".png") as tmp:
            self._sheet.save(tmp, format="PNG", pnginfo=info)

    def _abort(self) -> None:
        self._sheet = None

    def summary(self, fps: float, loop: bool) -> str:
        width, height = self.size or (0, 0)
        columns = math.ceil(math.sqrt(self.count))
        return f"{self.count} frames of {width}×{height} in a {columns}×{math.ceil(self.count / columns)} grid"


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
    every frame for WebP and APNG, which Pillow encodes in one go, the whole picture for a contact
    sheet, nothing for the streamed GIF, MP4 and PNG). One OutputError naming ``target``, what it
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
        try:
            for frame in frames:
                writer.add(frame)
            writer.commit()
        except OSError as exc:
            writer.abort()
            raise output_error(exc, writer.target) from None
        except BaseException:
            writer.abort()
            raise
        return writer.count

    pending: queue.Queue | None = None
    worker: threading.Thread | None = None
    failure: list[BaseException] = []
    stop = threading.Event()

    def encode():
        while True:
            frame = pending.get()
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
            pending.put(_END)
            worker.join()
        writer.abort()
        if isinstance(exc, OSError):   # a full disk midway: one line naming the output, not the input
            raise output_error(exc, writer.target) from None
        raise
    return writer.count
