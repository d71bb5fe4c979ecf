"""Animated GIF, streamed: each frame palettized against one palette and only what changed is stored.

    pixels (H, W, 3) uint8, one frame at a time ──GifWriter──▶ .gif
"""

from __future__ import annotations

import numpy as np

from preview.files.atomic import AtomicOutput, atomic_output
from preview.output.writer import Writer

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
