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
    x264's constant rate factor (18: visually lossless for flat figures).
    ``preset`` and ``x264_params`` say how hard x264 works: ``superfast``'s
    analysis (the cheapest motion search and subpixel refinement, no inter sub-partitions) with
    ``veryfast``'s rate control put back (the macroblock tree over a 10-frame
    lookahead, which spends the bits on what moves rather than on the still
    floor). For the benchmark's 600 frames of 480 × 480, ffmpeg alone, medians
    of 3: 1.26-1.63 CPU s against 1.86-2.24 for ``veryfast`` (1.53 s for 300
    frames at ``medium``), PSNR against the drawn frames 37.85 against 37.81 dB
    (4:2:0 colour itself caps it at 39.8), the file 1.18 against 0.93 MB.
    ``ultrafast`` would cost about 0.4 s less and make a file 2.6-3.9 times
    as large. The file is "fast start" (index first), so a browser plays it
    while loading.
    """

    #: x264's preset (see above).
    preset = "superfast"
    #: x264's constant rate factor (see above).
    crf = 18
    #: x264's options over the preset's (see above).
    x264_params = "mbtree=1:rc-lookahead=10"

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
                "output_params": ["-crf", str(self.crf), "-preset", self.preset, "-x264-params", self.x264_params,
                                  "-movflags", "+faststart", "-f", "mp4"]}

    def encoded_size(self, width: int, height: int) -> tuple[int, int]:
        self.padded = even_size(width, height) != (width, height)
        return even_size(width, height)

    def fit(self, frame: np.ndarray) -> np.ndarray:
        if not self.padded:
            return frame
        height, width = frame.shape[:2]
        return np.pad(frame, ((0, height % 2), (0, width % 2), (0, 0)), mode="edge")
