"""A PNG sequence written over a longer one: the earlier run's extra frames go, with a warning, and
nothing else in the directory is touched; the same through the encoding process."""

import logging
import os

import numpy as np
import pytest

from preview.output import process as encoder
from preview.output.registry import open_writer, write_frames


def frames(n, value=0):
    return [np.full((8, 8, 3), value + i, np.uint8) for i in range(n)]


@pytest.mark.parametrize("apart", [False, True])
def test_a_shorter_run_removes_the_longer_runs_extra_frames(tmp_path, caplog, apart):
    target = tmp_path / "frames"
    write_frames(frames(5), open_writer(str(target), "png-dir", fps=30, loop=False))
    (target / "notes.txt").write_text("mine")
    (target / "frame_00007.png").write_bytes(b"not one of ours: another width")
    (target / "frame_0009.png").mkdir()                       # a directory is never removed
    caplog.set_level(logging.WARNING, logger="preview")
    if apart:
        process = encoder.EncodingProcess().open(str(target), "png-dir", fps=30, loop=False)
        encoder.write_drawn(((f, None) for f in frames(3, 100)), process)
    else:
        write_frames(frames(3, 100), open_writer(str(target), "png-dir", fps=30, loop=False))
    assert sorted(os.listdir(target)) == sorted(["frame_0000.png", "frame_0001.png", "frame_0002.png",
                                                 "frame_00007.png", "frame_0009.png", "notes.txt"])
    assert [r.getMessage() for r in caplog.records] == [
        f"{target}: removed 2 frames of an earlier, longer run (frame_0003.png … frame_0004.png)"]


def test_a_pattern_keeps_numbers_before_its_first_and_other_names(tmp_path, caplog):
    pattern = str(tmp_path / "walk_%03d.png")
    for name in ("walk_000.png", "walk_001.png", "walk_002.png", "walk_010.png", "run_005.png"):
        (tmp_path / name).write_bytes(b"old")
    caplog.set_level(logging.WARNING, logger="preview")
    write_frames(frames(2), open_writer(pattern, "png-pattern", fps=30, loop=False))
    assert sorted(os.listdir(tmp_path)) == ["run_005.png", "walk_000.png", "walk_001.png"]
    assert (tmp_path / "walk_000.png").read_bytes() != b"old"
    assert "removed 2 frames" in caplog.text and "walk_002.png … walk_010.png" in caplog.text


def test_a_run_as_long_or_longer_warns_nothing(tmp_path, caplog):
    target = tmp_path / "frames"
    write_frames(frames(3), open_writer(str(target), "png-dir", fps=30, loop=False))
    caplog.set_level(logging.WARNING, logger="preview")
    write_frames(frames(4), open_writer(str(target), "png-dir", fps=30, loop=False))
    assert len(os.listdir(target)) == 4 and caplog.records == []
