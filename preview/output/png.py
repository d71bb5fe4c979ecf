"""Encode one RGB picture as PNG bytes, fast: no filtering, zlib at level 1.

    pixels (H, W, 3) uint8 ──encode_png──▶ PNG file bytes

Why not Pillow: Pillow's encoder tries its row filters on every row and
costs about 10 ms of CPU for a 480 × 480 frame at ``compress_level=1``.
Rendered frames are mostly flat colour, which deflate compresses well
without any filter: zlib's level 1 takes about 2 ms for the same frame, and
the file is no larger (49 KB against 57 KB).

The deflate is Intel's ISA-L (the ``isal`` package, ``isal_zlib.compress``):
the same zlib stream format, at level 1 0.33 ms for a 480 × 480 frame of
the benchmark against zlib's 2.0 ms, and a little smaller (36.9 KB against
37.8 KB). Where ``isal`` cannot be installed, zlib's own at the same level
writes the same pictures, slower. Both release the GIL.

The layout is the PNG specification's (W3C, PNG Second Edition, 2003) [doc]:
the 8-byte signature, then chunks of ``length (u32 BE) · type (4 ASCII) ·
data · CRC-32 (of type and data, u32 BE)``: ``IHDR`` (below, 13 bytes),
one ``IDAT`` holding the zlib stream of the rows, each row led by its filter
byte (0, None), and an empty ``IEND``.
"""

from __future__ import annotations

import os
import re
import zlib

import numpy as np

from preview.files.atomic import (
    AtomicOutput,
    atomic_output,
    carry_over,
    current_staging,
    fsync_directory,
    remove_on_commit,
)
from preview.log import warn
from preview.output.writer import Writer

try:
    from isal.isal_zlib import compress as deflate
except ImportError:                    # no wheel for this platform: the same stream, about 6x slower
    from zlib import compress as deflate

SIGNATURE = b"\x89PNG\r\n\x1a\n"

#: IHDR's data, as the specification lists it (big-endian).
IHDR = np.dtype([("width", ">u4"), ("height", ">u4"), ("bit_depth", "u1"), ("color_type", "u1"),
                 ("compression", "u1"), ("filter", "u1"), ("interlace", "u1")])
#: Colour type 2: RGB triples; 8 bits per sample.
COLOR_TYPE_RGB, BIT_DEPTH = 2, 8
#: Row filter type 0 (None): the row's bytes as they are.
FILTER_NONE = 0
#: Deflate level (ISA-L's 0–3, zlib's 1–9): 1 is the fastest that still compresses flat areas well.
LEVEL = 1


def chunk(kind: bytes, data: bytes) -> bytes:
    """One PNG chunk: length, type, data, CRC-32 over type and data."""
    return (len(data).to_bytes(4, "big") + kind + data
            + (zlib.crc32(data, zlib.crc32(kind)) & 0xFFFFFFFF).to_bytes(4, "big"))


def encode_png(pixels: np.ndarray, level: int = LEVEL) -> bytes:
    """The PNG file (bytes) of ``pixels`` (H, W, 3) uint8, top row first."""
    pixels = np.asarray(pixels)
    if pixels.ndim != 3 or pixels.shape[2] != 3 or pixels.dtype != np.uint8:
        raise ValueError(f"expected (H, W, 3) uint8 pixels, got {pixels.shape} {pixels.dtype}")
    height, width = pixels.shape[:2]
    header = np.zeros((), dtype=IHDR)
    header["width"], header["height"] = width, height
    header["bit_depth"], header["color_type"] = BIT_DEPTH, COLOR_TYPE_RGB
    rows = np.empty((height, 1 + 3 * width), dtype=np.uint8)
    rows[:, 0] = FILTER_NONE
    rows[:, 1:] = pixels.reshape(height, 3 * width)
    return (SIGNATURE + chunk(b"IHDR", header.tobytes()) + chunk(b"IDAT", deflate(rows, level))
            + chunk(b"IEND", b""))


# --------------------------------------------------------------------------
# Writers: a directory of numbered frames, a %04d pattern, one still picture


class PngWriter(Writer):
    """Numbered PNGs into a directory (``frame_0000.png`` …) or after a ``%04d`` pattern, or
    (``kind="png"``) one still picture.

    A directory is written whole beside its final place and swapped in with one
    rename (:func:`preview.files.atomic.atomic_output`, as a golden set is): a reader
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
        from preview.output.png import encode_png

        # Unfiltered, zlib level 1 (preview.output.png): a third of Pillow's time, and no larger for flat figures.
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
