"""Write rendered frames: animated GIF, APNG, WebP, MP4, numbered PNGs or a contact sheet.

    pixels (H, W, 3) uint8, one frame at a time ──write──▶ .gif / .png / .apng / .webp / .mp4

GIF, MP4 and PNG frames are streamed: the writer never holds more than the
frame in hand (the GIF writer keeps one palettized frame to compute what
changed; ffmpeg encodes MP4 from a pipe), so memory does not grow with the
motion's length. Pillow builds an animated WebP or APNG from all its frames
at once, so those two writers keep every frame (as Pillow images, W·H·4
bytes each, and Pillow's APNG writer copies them once more:
:data:`HELD_BYTES_PER_PIXEL`, up to :data:`MAX_BUFFERED_BYTES`, refused
before rendering by :func:`check_buffered`); a contact sheet holds only its own picture.
Nothing appears at the target path until the last frame is written: output
goes to a temporary file beside the target and is renamed into place on
success, and removed on any failure or interrupt.
"""

from __future__ import annotations

import math
import os
import queue
import re
import tempfile
import threading
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from .errors import OutputError
from .oserror import output_error, remove_quietly

GIF_PALETTE_SIZE = 255  # one index left free so a future transparent colour fits

#: Output kinds (the ``--format`` choices) and the extension each writes when a
#: batch names the files itself (``out/<stem><extension>``; a directory for png-dir).
FORMATS = {"gif": ".gif", "png-dir": "", "png-pattern": "_%04d.png", "png": ".png", "apng": ".png",
           "webp": ".webp", "mp4": ".mp4"}
#: Most bytes of raw frames the WebP and APNG writers keep before Pillow encodes them.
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


def _temp_beside(target: str, suffix: str) -> str:
    """A new empty file next to ``target``, with the mode a plain ``open()`` would give it."""
    directory = os.path.dirname(os.path.abspath(target))
    fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(target)}.", suffix=suffix + ".part", dir=directory)
    umask = os.umask(0)
    os.umask(umask)
    os.fchmod(fd, 0o666 & ~umask)  # mkstemp makes it 0600
    os.close(fd)
    return tmp


def write_bytes_atomically(target: str, data: bytes) -> None:
    """Write ``data`` to ``target`` all at once (:func:`preview.swap.atomic_output`): a temporary file
    beside it, flushed and renamed into place. On any failure the temporary file is removed, ``target``
    is left as it was and an OSError becomes an OutputError naming ``target``.
    """
    from .swap import atomic_output

    try:
        with atomic_output(target, suffix=os.path.splitext(target)[1]) as tmp:
            with open(tmp, "wb") as fh:
                fh.write(data)
    except OSError as exc:
        raise output_error(exc, target) from None


# --------------------------------------------------------------------------
# Writers: open with the target, add frames, then commit() or abort().


