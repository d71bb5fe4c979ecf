"""Write frames as an H.264 MP4 through ffmpeg (imageio-ffmpeg's binary), streamed from a pipe.

    pixels (H, W, 3) uint8, one frame at a time ──Mp4Writer (ffmpeg, yuv420p)──▶ .mp4
"""

from __future__ import annotations

import numpy as np

from .errors import OutputError
from .swap import AtomicOutput, atomic_output
from .writer import Writer


def even_size(width: int, height: int) -> tuple[int, int]:
    """The picture size an H.264 yuv420p video can hold: each side rounded up to even (pixels)."""
    return width + width % 2, height + height % 2


class Mp4Writer(Writer):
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
                output_params=["-crf", str(self.crf), "-preset", self.preset, "-movflags", "+faststart", "-f", "mp4"])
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
