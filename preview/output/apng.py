"""Write frames as an animated PNG (APNG) through Pillow, which encodes all frames in one go.

    pixels (H, W, 3) uint8, one frame at a time ──held as Pillow images──▶ .png (APNG)

The writer keeps every frame until :meth:`commit`; what that costs is
counted (:meth:`preview.output.writer.Writer.held_bytes`) and refused before
rendering beyond :data:`preview.output.writer.MAX_BUFFERED_BYTES`. (WebP is
streamed through ffmpeg instead: :mod:`preview.output.webp`.)
"""

from __future__ import annotations

import numpy as np

from preview.files.atomic import atomic_output
from preview.output.writer import Writer


class _BufferedAnimation(Writer):
    """Collects frames for a Pillow writer that needs them all at once (APNG), as Pillow images."""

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