class GifWriter:
    """Streams frames into an animated GIF with one palette for the whole animation.

    ``palette_frames``: a few representative frames (e.g. spread over the
    motion) from which the global palette is chosen once; every frame is then
    mapped to it without dithering (the figure has a handful of flat colours,
    dithering would only add noise and size). Only the rectangle that changed
    since the previous frame is stored.
    """

    def __init__(self, target: str, fps: float, loop: bool, palette_frames: list[np.ndarray]):
        from PIL import Image

        self.target = target
        self.fps = fps
        self.loop = loop
        self.count = 0
        stacked = np.concatenate([np.asarray(f, np.uint8) for f in palette_frames], axis=0)
        self._palette = Image.fromarray(stacked).quantize(
            colors=GIF_PALETTE_SIZE, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
        self._previous: np.ndarray | None = None
        # The temporary file is made by the first add(), inside write_frames'
        # clean-up, so an interrupt can never leave it behind.
        self._tmp: str | None = None
        self._fh = None

    def _quantize(self, frame: np.ndarray):
        from PIL import Image

        return Image.fromarray(np.ascontiguousarray(frame, np.uint8)).quantize(
            palette=self._palette, dither=Image.Dither.NONE)

    def add(self, frame: np.ndarray) -> None:
        from PIL import GifImagePlugin

        image = self._quantize(frame)
        indices = np.asarray(image)
        delay_cs = gif_delay_cs(self.count, self.fps)
        if self._fh is None:
            self._tmp = _temp_beside(self.target, ".gif")
            self._fh = open(self._tmp, "wb")
            info = {"loop": 0} if self.loop else {}
            header, _ = GifImagePlugin.getheader(image, info=info)
            self._fh.write(b"".join(header))
            box = (0, 0, indices.shape[1], indices.shape[0])
        else:
            changed = indices != self._previous
            rows, cols = np.flatnonzero(changed.any(axis=1)), np.flatnonzero(changed.any(axis=0))
            if len(rows) == 0:  # identical frame: still needs its own delay
                box = (0, 0, 1, 1)
            else:
                box = (int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1)
        self._previous = indices
        part = image if box == (0, 0, indices.shape[1], indices.shape[0]) else image.crop(box)  # stays "P"
        # Disposal 1: leave the frame in place, the next one draws only what changed over it.
        chunks = GifImagePlugin.getdata(part, offset=box[:2], duration=delay_cs * 10, disposal=1)
        self._fh.write(b"".join(chunks))
        self.count += 1

    def commit(self) -> None:
        if self.count == 0:
            self.abort()
            raise OutputError("no frames to write", file=self.target)
        self._fh.write(b";")  # GIF trailer
        self._fh.close()
        os.replace(self._tmp, self.target)

    def abort(self) -> None:
        fh, self._fh = self._fh, None
        try:
            if fh is not None:
                fh.close()       # flushes: on a full disk this fails again, and the file must still go
        except OSError:
            pass
        finally:
            remove_quietly(self._tmp)


class PngWriter:
    """Numbered PNGs into a directory (``frame_0000.png`` …) or after a ``%04d`` pattern.

    Each frame goes to a temporary file beside its final name; all are renamed
    into place only once the last frame is written, so a failed run leaves a
    directory of earlier frames as it was.
    """

    def __init__(self, target: str, kind: str, first_number: int = 0):
        self.target = target
        self.count = 0
        self.first_number = first_number
        self._made_directory = None
        if kind == "png-dir":
            if not os.path.isdir(target):
                os.mkdir(target)
                self._made_directory = target  # removed again if the run fails
            self.pattern = os.path.join(target, "frame_%04d.png")
        elif kind == "png":
            self.pattern = target  # a single picture
        else:
            self.pattern = target
        self.single = kind == "png"
        self._pending: list[tuple[str, str]] = []

    def name(self, i: int) -> str:
        return self.pattern if self.single else self.pattern % (self.first_number + i)

    def add(self, frame: np.ndarray) -> None:
        from .png import encode_png

        if self.single and self.count:
            raise OutputError("one .png holds one frame; use a directory or a %04d pattern for several",
                              file=self.target)
        final = self.name(self.count)
        tmp = _temp_beside(final, ".png")
        self._pending.append((tmp, final))
        # Unfiltered, zlib level 1 (preview.png): a third of Pillow's time, and no larger for flat figures.
        data = encode_png(np.ascontiguousarray(frame, np.uint8))
        with open(tmp, "wb") as fh:
            fh.write(data)
        self.count += 1

    def commit(self) -> None:
        for tmp, final in self._pending:
            os.replace(tmp, final)
        self._pending = []

    def abort(self) -> None:
        for tmp, _ in self._pending:
            remove_quietly(tmp)
        self._pending = []
        if self._made_directory:
            try:
                os.rmdir(self._made_directory)
            except OSError:
                pass  # something else was put in it meanwhile: leave it


class Mp4Writer:
    """Streams frames through ffmpeg (imageio-ffmpeg's binary) into an H.264 MP4, yuv420p, at ``fps``.

    yuv420p stores colour at half resolution, so both sides must be even: a
    frame of odd width or height is padded by repeating its last column or
    row (:func:`even_size`; ``padded`` says whether it was). ``crf`` is
    x264's constant rate factor (18: visually lossless for flat figures). The
    file is "fast start" (index first), so a browser plays it while loading.
    """

    def __init__(self, target: str, fps: float, crf: int = 18):
        self.target = target
        self.fps = fps
        self.crf = crf
        self.count = 0
        self.size: tuple[int, int] | None = None
        self.padded = False
        self._tmp = _temp_beside(target, ".mp4")
        self._encoder = None
        self._process = None

    def _open(self, width: int, height: int) -> None:
        self.size = (width, height)
        self.padded = even_size(width, height) != (width, height)
        from .ffmpeg import encoder

        try:
            self._encoder, self._process = encoder(
                self._tmp, even_size(width, height), fps=float(self.fps), codec="libx264", pix_fmt_in="rgb24",
                pix_fmt_out="yuv420p", quality=None, macro_block_size=1, ffmpeg_log_level="error",
                output_params=["-crf", str(self.crf), "-movflags", "+faststart", "-f", "mp4"])
        except (OSError, RuntimeError) as exc:
            raise OutputError(f"cannot start ffmpeg: {exc}", file=self.target) from None

    def add(self, frame: np.ndarray) -> None:
        frame = np.asarray(frame, np.uint8)
        height, width = frame.shape[:2]
        if self._encoder is None:
            self._open(width, height)
        elif (width, height) != self.size:
            raise OutputError(f"frame {self.count} is {width}×{height}, the first was {self.size[0]}×{self.size[1]}",
                              file=self.target)
        if self.padded:
            frame = np.pad(frame, ((0, height % 2), (0, width % 2), (0, 0)), mode="edge")
        try:
            self._encoder.send(np.ascontiguousarray(frame))
        except (OSError, RuntimeError) as exc:
            from .ffmpeg import failure

            said = str(exc).splitlines()[0] if str(exc) else repr(exc)
            raise OutputError(f"ffmpeg stopped: {failure(self._process, said)}", file=self.target) from None
        self.count += 1

    def commit(self) -> None:
        if self.count == 0:
            self.abort()
            raise OutputError("no frames to write", file=self.target)
        from .ffmpeg import failure

        try:
            self._encoder.close()  # waits for ffmpeg to finish the file
        except (OSError, RuntimeError) as exc:
            self.abort()
            raise OutputError(f"ffmpeg failed: {failure(self._process, str(exc))}", file=self.target) from None
        self._encoder = None
        # imageio-ffmpeg does not look at the exit status: a file ffmpeg could not finish is not output.
        status = self._process.wait() if self._process is not None else 0
        if status != 0:
            self.abort()
            raise OutputError(f"ffmpeg failed: {failure(self._process, f'exit status {status}')}",
                              file=self.target)
        os.replace(self._tmp, self.target)

    def abort(self) -> None:
        if self._encoder is not None:
            try:
                self._encoder.close()
            except Exception:  # already failing: the first error is the one to report
                pass
            self._encoder = None
        remove_quietly(self._tmp)


#: Bytes per pixel of each frame the WebP and APNG writers really hold until they encode: a Pillow
#: RGB image keeps 4 bytes a pixel, and Pillow's APNG writer copies every frame once more.
HELD_BYTES_PER_PIXEL = {"webp": 4, "apng": 8}


def check_buffered(kind: str, width: int, height: int, frames: int, target: str) -> None:
    """Refuse, before rendering, a WebP or APNG whose frames would hold more than :data:`MAX_BUFFERED_BYTES`."""
    if kind not in HELD_BYTES_PER_PIXEL:
        return
    held = frames * width * height * HELD_BYTES_PER_PIXEL[kind]
    if held > MAX_BUFFERED_BYTES:
        raise OutputError(f"{frames} frames of {width}×{height} would hold {held / 2**30:.1f} GiB until Pillow "
                          f"encodes the animated {kind.upper()} in one go (at most "
                          f"{MAX_BUFFERED_BYTES // 2**30} GiB); use .mp4 or .gif, fewer frames or a smaller --size",
                          file=target)


class _BufferedAnimation:
    """Collects frames for a Pillow writer that needs them all at once (WebP, APNG), as Pillow images."""

    suffix = ""
    kind = ""

    def __init__(self, target: str, fps: float, loop: bool):
        self.target = target
        self.fps = fps
        self.loop = loop
        self.count = 0
        self._frames: list = []

    def add(self, frame: np.ndarray) -> None:
        from PIL import Image

        frame = np.ascontiguousarray(frame, np.uint8)
        if self._frames and (frame.shape[1], frame.shape[0]) != self._frames[0].size:
            raise OutputError(f"frame {self.count} is {frame.shape[1]}×{frame.shape[0]}, the first was "
                              f"{self._frames[0].size[0]}×{self._frames[0].size[1]}", file=self.target)
        check_buffered(self.kind, frame.shape[1], frame.shape[0], self.count + 1, self.target)
        self._frames.append(Image.fromarray(frame))      # a copy: the array is not kept as well
        self.count += 1

    def durations_ms(self) -> list[float]:
        """Each frame's time on screen in milliseconds; fractions kept, the writers round on the timeline."""
        return [1000.0 / self.fps] * self.count

    def _save(self, images, tmp: str) -> None:
        raise NotImplementedError

    def commit(self) -> None:

        if self.count == 0:
            raise OutputError("no frames to write", file=self.target)
        tmp = _temp_beside(self.target, self.suffix)
        try:
            self._save(self._frames, tmp)
            os.replace(tmp, self.target)
        except BaseException:
            remove_quietly(tmp)
            raise
        finally:
            self._frames = []

    def abort(self) -> None:
        self._frames = []


class WebpWriter(_BufferedAnimation):
    """Animated WebP through Pillow, lossless (flat figure colours stay exact).

    Loops forever when ``loop``, else plays once. Frame times are kept on the
    exact timeline in whole milliseconds (33, 34, 33 ms at 30 fps).
    """

    suffix = ".webp"
    kind = "webp"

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

    suffix = ".png"
    kind = "apng"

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


class SheetWriter:
    """A contact sheet: frames as tiles of one PNG, each captioned (Pillow's default font).

    ``labels``: one caption per tile, in order (e.g. ``"frame 12"``); the
    number of labels is the number of tiles. The tile size is the first
    frame's. The PNG's text chunk ``mot-preview`` holds the layout as JSON
    (tile size, columns, boxes, labels) for tools that cut it up again.
    """

    def __init__(self, target: str, labels: list[str], *, gap: int = 4, background=(255, 255, 255)):
        if not 1 <= len(labels) <= MAX_SHEET_TILES:
            raise OutputError(f"a contact sheet holds 1..{MAX_SHEET_TILES} frames, not {len(labels)}", file=target)
        self.target = target
        self.labels = list(labels)
        self.gap = gap
        self.background = tuple(background)
        self.count = 0
        self._sheet = None
        self._boxes: list[tuple[int, int, int, int]] = []

    def add(self, frame: np.ndarray) -> None:
        from PIL import Image, ImageDraw, ImageFont

        if self.count >= len(self.labels):
            raise OutputError(f"more frames than the {len(self.labels)} captions given", file=self.target)
        frame = np.ascontiguousarray(frame, np.uint8)
        font = ImageFont.load_default()
        if self._sheet is None:
            text_height = max(font.getbbox(label)[3] for label in self.labels)
            self._caption = int(text_height) + 6
            size, self._boxes = sheet_layout(len(self.labels), (frame.shape[1], frame.shape[0]), self._caption,
                                             self.gap)
            self._sheet = Image.new("RGB", size, self.background)
            self._draw = ImageDraw.Draw(self._sheet)
        left, top, right, bottom = self._boxes[self.count]
        if (frame.shape[1], frame.shape[0]) != (right - left, bottom - top):
            raise OutputError(f"frame {self.count} is {frame.shape[1]}×{frame.shape[0]}, the tiles are "
                              f"{right - left}×{bottom - top}", file=self.target)
        self._sheet.paste(Image.fromarray(frame), (left, top))
        label = self.labels[self.count]
        width = font.getlength(label)
        self._draw.text((left + (right - left - width) / 2, bottom + 3), label, fill=(40, 40, 40), font=font)
        self.count += 1

    def commit(self) -> None:
        import json

        from PIL import PngImagePlugin

        if self.count == 0:
            raise OutputError("no frames to write", file=self.target)
        info = PngImagePlugin.PngInfo()
        left, top, right, bottom = self._boxes[0]
        columns = sum(1 for box in self._boxes if box[1] == top)
        info.add_text("mot-preview", json.dumps({"tile": [right - left, bottom - top], "columns": columns,
                                                 "boxes": self._boxes[:self.count],
                                                 "labels": self.labels[:self.count]}))
        tmp = _temp_beside(self.target, ".png")
        try:
            self._sheet.save(tmp, format="PNG", pnginfo=info)
            os.replace(tmp, self.target)
        except BaseException:
            remove_quietly(tmp)
            raise

    def abort(self) -> None:
        self._sheet = None


def open_writer(target: str, kind: str, *, fps: float, loop: bool, palette_frames=None, first_number: int = 0,
                labels: list[str] | None = None):
    """The writer for an output kind from :func:`output_kind` (or ``"sheet"`` with ``labels``).

    ``fps``: output frames per second; ``loop``: animations loop forever
    (GIF, WebP, APNG); ``palette_frames``: a few frames to choose the GIF
    palette from; ``first_number``: of numbered PNGs. Every writer has
    ``add(frame)``, ``commit()`` and ``abort()`` (see :func:`write_frames`).
    """
    if kind == "gif":
        return GifWriter(target, fps, loop, palette_frames or [])
    if kind in ("png", "png-dir", "png-pattern"):
        return PngWriter(target, kind, first_number)
    if kind == "mp4":
        return Mp4Writer(target, fps)
    if kind == "webp":
        return WebpWriter(target, fps, loop)
    if kind == "apng":
        return ApngWriter(target, fps, loop)
    if kind == "sheet":
        return SheetWriter(target, labels or [])
    raise OutputError(f"unknown output format {kind!r}", file=target)


_END = object()


def write_frames(frames: Iterable[np.ndarray], writer, *, background: bool = True, queue_size: int = 4) -> int:
    """Feed every frame to ``writer`` and commit; on any failure or interrupt, abort and re-raise.

    With ``background`` (the default) encoding runs in a second thread while
    the next frame renders: zlib, LZW and Pillow's quantizer release the GIL,
    so on two cores encoding mostly hides behind rendering. At most
    ``queue_size`` frames wait, so memory stays flat.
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

    pending: queue.Queue = queue.Queue(maxsize=queue_size)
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

    worker = threading.Thread(target=encode, name="mot-preview-encode", daemon=True)
    worker.start()
    try:
        for frame in frames:
            if stop.is_set():
                break
            pending.put(frame)
        pending.put(_END)
        worker.join()
        if failure:
            raise failure[0]
        writer.commit()
    except BaseException as exc:
        stop.set()
        if worker.is_alive():
            pending.put(_END)
            worker.join()
        writer.abort()
        if isinstance(exc, OSError):   # a full disk midway: one line naming the output, not the input
            raise output_error(exc, writer.target) from None
        raise
    return writer.count
