"""Input that used to end in a traceback or a numpy warning: each is one line now, exit 2 (or a warning)."""

from __future__ import annotations

import json
import struct
import zlib

import numpy as np
import pytest

from conftest import ROOT, assert_one_line_error, run_main
from preview.mot.motion import Curve, Motion
from preview.mot.write import write_mot
from support.chains import chain

WOLF = ROOT / "assets/skeletons/wolf.json"
TROT = ROOT / "assets/motions/wolf_trot.mot"


def write_json(path, doc):
    path.write_text(json.dumps(doc))
    return path


def long_motion(tmp_path, frames: int):
    path = tmp_path / "long.mot"
    path.write_bytes(write_mot(Motion(frames, True, [Curve.make(-1, "full", "rotation.y", [0, frames - 1],
                                                                [0.0, 1.0])])))
    return path


# ----------------------------------------------------------------------- skeletons


def test_a_skeleton_that_draws_no_bone_is_one_line(tmp_path):
    doc = chain(3)
    for bone in doc["bones"]:
        bone["draw"] = False
    skeleton = write_json(tmp_path / "none.json", doc)
    out = tmp_path / "a.gif"
    proc = run_main(TROT, "--skeleton", skeleton, "-o", out, "--size", "32x32", "-q")
    assert_one_line_error(proc, "none.json", "$.bones", '"draw": false')
    assert not out.exists()
    # dump has nothing to draw and still works
    assert run_main("dump", TROT, "--skeleton", skeleton).returncode == 0


def test_the_library_refuses_it_too():
    from preview.errors import SkeletonError
    from preview.render.motion import drawn_figure
    from preview.skeletons.schema import parse_skeleton

    doc = chain(2)
    for bone in doc["bones"]:
        bone["draw"] = False
    with pytest.raises(SkeletonError, match="nothing to draw"):
        drawn_figure(np.zeros((1, 2, 3)), parse_skeleton(doc))


def test_frames_times_bones_beyond_the_limit_are_refused_before_allocating(tmp_path):
    from preview.posing.posed import MAX_JOINT_FRAMES

    bones = 1024
    frames = MAX_JOINT_FRAMES // bones + 1
    assert frames <= 65_535                                      # both within the documented limits
    skeleton = write_json(tmp_path / "big.json", chain(bones))
    motion = long_motion(tmp_path, frames)
    for command in (["dump"], ["render"]):
        proc = run_main(*command, motion, "--skeleton", skeleton, *(["-o", tmp_path / "a.gif"]
                                                                    if command == ["render"] else []))
        assert_one_line_error(proc, "long.mot", f"{frames} frames × {bones} bones", "fewer")
    assert not (tmp_path / "a.gif").exists()


def test_the_limit_is_checked_before_the_pose_is_allocated(tmp_path):
    import tracemalloc

    from preview.posing.posed import PoseError, pose_motion
    from preview.skeletons.schema import parse_skeleton

    skeleton = parse_skeleton(chain(2048))
    motion = Motion(65_535, True, [])
    tracemalloc.start()
    try:
        with pytest.raises(PoseError):
            pose_motion(motion, skeleton, warn=None)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 16 * 2**20, peak          # the pose alone would be 3 GiB


@pytest.mark.parametrize("first, where", [
    ({"translation": [1e308, 1e308, 1e308]}, "$.bones[1].translation[0]"),
    ({"scale": [1e300, 1e300, 1e300]}, "$.bones[1].scale[0]"),
])
def test_extreme_skeleton_numbers_are_words_not_numpy_warnings(tmp_path, first, where):
    """A rest pose no picture can hold is the skeleton's error, at its JSON path, for every command."""
    doc = chain(4, **first)
    doc["bones"][2].update(first)                 # two in a row: the product would overflow
    skeleton = write_json(tmp_path / "x.json", doc)
    motion = long_motion(tmp_path, 3)
    for command in ([motion, "--skeleton", skeleton, "-o", tmp_path / "a.gif", "--size", "32x32", "-q"],
                    ["dump", motion, "--skeleton", skeleton]):
        with _no_numpy_warnings():
            proc = run_main(*command)
        assert_one_line_error(proc, "x.json", where, "expected at most")


class _no_numpy_warnings:
    """Fail if numpy warns inside the block (the CLI must say it in words)."""

    def __enter__(self):
        import warnings

        self._catch = warnings.catch_warnings()
        self._catch.__enter__()
        warnings.simplefilter("error", RuntimeWarning)

    def __exit__(self, *exc):
        self._catch.__exit__(*exc)


