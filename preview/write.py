"""Write rendered frames: animated GIF or numbered PNGs.

    pixels (H, W, 3) uint8, one frame at a time ──write──▶ .gif / .png

Frames are streamed: a writer never holds more than the frame in hand (the
GIF writer keeps one palettized frame to compute what changed), so memory does
not grow with the motion's length. Nothing appears at the target path until
the last frame is written: output goes to a temporary file beside the target
and is renamed into place on success, and removed on any failure or interrupt.
"""

from __future__ import annotations

import os
import re
import tempfile
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from .errors import OutputError

GIF_PALETTE_SIZE = 255  # one index left free so a future transparent colour fits


def gif_delays_cs(n_frames: int, fps: float) -> list[int]:
    """Per-frame GIF delays in whole centiseconds whose running sum tracks ``n / fps``.

    GIF cannot store 33.3 ms; 30 frames/s becomes 3, 4, 3 cs (average 33.3 ms).
    Each delay is at least 2 cs: browsers slow smaller ones down to 10 cs.
    """
    ends = np.rint(np.arange(1, n_frames + 1) * 100.0 / fps)
    delays = np.diff(np.concatenate([[0.0], ends])).astype(int)
    return np.maximum(delays, 2).tolist()


# --------------------------------------------------------------------------
# Output paths


def output_kind(target: str, format: str | None = None) -> str:
    """``"gif"``, ``"png-dir"`` (a directory), ``"png-pattern"`` (``out_%04d.png``) or ``"png"``."""
    if format:
        return format
    if target.endswith(os.sep) or os.path.isdir(target):
        return "png-dir"
    suffix = Path(target).suffix.lower()
    if suffix == ".gif":
        return "gif"
    if suffix == ".png":
        return "png-pattern" if re.search(r"%0?\d*d", target) else "png"
    raise OutputError(f"cannot tell the output format from the extension {suffix or '(none)'!r}; "
                      "expected .gif, .png, a %04d pattern or a directory", file=target)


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
    """Write ``data`` to ``target`` all at once: a temporary file beside it, renamed into place.

    On any failure the temporary file is removed and ``target`` is left as it was.
    """
    tmp = _temp_beside(target, os.path.splitext(target)[1])
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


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
        self._ends_cs = 0.0
        stacked = np.concatenate([np.asarray(f, np.uint8) for f in palette_frames], axis=0)
        self._palette = Image.fromarray(stacked).quantize(
            colors=GIF_PALETTE_SIZE, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
        self._previous: np.ndarray | None = None
        self._tmp = _temp_beside(target, ".gif")
        self._fh = open(self._tmp, "wb")
        self._header_written = False

    def _quantize(self, frame: np.ndarray):
        from PIL import Image

        return Image.fromarray(np.ascontiguousarray(frame, np.uint8)).quantize(
            palette=self._palette, dither=Image.Dither.NONE)

    def add(self, frame: np.ndarray) -> None:
        from PIL import GifImagePlugin, Image

        image = self._quantize(frame)
        indices = np.asarray(image)
        # Delay of this frame: keep the running total on the exact timeline.
        end = round((self.count + 1) * 100.0 / self.fps)
        delay_cs = max(int(end - self._ends_cs), 2)
        self._ends_cs = end
        if not self._header_written:
            info = {"loop": 0} if self.loop else {}
            header, _ = GifImagePlugin.getheader(image, info=info)
            self._fh.write(b"".join(header))
            self._header_written = True
            box = (0, 0, indices.shape[1], indices.shape[0])
        else:
            changed = indices != self._previous
            rows, cols = np.flatnonzero(changed.any(axis=1)), np.flatnonzero(changed.any(axis=0))
            if len(rows) == 0:  # identical frame: still needs its own delay
                box = (0, 0, 1, 1)
            else:
                box = (int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1)
        self._previous = indices
        part = image if box == (0, 0, indices.shape[1], indices.shape[0]) else image.crop(box)
        if part.mode != "P":
            part = Image.fromarray(indices[box[1]:box[3], box[0]:box[2]], "P")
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
        self._fh.close()
        if os.path.exists(self._tmp):
            os.unlink(self._tmp)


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
        if kind == "png-dir":
            os.makedirs(target, exist_ok=True)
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
        from PIL import Image

        if self.single and self.count:
            raise OutputError("one .png holds one frame; use a directory or a %04d pattern for several",
                              file=self.target)
        final = self.name(self.count)
        tmp = _temp_beside(final, ".png")
        self._pending.append((tmp, final))
        # compress_level 1: PNG size barely changes for flat figures, encoding is 5× faster than the default.
        Image.fromarray(np.ascontiguousarray(frame, np.uint8)).save(tmp, format="PNG", compress_level=1)
        self.count += 1

    def commit(self) -> None:
        for tmp, final in self._pending:
            os.replace(tmp, final)
        self._pending = []

    def abort(self) -> None:
        for tmp, _ in self._pending:
            if os.path.exists(tmp):
                os.unlink(tmp)
        self._pending = []


def open_writer(target: str, kind: str, *, fps: float, loop: bool, palette_frames=None, first_number: int = 0):
    """The writer for an output kind from :func:`output_kind`."""
    if kind == "gif":
        return GifWriter(target, fps, loop, palette_frames or [])
    if kind in ("png", "png-dir", "png-pattern"):
        return PngWriter(target, kind, first_number)
    raise OutputError(f"unknown output format {kind!r}", file=target)


def write_frames(frames: Iterable[np.ndarray], writer) -> int:
    """Feed every frame to ``writer`` and commit; on any failure or interrupt, abort and re-raise."""
    try:
        for frame in frames:
            writer.add(frame)
        writer.commit()
    except BaseException:
        writer.abort()
        raise
    return writer.count
