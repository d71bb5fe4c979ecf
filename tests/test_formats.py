"""MP4, WebP, APNG and contact sheets: written, then read back with imageio-ffmpeg and Pillow."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from PIL import Image

from conftest import ROOT, assert_one_line_error, run_main
from preview.errors import OutputError
from preview.output.mp4 import even_size
from preview.output.registry import open_writer, output_kind, write_frames
from preview.output.sheet import SheetWriter, sheet_layout
from support.images import Boom, failing, moving_square, read_animation, read_video

ASSETS = ROOT / "assets"


def test_mp4_is_h264_yuv420p_at_the_frame_rate(tmp_path):
    frames = moving_square(6, size=(48, 64))
    path = tmp_path / "a.mp4"
    writer = open_writer(str(path), "mp4", fps=30, loop=True)
    assert write_frames(frames, writer) == 6 and not writer.padded
    meta, back = read_video(path)
    assert meta["codec"] == "h264" and meta["pix_fmt"].startswith("yuv420p")
    assert meta["fps"] == 30 and meta["size"] == (64, 48) and len(back) == 6
    assert meta["duration"] == pytest.approx(6 / 30, abs=0.01)
    for original, decoded in zip(frames, back):   # lossy, but the moving square is where it was
        assert np.abs(original.astype(int) - decoded).mean() < 6
    assert np.abs(back[0].astype(int) - back[5]).max() > 100


def test_mp4_pads_odd_sizes_and_follows_fps(tmp_path):
    frames = [f[:47, :63] for f in moving_square(5, size=(48, 64))]
    path = tmp_path / "odd.mp4"
    writer = open_writer(str(path), "mp4", fps=12, loop=False)
    write_frames(frames, writer)
    assert writer.padded and even_size(63, 47) == (64, 48)
    meta, back = read_video(path)
    assert meta["size"] == (64, 48) and meta["fps"] == 12 and len(back) == 5
    assert meta["duration"] == pytest.approx(5 / 12, abs=0.01)
    # The added column and row repeat the picture's edge.
    assert np.abs(back[0][:47, 63].astype(int) - back[0][:47, 62]).mean() < 6
    assert np.abs(back[0][47, :63].astype(int) - back[0][46, :63]).mean() < 6


@pytest.mark.parametrize("kind, name, format_", [("webp", "a.webp", "WEBP"), ("apng", "a.apng", "PNG"),
                                                 ("apng", "a.png", "PNG")])
@pytest.mark.parametrize("loop", [True, False])
def test_animations_are_exact_and_keep_time_and_loop(tmp_path, kind, name, format_, loop):
    frames = moving_square(7)
    path = tmp_path / name
    write_frames(frames, open_writer(str(path), output_kind(str(path), "apng" if name == "a.png" else None),
                                     fps=30, loop=loop))
    back, durations, loop_flag, read_format = read_animation(path)
    assert read_format == format_ and len(back) == 7 and back[0].shape == frames[0].shape
    for original, decoded in zip(frames, back):   # lossless: the flat colours come back exactly
        assert np.array_equal(original, decoded)
    assert sum(durations) == pytest.approx(7000 / 30, abs=1.0)
    assert all(d == pytest.approx(1000 / 30, abs=1.0) for d in durations)
    assert loop_flag == (0 if loop else 1)   # 0: forever, 1: play once


@pytest.mark.parametrize("fps", [30, 24, 12.5])
def test_webp_frame_times_lie_on_the_exact_timeline_in_whole_milliseconds(tmp_path, fps):
    """Frame i starts at round(i · 1000 / fps) ms, the last ends at round(n · 1000 / fps): at 30 fps
    33, 34, 33 ms (libwebp's encoder at ffmpeg's default time base would truncate: 33, 33, 34)."""
    path = tmp_path / "t.webp"
    write_frames(moving_square(7), open_writer(str(path), "webp", fps=fps, loop=True))
    durations = read_animation(path)[1]
    starts = [round(i * 1000 / fps) for i in range(8)]
    assert durations == [b - a for a, b in zip(starts, starts[1:])]


def test_apng_delay_is_an_exact_thirtieth(tmp_path):
    path = tmp_path / "t.apng"
    write_frames(moving_square(3), open_writer(str(path), "apng", fps=30, loop=True))
    data = path.read_bytes()
    at = data.index(b"fcTL")
    numerator, denominator = int.from_bytes(data[at + 24:at + 26], "big"), int.from_bytes(data[at + 26:at + 28], "big")
    assert (numerator, denominator) == (1, 30)


@pytest.mark.parametrize("kind, name", [("mp4", "out.mp4"), ("webp", "out.webp"), ("apng", "out.png"),
                                        ("sheet", "sheet.png")])
def test_failure_midway_leaves_earlier_output_and_no_temporary_file(tmp_path, kind, name):
    target = str(tmp_path / name)
    frames = moving_square(6)
    labels = [str(i) for i in range(6)]
    write_frames(frames[:3], open_writer(target, kind, fps=30, loop=True, labels=labels[:3]))
    before = {p: open(os.path.join(tmp_path, p), "rb").read() for p in os.listdir(tmp_path)}
    with pytest.raises(Boom):
        write_frames(failing(frames[::-1], 4), open_writer(target, kind, fps=30, loop=True, labels=labels))
    after = {p: open(os.path.join(tmp_path, p), "rb").read() for p in os.listdir(tmp_path)}
    assert after == before


def test_output_kinds_of_the_new_formats():
    assert output_kind("a.MP4") == "mp4" and output_kind("a.webp") == "webp" and output_kind("a.apng") == "apng"
    assert output_kind("a.png", "apng") == "apng" and output_kind("a.png") == "png"
    with pytest.raises(OutputError, match=r"\.mp4"):
        output_kind("a.avi")


def test_sheet_layout_and_tiles(tmp_path):
    frames = moving_square(5, size=(30, 40))
    labels = [f"frame {i * 3}" for i in range(5)]
    path = tmp_path / "sheet.png"
    write_frames(frames, SheetWriter(str(path), labels))
    with Image.open(path) as im:
        layout = json.loads(im.text["mot-preview"])
        sheet = np.asarray(im.convert("RGB"))
    assert layout["tile"] == [40, 30] and layout["columns"] == 3 and layout["labels"] == labels
    size, boxes = sheet_layout(5, (40, 30), caption=sheet.shape[0] // 2 - 30 - 2)
    assert (sheet.shape[1], sheet.shape[0]) == size and [list(b) for b in boxes] == layout["boxes"]
    tiles = [sheet[t:b, l:r] for l, t, r, b in layout["boxes"]]
    for tile, frame in zip(tiles, frames):
        assert np.array_equal(tile, frame)
    for l, _, r, b in layout["boxes"]:    # a caption under every tile
        assert (sheet[b:b + 12, l:r] < 128).any()
    assert not (sheet[boxes[-1][1]:, boxes[-1][2] + 4:] < 250).any()   # the empty sixth cell stays blank


def test_sheet_refuses_absurd_counts(tmp_path):
    with pytest.raises(OutputError, match="1..400"):
        SheetWriter(str(tmp_path / "s.png"), [])


# ----------------------------------------------------------------------------------------------
# Through the command line, with the bundled wolf at 64 × 64


def render(tmp_path, *args):
    return run_main(ASSETS / "motions" / "wolf_trot.mot", "--skeleton", ASSETS / "skeletons" / "wolf.json",
               "--size", "64x64", *args, cwd=tmp_path)


def test_cli_sheet_of_evenly_spaced_captioned_frames(tmp_path):
    proc = render(tmp_path, "--sheet", "4", "-o", "sheet.png")
    assert proc.returncode == 0, proc.stderr
    assert "4 frames of 64×64 in a 2×2 grid" in proc.stderr
    with Image.open(tmp_path / "sheet.png") as im:
        layout = json.loads(im.text["mot-preview"])
        sheet = np.asarray(im.convert("RGB"))
    assert layout["labels"] == ["frame 0", "frame 8", "frame 16", "frame 24"] and layout["tile"] == [64, 64]
    tiles = [sheet[t:b, l:r].astype(int) for l, t, r, b in layout["boxes"]]
    assert len(tiles) == 4
    for i in range(3):   # the legs moved from one tile to the next (frame 24 closes the loop: it is frame 0)
        assert np.abs(tiles[i] - tiles[i + 1]).max() > 40, i


def test_cli_mp4_notes_the_padding_and_webp_follows_fps(tmp_path):
    proc = render(tmp_path, "--size", "65x64", "-o", "odd.mp4")
    assert proc.returncode == 0, proc.stderr
    assert "warning" in proc.stderr and "65×64 is padded to 66×64" in proc.stderr
    assert read_video(tmp_path / "odd.mp4")[0]["size"] == (66, 64)
    proc = render(tmp_path, "--fps", "15", "--no-loop", "-o", "slow.webp")
    assert proc.returncode == 0, proc.stderr
    frames, durations, loop, _ = read_animation(tmp_path / "slow.webp")
    assert len(frames) == 13 and loop == 1 and all(d == pytest.approx(1000 / 15, abs=1) for d in durations)
    assert frames[0].shape == (64, 64, 3)


def test_cli_format_apng_with_a_png_name(tmp_path):
    proc = render(tmp_path, "--end", "4", "--format", "apng", "-o", "anim.png")
    assert proc.returncode == 0, proc.stderr
    assert "loops" in proc.stderr
    frames, durations, loop, fmt = read_animation(tmp_path / "anim.png")
    assert fmt == "PNG" and len(frames) == 5 and loop == 0


@pytest.mark.parametrize("args, needle", [(["--sheet", "4", "-o", "sheet.gif"], "ending in .png"),
                                          (["--sheet", "0", "-o", "sheet.png"], "at least 1"),
                                          (["--sheet", "4", "--format", "gif", "-o", "s.png"], "leave out --format")])
def test_cli_sheet_errors(tmp_path, args, needle):
    proc = run_main(ASSETS / "motions" / "wolf_trot.mot", "--skeleton", ASSETS / "skeletons" / "wolf.json",
                    *args, cwd=tmp_path)
    assert_one_line_error(proc, needle)
    assert not any(tmp_path.iterdir())
