"""Frame writers: GIF timing, loop flag, palette, PNG sequences, and outputs that are never half-written."""

from __future__ import annotations

import os

import numpy as np
import pytest
from PIL import Image

from preview.errors import OutputError
from preview.output.gif import gif_delays_cs
from preview.output.registry import check_output_path, open_writer, output_kind, write_frames
from support.images import Boom, failing, moving_square, read_gif


def test_delays_average_a_thirtieth_of_a_second():
    delays = gif_delays_cs(30, 30)
    assert sorted(set(delays)) == [3, 4] and sum(delays) == 100
    assert gif_delays_cs(3, 30) in ([3, 3, 4], [3, 4, 3], [4, 3, 3])
    assert gif_delays_cs(4, 10) == [10, 10, 10, 10]
    assert min(gif_delays_cs(10, 200)) == 2  # never below what browsers honour


def test_gif_frames_delays_and_loop(tmp_path):
    frames = moving_square()
    path = str(tmp_path / "a.gif")
    write_frames(frames, open_writer(path, "gif", fps=30, loop=True, palette_frames=frames[::4]))
    back, delays, loop = read_gif(path)
    assert len(back) == len(frames) and loop == 0
    assert sum(delays) / len(delays) == pytest.approx(1000 / 30, abs=0.5) and set(delays) <= {30, 40}
    for original, decoded in zip(frames, back):  # flat colours survive the palette exactly
        assert np.array_equal(original, decoded)


def test_gif_that_plays_once_has_no_loop_extension(tmp_path):
    path = str(tmp_path / "once.gif")
    frames = moving_square(3)
    write_frames(frames, open_writer(path, "gif", fps=30, loop=False, palette_frames=frames))
    _, _, loop = read_gif(path)
    assert loop is None
    assert b"NETSCAPE2.0" not in open(path, "rb").read()


def test_identical_frames_keep_their_time(tmp_path):
    path = str(tmp_path / "still.gif")
    frames = [moving_square(1)[0]] * 6
    write_frames(frames, open_writer(path, "gif", fps=30, loop=True, palette_frames=frames[:1]))
    back, delays, _ = read_gif(path)
    assert len(back) == 6 and sum(delays) == 200


def test_png_directory_and_pattern(tmp_path):
    frames = moving_square(5)
    out = tmp_path / "frames"
    write_frames(frames, open_writer(str(out), "png-dir", fps=30, loop=False))
    assert sorted(os.listdir(out)) == [f"frame_{i:04d}.png" for i in range(5)]
    assert np.array_equal(np.asarray(Image.open(out / "frame_0003.png")), frames[3])
    pattern = str(tmp_path / "f_%03d.png")
    write_frames(frames[:2], open_writer(pattern, "png-pattern", fps=30, loop=False))
    assert (tmp_path / "f_000.png").exists() and (tmp_path / "f_001.png").exists()


@pytest.mark.parametrize("kind, name", [("gif", "out.gif"), ("png-dir", "frames"), ("png-pattern", "f_%02d.png")])
def test_failure_midway_leaves_earlier_output_and_no_temporary_file(tmp_path, kind, name):
    target = str(tmp_path / name)
    frames = moving_square(6)
    write_frames(frames[:3], open_writer(target, kind, fps=30, loop=True, palette_frames=frames))
    before = {p: open(os.path.join(r, p), "rb").read() for r, _, fs in os.walk(tmp_path) for p in fs}
    with pytest.raises(Boom):
        write_frames(failing(frames[::-1], 4), open_writer(target, kind, fps=30, loop=True, palette_frames=frames))
    after = {p: open(os.path.join(r, p), "rb").read() for r, _, fs in os.walk(tmp_path) for p in fs}
    assert after == before  # same files, same bytes, no *.part left


def test_output_kinds():
    assert output_kind("a.GIF") == "gif"
    assert output_kind("x/out_%04d.png") == "png-pattern"
    assert output_kind("still.png") == "png"
    assert output_kind("frames/") == "png-dir"
    assert output_kind("a.gif", "png-dir") == "png-dir"
    with pytest.raises(OutputError, match="extension"):
        output_kind("a.bmpx")


def test_output_path_checks(tmp_path):
    with pytest.raises(OutputError, match="does not exist"):
        check_output_path(str(tmp_path / "missing" / "a.gif"), "gif")
    with pytest.raises(OutputError, match="is a directory"):
        check_output_path(str(tmp_path), "gif")
    motion = tmp_path / "in.gif"
    motion.write_bytes(b"x")
    with pytest.raises(OutputError, match="input"):
        check_output_path(str(motion), "gif", inputs=[str(motion)])
    check_output_path(str(tmp_path / "new.gif"), "gif", inputs=[str(motion)])
    check_output_path(str(tmp_path / "newdir"), "png-dir")


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_unwritable_directory(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    with pytest.raises(OutputError, match="permission"):
        check_output_path(str(locked / "a.gif"), "gif")


def test_unwritable_directory_in_process(tmp_path, monkeypatch):
    # As root every directory is writable; simulate what access() says for an ordinary user.
    monkeypatch.setattr(os, "access", lambda path, mode: False)
    with pytest.raises(OutputError, match="permission denied"):
        check_output_path(str(tmp_path / "a.gif"), "gif")


def test_output_file_mode_follows_the_umask(tmp_path):
    path = str(tmp_path / "m.gif")
    frames = moving_square(2)
    old = os.umask(0o022)
    try:
        write_frames(frames, open_writer(path, "gif", fps=30, loop=True, palette_frames=frames))
    finally:
        os.umask(old)
    assert os.stat(path).st_mode & 0o777 == 0o644
