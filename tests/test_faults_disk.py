"""A full disk, tried for real (a small tmpfs, when the tests run as root) and faked in-process:
one line naming the output, no temporary file left however the clean-up fails, earlier output kept."""

from __future__ import annotations

import errno
import io
import os
import subprocess
import uuid

import numpy as np
import pytest

from conftest import ROOT, assert_one_line_error, run_main

WOLF = ROOT / "assets/skeletons/wolf.json"
TROT = ROOT / "assets/motions/wolf_trot.mot"
IDLE = ROOT / "assets/motions/wolf_idle.mot"


@pytest.fixture
def small_disk(tmp_path):
    """A directory on its own 64 KiB tmpfs, unmounted afterwards; skipped where mount is not permitted."""
    mountpoint = tmp_path / f"disk-{uuid.uuid4().hex[:8]}"
    mountpoint.mkdir()
    if os.geteuid() != 0:
        pytest.skip("a real full disk needs root to mount a small tmpfs; the in-process fakes below still run")
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mountpoint)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.skip(f"mount -t tmpfs is not permitted here: {proc.stderr.strip()}")
    try:
        yield mountpoint
    finally:
        subprocess.run(["umount", "-l", str(mountpoint)], check=False)


def leftovers(directory) -> list[str]:
    return sorted(p for p in os.listdir(directory) if p.endswith(".part") or p.startswith("."))


@pytest.mark.parametrize("name", ["a.gif", "a.mp4", "a.webp", "frames/"])
def test_a_full_disk_is_one_line_naming_the_output_and_leaves_nothing(small_disk, name):
    earlier = small_disk / "earlier.gif"
    earlier.write_bytes(b"earlier output")
    target = small_disk / name
    size = "256x256" if name != "a.mp4" else "480x480"
    proc = run_main(TROT, "--skeleton", WOLF, "-o", str(target) + ("/" if name.endswith("/") else ""),
                    "--size", size, "-q")
    assert_one_line_error(proc, str(small_disk / name.rstrip("/")), "disk full")
    assert "Broken pipe" not in proc.stderr and "ffmpeg version" not in proc.stderr
    assert leftovers(small_disk) == [] and sorted(os.listdir(small_disk)) == ["earlier.gif"]
    assert earlier.read_bytes() == b"earlier output"


def test_a_batch_on_a_full_disk_names_each_output(small_disk):
    out = small_disk / "out"
    proc = run_main(TROT, IDLE, "--skeleton", WOLF, "-o", out, "--size", "256x256")
    assert proc.returncode == 2
    lines = proc.stdout.splitlines()
    assert len(lines) == 2
    for line, stem in zip(lines, ["wolf_trot", "wolf_idle"]):
        assert f"{out}/{stem}.gif: cannot write: disk full" in line, line
    assert not out.exists() or leftovers(out) == []


# ----------------------------------------------------------------------- faked in-process


class FullDisk(io.RawIOBase):
    """A file that takes ``room`` bytes, then fails every write and every flush with ENOSPC."""

    def __init__(self, path, room):
        self.path, self.room = path, room
        open(path, "wb").close()

    def writable(self):
        return True

    def write(self, data):
        if len(data) > self.room:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self.room -= len(data)
        return len(data)


def full_open(room):
    def fake_open(path, mode="r", *args, **kwargs):
        assert "b" in mode and "w" in mode
        return io.BufferedWriter(FullDisk(path, room), buffer_size=8192)
    return fake_open


@pytest.mark.parametrize("room", [0, 10_000, 30_000])
def test_the_gif_temporary_file_goes_even_when_closing_it_fails_too(tmp_path, monkeypatch, room):
    from preview.errors import OutputError
    from preview.output import gif
    from preview.output import registry as write

    monkeypatch.setattr(gif, "open", full_open(room), raising=False)
    frames = [np.random.default_rng(i).integers(0, 255, (64, 64, 3), dtype=np.uint8) for i in range(8)]
    target = str(tmp_path / "a.gif")
    for background in (True, False):
        writer = write.open_writer(target, "gif", fps=30, loop=True, palette_frames=frames[:2])
        with pytest.raises(OutputError, match="disk full") as caught:
            write.write_frames(frames, writer, background=background)
        assert caught.value.file == target
        assert os.listdir(tmp_path) == []