def test_a_huge_radius_is_clamped_with_a_warning():
    from preview.render.motion import drawn_figure
    from preview.skeletons.schema import parse_skeleton

    skeleton = parse_skeleton(chain(3, radius=1e308))
    positions = np.array([[[0, 0, 0], [0, 0.1, 0], [0, 0.2, 0]]], dtype=np.float64)
    said = []
    _, _, _, radii = drawn_figure(positions, skeleton, said.append)
    assert radii[1] == pytest.approx(0.2) and np.isnan(radii[0])
    assert len(said) == 1 and "radius 1e+308 of 'b1'" in said[0] and "drawn at 0.2" in said[0]


def test_a_huge_radius_renders_a_figure_not_a_blank_picture(tmp_path):
    skeleton = write_json(tmp_path / "r.json", chain(3, radius=1e308))
    out = tmp_path / "a.png"
    proc = run_main(TROT, "--skeleton", skeleton, "-o", out, "--size", "48x48", "--end", "0", "-q")
    assert proc.returncode == 0, proc.stderr
    assert "larger than the whole figure" in proc.stderr
    from PIL import Image

    pixels = np.asarray(Image.open(out).convert("RGB")).astype(int)
    # the default background everywhere would be a blank picture
    assert (np.abs(pixels - pixels[0, 0]).sum(axis=2) > 60).mean() > 0.01


# ----------------------------------------------------------------------- golden.json


def golden_set(tmp_path, **render):
    """A golden directory with a hand-written golden.json and one tiny PNG."""
    from PIL import Image

    directory = tmp_path / "golden"
    directory.mkdir()
    Image.new("RGB", (16, 16)).save(directory / "frame_0000.png")
    settings = {"size": [16, 16], "azimuth": 0.0, "elevation": 15.0, "distance": None, "zoom": 1.0,
                "background": [1, 1, 1], "yfov": 35.0}
    settings.update(render)
    meta = {"format": 1, "motion": "m.mot", "skeleton": "s.json", "render": settings,
            "frames": [{"time": 0.0, "file": "frame_0000.png"}]}
    (directory / "golden.json").write_text(json.dumps(meta))
    return directory


@pytest.mark.parametrize("render, where, words", [
    ({"zoom": "x"}, "$.render.zoom", "expected a number, found the string 'x'"),
    ({"azimuth": None}, "$.render.azimuth", "expected a number, found null"),
    ({"background": "white"}, "$.render.background", "expected an array"),
    ({"yfov": "wide"}, "$.render.yfov", "expected a number"),
    ({"size": [16, 16.5]}, "$.render.size[1]", "expected an integer"),
    ({"size": [16, 100000]}, "$.render.size[1]", "at most 8192"),
    ({"zoom": 0}, "$.render.zoom", "more than 0"),
    ({"backend": "vulkan"}, "$.render.backend", "expected one of"),
    ({"zoom": float("nan")}, "$.render.zoom", "finite"),
    ({"zooom": 2}, "$.render.zooom", "did you mean 'zoom'"),
])
def test_wrong_types_in_golden_json_are_one_line(tmp_path, render, where, words):
    golden = golden_set(tmp_path, **render)
    proc = run_main("check", TROT, "--skeleton", WOLF, "--golden", golden)
    assert_one_line_error(proc, "golden.json", where, words)


@pytest.mark.parametrize("edit, where", [
    (lambda m: m.update(format=2), "$.format"),
    (lambda m: m.update(frames=[]), "$.frames"),
    (lambda m: m["frames"][0].update(time="0"), "$.frames[0].time"),
    (lambda m: m["frames"][0].pop("file"), "$.frames[0]"),
    (lambda m: m.update(render=[1]), "$.render"),
])
def test_broken_golden_json_structure_is_one_line(tmp_path, edit, where):
    golden = golden_set(tmp_path)
    meta = json.loads((golden / "golden.json").read_text())
    edit(meta)
    (golden / "golden.json").write_text(json.dumps(meta))
    proc = run_main("check", TROT, "--skeleton", WOLF, "--golden", golden)
    assert_one_line_error(proc, "golden.json", where)


def test_the_bundled_golden_sets_are_valid():
    from preview.checks.golden import load_meta

    for directory in sorted((ROOT / "tests/golden").iterdir()):
        load_meta(str(directory))


def png_header_only(width: int, height: int) -> bytes:
    """A PNG signature, IHDR claiming width × height RGB pixels, an empty IDAT, IEND (PNG spec 11.2)."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"")) + chunk(b"IEND", b"")


@pytest.mark.parametrize("side", [10_000, 20_000])   # Pillow warns past 89 M pixels, refuses past twice that
def test_a_golden_png_over_pillows_pixel_limit_is_one_line(tmp_path, side):
    golden = golden_set(tmp_path)
    (golden / "frame_0000.png").write_bytes(png_header_only(side, side))
    proc = run_main("check", TROT, "--skeleton", WOLF, "--golden", golden)
    assert_one_line_error(proc, "frame_0000.png", "more pixels than Pillow decodes")
