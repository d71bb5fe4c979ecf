"""Write frames as a contact sheet: captioned tiles of one PNG.

    pixels (H, W, 3) uint8, a few frames ──SheetWriter──▶ sheet.png (its layout in a text chunk)
"""

from __future__ import annotations

import math

import numpy as np

from preview.errors import OutputError
from preview.files.atomic import atomic_output
from preview.output.writer import MAX_BUFFERED_BYTES, Writer

#: Most tiles a contact sheet holds.
MAX_SHEET_TILES = 400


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
