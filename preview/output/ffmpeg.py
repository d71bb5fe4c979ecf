"""ffmpeg (imageio-ffmpeg's binary) as a writer: frames streamed into its pipe, its log kept, so a
failure is one line of ours.

    FfmpegWriter (Mp4Writer, WebpWriter) ──imageio_ffmpeg.write_frames──▶ ffmpeg process ──stderr──▶ FfmpegLog

:class:`FfmpegWriter` is what the two kinds that ffmpeg encodes share: ffmpeg
starts at the first frame (its size known), each frame goes down its pipe
(nothing is held here, so memory does not grow with the motion's length),
and commit waits for ffmpeg and puts its file in place only if it exited 0.

imageio-ffmpeg lets ffmpeg write its log straight to our stderr: on a full
disk that is several lines of muxer errors followed by our own "Broken
pipe". :func:`encoder` starts the same encoder with ffmpeg's stderr read by a
thread into an :class:`FfmpegLog` instead, and hands back the process, whose
exit status imageio-ffmpeg does not check (a file ffmpeg could not finish
must not be renamed into place). :func:`failure` turns what was kept into
one line: ``disk full (No space left on device)`` when ffmpeg says so, else
ffmpeg's first error line.
"""

from __future__ import annotations

import collections
import subprocess
import threading
import types

import numpy as np

from preview.errors import OutputError
from preview.files.atomic import AtomicOutput, atomic_output
from preview.files.oserror import one_line
from preview.output.writer import Writer

#: Lines of ffmpeg's log kept for the error message.
KEPT_LINES = 20


class FfmpegLog:
    """The last :data:`KEPT_LINES` lines ffmpeg wrote on stderr, read by a daemon thread."""

    def __init__(self, stream):
        self.lines: collections.deque[str] = collections.deque(maxlen=KEPT_LINES)
        self._thread = threading.Thread(target=self._read, args=(stream,), name="mot-preview-ffmpeg-log",
                                        daemon=True)
        self._thread.start()

    def _read(self, stream):
        for raw in iter(stream.readline, b""):
            text = raw.decode("utf-8", "replace").strip()
            if text:
                self.lines.append(text)
        stream.close()

    def text(self, wait: float = 2.0) -> str:
        """Everything kept, once ffmpeg has closed its stderr (or after ``wait`` seconds)."""
        self._thread.join(wait)
        return "\n".join(self.lines)


_started = threading.local()


def _popen(*args, **kwargs):
    if not getattr(_started, "capturing", False):   # imageio-ffmpeg's readers read stderr themselves
        return subprocess.Popen(*args, **kwargs)
    kwargs["stderr"] = subprocess.PIPE
    process = subprocess.Popen(*args, **kwargs)
    process.mot_preview_log = FfmpegLog(process.stderr)
    _started.process = process
    return process


def encoder(*args, **kwargs):
    """``imageio_ffmpeg.write_frames(*args, **kwargs)``, primed, and its ffmpeg process (which has
    ``mot_preview_log``, an :class:`FfmpegLog`).

    The generator runs ``Popen`` in this thread at the priming ``send(None)``;
    the module's ``subprocess`` name is pointed at a namespace whose
    ``Popen`` pipes stderr (the real module is untouched).
    """
    import imageio_ffmpeg
    import imageio_ffmpeg._io as io

    if not getattr(io.subprocess, "mot_preview_capture", False):
        names = {k: getattr(subprocess, k) for k in dir(subprocess) if not k.startswith("__")}
        io.subprocess = types.SimpleNamespace(**{**names, "Popen": _popen, "mot_preview_capture": True})
    _started.process, _started.capturing = None, True
    try:
        generator = imageio_ffmpeg.write_frames(*args, **kwargs)
        generator.send(None)
    finally:
        _started.capturing = False
    return generator, _started.process


def failure(process, fallback: str) -> str:
    """One line saying why ffmpeg stopped: disk full, ffmpeg's first error line, or ``fallback``."""
    log = process.mot_preview_log.text() if process is not None else ""
    if "No space left on device" in log or "Disk quota exceeded" in log:
        return "disk full (No space left on device)"
    first = log.splitlines()[0] if log else ""
    return one_line(f"ffmpeg: {first[:300]}") if first else one_line(fallback)


class FfmpegWriter(Writer):
    """Streams frames (rgb24) into ffmpeg, which writes the output; a subclass says how.

    A subclass sets ``kind``, ``extension`` and :attr:`suffix`, and writes
    :meth:`ffmpeg_options` (codec, pixel format, its output options) and, if
    its codec needs another picture size than the frames', :meth:`encoded_size`
    and :meth:`fit`.
    """

    #: The temporary file's suffix (ffmpeg picks its muxer from ``-f``, but readers of a half-made
    #: file go by the name).
    suffix = ""

    def __init__(self, target: str, fps: float, loop: bool = True):
        self.target = target
        self.fps = fps
        self.loop = loop
        # Made by the first add(), with ffmpeg, inside write_frames' clean-up.
        self._output: AtomicOutput | None = None
        self._encoder = None
        self._process = None

    @classmethod
    def open(cls, target, kind, *, fps, loop=True, **_):
        return cls(target, fps, loop)

    def ffmpeg_options(self) -> dict:
        """``codec``, ``pix_fmt_out`` and ``output_params`` for :func:`imageio_ffmpeg.write_frames`."""
        raise NotImplementedError

    def encoded_size(self, width: int, height: int) -> tuple[int, int]:
        """The picture size ffmpeg is given for frames of width × height."""
        return width, height

    def fit(self, frame: np.ndarray) -> np.ndarray:
        """A frame as ffmpeg is given it (see :meth:`encoded_size`)."""
        return frame

    def _open(self, width: int, height: int) -> None:
        self._output = atomic_output(self.target, suffix=self.suffix)
        try:
            self._encoder, self._process = encoder(
                self._output.path, self.encoded_size(width, height), fps=float(self.fps), pix_fmt_in="rgb24",
                quality=None, macro_block_size=1, ffmpeg_log_level="error", **self.ffmpeg_options())
        except (OSError, RuntimeError) as exc:
            raise OutputError(f"cannot start ffmpeg: {exc}", file=self.target) from None

    def _add(self, frame: np.ndarray) -> None:
        if self._encoder is None:
            self._open(frame.shape[1], frame.shape[0])
        try:
            self._encoder.send(self.fit(frame))
        except (OSError, RuntimeError) as exc:
            said = str(exc).splitlines()[0] if str(exc) else repr(exc)
            raise OutputError(f"ffmpeg stopped: {failure(self._process, said)}", file=self.target) from None

    def _commit(self) -> None:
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
        self.finish(self._output.path)
        self._output.commit()

    def finish(self, path: str) -> None:
        """Amend ffmpeg's finished file at ``path`` before it is put in place (nothing by default)."""

    def _abort(self) -> None:
        if self._encoder is not None:
            try:
                self._encoder.close()
            except Exception:  # noqa: BLE001  (already failing: the first error is the one to report)
                pass
            self._encoder = None
        if self._output is not None:
            self._output.abort()
