"""Write frames as an H.264 MP4 through ffmpeg (imageio-ffmpeg's binary), streamed from a pipe.

    pixels (H, W, 3) uint8, one frame at a time ──Mp4Writer (ffmpeg, yuv420p)──▶ .mp4
"""

from __future__ import annotations

import numpy as np

from preview.output.ffmpeg import FfmpegWriter


def even_size(width: int, height: int) -> tuple[int, int]:
    """The picture size an H.264 yuv420p video can hold: each side rounded up to even (pixels)."""
    return width + width % 2, height + height % 2


class Mp4Writer(FfmpegWriter):
    """Streams frames through ffmpeg (imageio-ffmpeg's binary) into an H.264 MP4, yuv420p, at ``fps``.

    yuv420p stores colour at half resolution, so both sides must be even: a
    frame of odd width or height is padded by repeating its last column or
    row (:func:`even_size`; ``padded`` says whether it was). ``crf`` is
    x264's constant rate factor (18: visually lossless for flat figures), and
    ``preset`` its speed: ``veryfast`` costs half of the default ``medium``'s
    CPU (0.86 against 1.53 s for 300 frames of the benchmark at 480 × 480),
    and on rendered figures gives a file no larger (474 against 510 KB) at
    0.6 dB less PSNR (37.8 against 38.4 dB). The file is "fast start" (index
    first), so a browser plays it while loading.
    """

    #: x264's preset (see above).
    preset = "veryfast"
    #: x264's constant rate factor (see above).
    crf = 18

    kind, extension, suffix = "mp4", ".mp4", ".mp4"
    padded = False

    @classmethod
    def note(cls, width: int, height: int) -> str | None:
        pw, ph = even_size(width, height)
        if (pw, ph) == (width, height):
            return None
        return (f"H.264 video needs an even width and height; {width}×{height} is padded to {pw}×{ph} "
                f"by repeating the last {'column' if pw != width else 'row'}"
                f"{' and row' if pw != width and ph != height else ''}")

    def ffmpeg_options(self) -> dict:
        return {"codec": "libx264", "pix_fmt_out": "yuv420p",
                "output_params": ["-crf", str(self.crf), "-preset", self.preset, "-movflags", "+faststart",
                                  "-f", "mp4"]}

    def encoded_size(self, width: int, height: int) -> tuple[int, int]:
        self.padded = even_size(width, height) != (width, height)
        return even_size(width, height)

    def fit(self, frame: np.ndarray) -> np.ndarray:
        if not self.padded:
            return frame
        height, width = frame.shape[:2]
        return np.pad(frame, ((0, height % 2), (0, width % 2), (0, 0)), mode="edge")
