"""ffmpeg (imageio-ffmpeg's binary) as a writer: frames streamed into its pipe, its log kept, so a
failure is one line of ours.

    FfmpegWriter (Mp4Writer, WebpWriter) ──encoder: our ffmpeg process──▶ its stdin ──stderr──▶ FfmpegLog

:class:`FfmpegWriter` is what the two kinds that ffmpeg encodes share: ffmpeg
starts at the first frame (its size known), each frame goes down its pipe
(nothing is held here, so memory does not grow with the motion's length),
and commit waits for ffmpeg and puts its file in place only if it exited 0.

imageio-ffmpeg gives the binary (:func:`imageio_ffmpeg.get_ffmpeg_exe`); the
process is ours (:func:`encoder`). It is started with the arguments
:func:`imageio_ffmpeg.write_frames` gives ffmpeg (:func:`ffmpeg_command`), in a
process group of its own as write_frames starts it (a Ctrl-C at the terminal
reaches us, and our clean-up ends ffmpeg), but with its stderr read by a thread
into an :class:`FfmpegLog` instead of going straight to ours: on a full disk
that would be several lines of muxer errors followed by our own "Broken pipe".
Its exit status is checked (a file ffmpeg could not finish must not be renamed
into place). :func:`failure` turns what was kept into one line: ``disk full
(No space left on device)`` when ffmpeg says so, else ffmpeg's first error line.
"""

from __future__ import annotations

import collections
import contextlib
import os
import subprocess
import sys
import threading
from fractions import Fraction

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


def ffmpeg_command(path, size, *, pix_fmt_in="rgb24", pix_fmt_out="yuv420p", fps=16, quality=5, bitrate=None,
                   codec="libx264", macro_block_size=16, ffmpeg_log_level="warning", input_params=(),
                   output_params=()) -> list[str]:
    """ffmpeg's arguments for raw ``size`` (width, height) frames in ``pix_fmt_in`` on its stdin, encoded
    with ``codec`` into ``path``: those :func:`imageio_ffmpeg.write_frames` gives it for the same keywords
    (a rational frame rate; ``quality`` 1..10 as a CRF for libx264, a q:v otherwise, unless ``bitrate``;
    a scale up to a multiple of ``macro_block_size``), without sound."""
    width, height = (int(n) for n in size)
    rate = fps if isinstance(fps, Fraction) else Fraction(fps).limit_denominator()
    command = [_ffmpeg_exe(), "-y", "-f", "rawvideo", "-vcodec", "rawvideo", "-s", f"{width}x{height}",
               "-pix_fmt", pix_fmt_in, "-r", str(rate), *input_params, "-i", "-", "-an",
               "-vcodec", codec, "-pix_fmt", pix_fmt_out]
    if bitrate is not None:
        command += ["-b:v", str(bitrate)]
    elif quality is not None:
        worse = 1 - quality / 10.0
        command += ["-crf", str(int(worse * 51))] if codec == "libx264" else ["-qscale:v", str(int(worse * 30) + 1)]
    block = macro_block_size
    if block > 1 and (width % block or height % block):
        command += ["-vf", f"scale={-(-width // block) * block}:{-(-height // block) * block}"]
    return [*command, "-v", ffmpeg_log_level, *output_params, str(path)]


def _ffmpeg_exe() -> str:
    import imageio_ffmpeg  # when a file is encoded, not when the package is imported

    return imageio_ffmpeg.get_ffmpeg_exe()


class FfmpegPipe:
    """The pipe to a started ffmpeg: :meth:`send` frames, :meth:`close` to let it finish the file.

    As imageio-ffmpeg's generator does it: a failed write, or closing, shuts
    ffmpeg's stdin and waits for it to end (``timeout`` seconds at most, None:
    as long as it takes); an interrupt while writing or waiting kills it instead.
    """

    def __init__(self, process: subprocess.Popen, timeout: float | None = None):
        self.process = process
        self.timeout = timeout or None
        self._open = True

    def send(self, frame) -> None:
        """Write one frame (bytes, or a C-contiguous array) down ffmpeg's stdin."""
        if not self._open:
            raise OSError("ffmpeg's pipe is closed")
        try:
            self.process.stdin.write(frame)
        except OSError:
            self._stop(kill=False)
            raise
        except Exception as exc:
            self._stop(kill=False)
            raise OSError(str(exc)) from exc
        except BaseException:
            self._stop(kill=True)
            raise

    def close(self) -> None:
        """No more frames: ffmpeg finishes the file and exits (waited for). Safe to call more than once."""
        if self._open:
            self._stop(kill=False)

    def _stop(self, kill: bool) -> None:
        self._open = False
        process = self.process
        try:
            with contextlib.suppress(OSError, ValueError):     # what is left in the pipe has nowhere to go
                process.stdin.close()
            if not kill and process.poll() is None:
                with contextlib.suppress(subprocess.TimeoutExpired):
                    process.wait(self.timeout)
        finally:                                   # a timeout, an interrupt while waiting, or ``kill``
            if process.poll() is None:
                process.kill()
                process.wait()


def encoder(path, size, *, ffmpeg_timeout=None, **options):
    """ffmpeg started to encode frames of ``size`` into ``path`` (:func:`ffmpeg_command`'s keywords), as
    ``(pipe, process)``: an :class:`FfmpegPipe` to send the frames down, and the process, whose
    ``mot_preview_log`` is the :class:`FfmpegLog` of its stderr.

    Raises OSError when ffmpeg cannot be started, RuntimeError when imageio-ffmpeg finds no binary.
    """
    command = ffmpeg_command(path, size, **options)
    # Its own process group, as imageio-ffmpeg starts it: a Ctrl-C at the terminal goes to us alone,
    # and our clean-up (FfmpegPipe) stops ffmpeg; it is not cut short half-way through a write.
    group = {} if os.name != "posix" else {"process_group": 0} if sys.version_info >= (3, 11) else \
        {"preexec_fn": os.setpgrp}
    process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                               **group)
    process.mot_preview_log = FfmpegLog(process.stderr)
    widen_pipe(process.stdin, 3 * size[0] * size[1])
    return FfmpegPipe(process, ffmpeg_timeout), process


#: The most a pipe to ffmpeg is widened to (bytes): Linux's limit for a process without
#: CAP_SYS_RESOURCE (``/proc/sys/fs/pipe-max-size``, 1 MiB by default).
PIPE_BYTES = 2**20


def widen_pipe(stream, frame_bytes: int) -> None:
    """Make the pipe behind ``stream`` hold a whole frame (up to :data:`PIPE_BYTES`) where the
    system allows (Linux's ``F_SETPIPE_SZ``); else leave it as it is. With the default 64 KiB a
    480 × 480 frame goes over in eleven pieces, each a wake-up of ffmpeg's reading thread and a
    wait of ours."""
    try:
        import fcntl
    except ImportError:                         # not POSIX
        return
    setsize = getattr(fcntl, "F_SETPIPE_SZ", None)
    if setsize is None:
        return
    with contextlib.suppress(OSError):
        fcntl.fcntl(stream.fileno(), setsize, min(max(frame_bytes, 2**16), PIPE_BYTES))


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
        """``codec``, ``pix_fmt_out`` and ``output_params`` for :func:`ffmpeg_command`."""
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