def test_clean_up_survives_a_failing_unlink(tmp_path, monkeypatch):
    from preview.errors import OutputError
    from preview.files import oserror
    from preview.output import registry as write

    def add(self, frame):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    real_unlink = os.unlink

    def unlink(path, *a, **k):
        real_unlink(path)
        raise OSError(errno.EIO, "I/O error")        # removed, but says it failed: the first error wins

    monkeypatch.setattr(write.PngWriter, "add", add)
    monkeypatch.setattr(oserror.os, "unlink", unlink)
    with pytest.raises(OutputError, match="disk full"):
        write.write_frames([np.zeros((16, 16, 3), np.uint8)], write.open_writer(str(tmp_path / "f_%04d.png"),
                                                                               "png-pattern", fps=30, loop=False))


def test_an_atomic_write_on_a_full_disk_names_the_file(tmp_path, monkeypatch):
    from preview.errors import OutputError
    from preview.files import atomic

    monkeypatch.setattr(atomic, "open", full_open(10), raising=False)
    target = tmp_path / "bones.json"
    target.write_text("earlier")
    with pytest.raises(OutputError, match="disk full") as caught:
        atomic.write_bytes_atomically(str(target), b"x" * 100_000)
    assert caught.value.file == str(target)
    assert os.listdir(tmp_path) == ["bones.json"] and target.read_text() == "earlier"


def test_mp4_failure_is_ffmpegs_reason_in_one_line_and_its_log_is_not_printed(tmp_path, capfd):
    from preview.output.ffmpeg import failure

    class Process:
        class mot_preview_log:
            @staticmethod
            def text():
                return ("[out#0/mp4 @ 0x55] Error writing trailer: No space left on device\n"
                        "[aost#0:0/libx264 @ 0x55] Error submitting a packet to the muxer\nConversion failed!")

    assert failure(Process, "Broken pipe") == "disk full (No space left on device)"
    Process.mot_preview_log.text = staticmethod(lambda: "Unknown encoder 'libx265'\nsecond line")
    assert failure(Process, "x") == "ffmpeg: Unknown encoder 'libx265'"
    assert failure(None, "Broken\npipe") == "Broken\\npipe"


def test_a_path_with_a_newline_stays_on_one_line(tmp_path):
    target = tmp_path / "new\nline" / "a.gif"
    proc = run_main(TROT, "--skeleton", WOLF, "-o", target, "--size", "32x32")
    assert_one_line_error(proc, "new\\nline", "does not exist")


def test_one_line_escapes_control_characters_only():
    from preview.files.oserror import one_line

    assert one_line("a\nb\tc\x1b[31m é ×") == "a\\nb\\tc\\x1b[31m é ×"


def test_a_report_on_a_full_disk_names_the_picture_it_could_not_write(tmp_path, monkeypatch):
    """A failing check's pictures (Pillow's write fails with no file name of its own)."""
    from PIL import Image

    from conftest import ROOT, assert_one_line_error, run_main

    wolf, idle = ROOT / "assets/skeletons/wolf.json", ROOT / "assets/motions/wolf_idle.mot"
    golden, report = tmp_path / "golden", tmp_path / "report"
    assert run_main("check", idle, "--skeleton", wolf, "--golden", golden, "--update", "--size", "16x16",
                    "--frames", "0").returncode == 0
    Image.new("RGB", (16, 16), (255, 0, 0)).save(golden / "frame_0000.png")      # the check now fails

    def save(self, fp, *args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    monkeypatch.setattr(Image.Image, "save", save)
    proc = run_main("check", idle, "--skeleton", wolf, "--golden", golden, "--report", report)
    assert_one_line_error(proc, str(report / "frame_0_expected.png"), "disk full")
