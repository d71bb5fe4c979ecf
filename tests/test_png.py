"""The PNG encoder, checked byte by byte against the specification's layout and decoded by Pillow."""

import io
import logging
import os
import struct
import zlib

import numpy as np
import pytest
from PIL import Image

from preview.output import process as encoder
from preview.output.png import encode_png
from preview.output.registry import open_writer, write_frames


def chunks(data: bytes):
    """(type, payload) of each chunk after the signature, checking every CRC independently."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    at, out = 8, []
    while at < len(data):
        (length,) = struct.unpack(">I", data[at:at + 4])
        kind, payload = data[at + 4:at + 8], data[at + 8:at + 8 + length]
        (crc,) = struct.unpack(">I", data[at + 8 + length:at + 12 + length])
        assert crc == zlib.crc32(kind + payload)
        out.append((kind, payload))
        at += 12 + length
    assert at == len(data)
    return out


def test_layout_by_hand():
    pixels = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    parts = chunks(encode_png(pixels))
    assert [k for k, _ in parts] == [b"IHDR", b"IDAT", b"IEND"]
    assert parts[0][1] == struct.pack(">IIBBBBB", 3, 2, 8, 2, 0, 0, 0)     # 3 wide, 2 high, 8-bit RGB
    raw = zlib.decompress(parts[1][1])
    assert raw == b"\x00" + pixels[0].tobytes() + b"\x00" + pixels[1].tobytes()   # filter byte 0 per row
    assert parts[2][1] == b""


@pytest.mark.parametrize("shape", [(1, 1), (67, 101), (480, 480)])
def test_pillow_reads_back_the_same_pixels(shape):
    rng = np.random.default_rng(sum(shape))
    pixels = rng.integers(0, 256, size=shape + (3,), dtype=np.uint8)
    pixels[: shape[0] // 2] = (200, 40, 10)                                 # flat areas too
    with Image.open(io.BytesIO(encode_png(pixels))) as image:
        assert image.mode == "RGB" and image.size == (shape[1], shape[0])
        assert np.array_equal(np.asarray(image), pixels)


def test_refuses_what_is_not_rgb8():
    with pytest.raises(ValueError):
        encode_png(np.zeros((4, 4), np.uint8))
    with pytest.raises(ValueError):
        encode_png(np.zeros((4, 4, 3), np.float32))


def test_the_deflate_is_isal_where_it_is_installed():
    """isal is a dependency: the fast deflate must be the one in use (the zlib fallback is for
    platforms without its wheel), and its stream is one zlib decompresses."""
    from preview.output import png

    assert png.deflate.__module__.startswith("isal")
    pixels = np.random.default_rng(3).integers(0, 4, (40, 50, 3), dtype=np.uint8) * 60
    (_, ihdr), (_, idat), _ = chunks(encode_png(pixels))
    rows = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(40, 1 + 150)
    assert (rows[:, 0] == 0).all() and np.array_equal(rows[:, 1:].reshape(40, 50, 3), pixels)


# ----------------------------------------------------------------------------
# A PNG sequence written over a longer one: the earlier run's extra frames go, with a warning, and
# nothing else in the directory is touched; the same through the encoding process.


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
