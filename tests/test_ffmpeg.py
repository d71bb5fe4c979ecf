"""The ffmpeg process is ours: started with the arguments imageio-ffmpeg's write_frames would give it, in
a process group of its own, its stderr kept for our one-line errors, ended as write_frames ends it."""

from __future__ import annotations

import os
import subprocess
import types

import imageio_ffmpeg
import numpy as np
import pytest

from preview.output import ffmpeg

try:
    import fcntl
except ImportError:                 # not POSIX
    fcntl = None
from preview.output.mp4 import Mp4Writer
from preview.output.webp import WebpWriter


def write_frames_command(monkeypatch, path, size, **options) -> list[str]:
    """The arguments imageio-ffmpeg's own write_frames starts ffmpeg with (caught, never run)."""
    import imageio_ffmpeg._io as io

    imageio_ffmpeg.get_ffmpeg_exe()            # found before its subprocess is taken away
    started = []

    class Caught:
        def __init__(self, command, **kwargs):
            started.append(command)
            self.stdin = self.stdout = self

        def poll(self):
            return 0

        def write(self, data):
            pass

        def close(self):
            pass

    monkeypatch.setattr(io, "subprocess", types.SimpleNamespace(Popen=Caught, PIPE=subprocess.PIPE))
    generator = imageio_ffmpeg.write_frames(path, size, **options)
    generator.send(None)
    generator.send(b"")
    generator.close()
    monkeypatch.undo()
    return started[0]


def writer_options(writer, size):
    """What FfmpegWriter._open gives :func:`ffmpeg.encoder` for frames of ``size``."""
    return dict(fps=float(writer.fps), pix_fmt_in="rgb24", quality=None, macro_block_size=1,
                ffmpeg_log_level="error", **writer.ffmpeg_options()), writer.encoded_size(*size)


@pytest.mark.parametrize("writer", [Mp4Writer("a.mp4", 30), WebpWriter("a.webp", 29.97), Mp4Writer("a.mp4", 12.5)],
                         ids=["mp4", "webp", "mp4-12.5"])
@pytest.mark.parametrize("size", [(64, 48), (65, 47)])
def test_our_writers_start_ffmpeg_as_write_frames_would(monkeypatch, writer, size):
    options, encoded = writer_options(writer, size)
    assert ffmpeg.ffmpeg_command("/tmp/a.part", encoded, **options) == \
        write_frames_command(monkeypatch, "/tmp/a.part", encoded, **options)


@pytest.mark.parametrize("options", [dict(codec="libx264"), dict(codec="mpeg4", quality=7, input_params=["-an"]),
                                     dict(codec="libx264", bitrate="1M", output_params=["-f", "mp4"]),
                                     dict(codec="mpeg4", fps=24000 / 1001, macro_block_size=8)])
def test_every_keyword_means_what_it_means_to_write_frames(monkeypatch, options):
    assert ffmpeg.ffmpeg_command("/tmp/b.mp4", (65, 47), **options) == \
        write_frames_command(monkeypatch, "/tmp/b.mp4", (65, 47), **options)


def start(path, size=(16, 16)):
    return ffmpeg.encoder(str(path), size, fps=30.0, codec="libx264", pix_fmt_out="yuv420p", quality=None,
                          macro_block_size=1, ffmpeg_log_level="error", output_params=["-f", "mp4"])


def test_ffmpeg_runs_in_a_process_group_of_its_own_and_finishes_when_closed(tmp_path):
    pipe, process = start(tmp_path / "a.part")
    try:
        assert os.getpgid(process.pid) == process.pid != os.getpgid(0)     # a Ctrl-C at the terminal is ours
        for value in (0, 120, 240):
            pipe.send(np.full((16, 16, 3), value, np.uint8))
    finally:
        pipe.close()
    pipe.close()                                                             # again: nothing happens
    assert process.returncode == 0 and (tmp_path / "a.part").stat().st_size > 0
    assert process.stdin.closed and process.mot_preview_log.text() == ""


def test_a_failed_write_waits_for_ffmpeg_and_its_log_says_why(tmp_path):
    pipe, process = ffmpeg.encoder(str(tmp_path / "a.part"), (16, 16), fps=30.0, codec="no-such-encoder",
                                   quality=None, macro_block_size=1, ffmpeg_log_level="error",
                                   output_params=["-f", "mp4"])
    with pytest.raises(OSError):
        for _ in range(2000):                              # until the pipe breaks: ffmpeg has given up
            pipe.send(np.zeros((16, 16, 3), np.uint8))
    assert process.returncode not in (None, 0)
    assert "Unknown encoder 'no-such-encoder'" in ffmpeg.failure(process, "Broken pipe")
    with pytest.raises(OSError, match="closed"):
        pipe.send(np.zeros((16, 16, 3), np.uint8))


def test_an_interrupt_while_writing_kills_ffmpeg(tmp_path):
    pipe, process = start(tmp_path / "a.part")
    real = process.stdin

    class Interrupted:
        def write(self, data):
            raise KeyboardInterrupt

        def close(self):
            real.close()

    process.stdin = Interrupted()
    with pytest.raises(KeyboardInterrupt):
        pipe.send(np.zeros((16, 16, 3), np.uint8))
    assert process.returncode == -9 and real.closed


@pytest.mark.skipif(not hasattr(fcntl, "F_GETPIPE_SZ"), reason="pipe sizes are Linux's (F_SETPIPE_SZ)")
def test_the_pipe_to_ffmpeg_holds_a_whole_frame_up_to_the_limit(tmp_path):
    def pipe_size(size):
        pipe, process = ffmpeg.encoder(str(tmp_path / "a.mp4"), size, codec="libx264")
        try:
            return fcntl.fcntl(process.stdin.fileno(), fcntl.F_GETPIPE_SZ)
        finally:
            process.kill()
            pipe.close()

    assert pipe_size((480, 480)) >= 480 * 480 * 3              # one write a frame, not eleven of 64 KiB
    assert pipe_size((1920, 1080)) == ffmpeg.PIPE_BYTES        # no more than an unprivileged process may ask


@pytest.mark.skipif(not hasattr(fcntl, "F_GETPIPE_SZ"), reason="pipe sizes are Linux's (F_SETPIPE_SZ)")
def test_a_pipe_the_system_will_not_widen_is_left_as_it_is_and_still_carries_the_frames(tmp_path, monkeypatch):
    real = fcntl.fcntl

    def refuse(fd, command, *rest):
        if command == fcntl.F_SETPIPE_SZ:
            raise PermissionError(1, "Operation not permitted")      # over the user's pipe quota
        return real(fd, command, *rest)

    monkeypatch.setattr(fcntl, "fcntl", refuse)
    target = tmp_path / "a.mp4"
    pipe, process = ffmpeg.encoder(str(target), (48, 32), codec="libx264")
    fresh, other = os.pipe()
    default = real(fresh, fcntl.F_GETPIPE_SZ)
    os.close(fresh), os.close(other)
    assert real(process.stdin.fileno(), fcntl.F_GETPIPE_SZ) == default          # left as the system made it
    for value in (0, 120, 240):
        pipe.send(np.full((32, 48, 3), value, np.uint8))
    pipe.close()
    assert process.returncode == 0 and target.stat().st_size > 0
