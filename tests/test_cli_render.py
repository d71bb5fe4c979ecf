"""Rendering end to end through the command line, as a user runs it.

The first test runs a real process; the rest call the same ``main`` in this one (conftest.run_main).
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from PIL import Image

from conftest import ROOT, assert_one_line_error, run_cli, run_main
from preview.mot.motion import Curve, Motion
from preview.mot.write import write_mot
from support.images import gif_info

WOLF = ROOT / "assets" / "skeletons" / "wolf.json"
HUMANOID = ROOT / "assets" / "skeletons" / "humanoid.json"
MOTIONS = sorted((ROOT / "assets" / "motions").glob("*.mot"))


def test_gif_has_every_frame_the_loop_flag_and_30fps_delays(tmp_path):
    out = tmp_path / "trot.gif"
    proc = run_cli(ROOT / "assets/motions/wolf_trot.mot", "--skeleton", WOLF, "-o", out, "--size", "96x80")
    assert proc.returncode == 0, proc.stderr
    frames, size, delays, loop = gif_info(out)
    assert frames == 25 and size == (96, 80) and loop == 0
    assert set(delays) <= {30, 40} and sum(delays[:24]) == 800  # 24 frames = 0.8 s exactly
    assert "wrote" in proc.stderr and "25 frames" in proc.stderr


def test_one_shot_plays_once_unless_told_to_loop(tmp_path):
    motion = ROOT / "assets/motions/wolf_pounce.mot"
    once, looped = tmp_path / "once.gif", tmp_path / "loop.gif"
    assert run_main(motion, "--skeleton", WOLF, "-o", once, "--size", "64x64", "--end", "5", "-q").returncode == 0
    assert run_main(motion, "--skeleton", WOLF, "-o", looped, "--size", "64x64", "--end", "5", "--loop",
                   "-q").returncode == 0
    assert gif_info(once)[3] is None and gif_info(looped)[3] == 0
    assert gif_info(once)[0] == 6


def test_png_directory_and_frame_selection(tmp_path):
    out = tmp_path / "frames"
    proc = run_main(ROOT / "assets/motions/humanoid_walk.mot", "--skeleton", HUMANOID, "-o", f"{out}/",
                   "--size", "64x64", "--start", "4", "--end", "12", "--fps", "15", "-q")
    assert proc.returncode == 0, proc.stderr
    assert sorted(os.listdir(out)) == [f"frame_{i:04d}.png" for i in range(5)]  # frames 4, 6, 8, 10, 12
    assert proc.stderr == ""


def test_png_pattern(tmp_path):
    proc = run_main(ROOT / "assets/motions/humanoid_walk.mot", "--skeleton", HUMANOID,
                   "-o", tmp_path / "w_%03d.png", "--size", "48x48", "--end", "2", "-q")
    assert proc.returncode == 0, proc.stderr
    assert sorted(os.listdir(tmp_path)) == ["w_000.png", "w_001.png", "w_002.png"]


def test_speed_halves_the_frames(tmp_path):
    out = tmp_path / "fast.gif"
    run_main(ROOT / "assets/motions/wolf_trot.mot", "--skeleton", WOLF, "-o", out, "--size", "48x48", "--speed", "2",
            "-q")
    assert gif_info(out)[0] == 13


@pytest.mark.parametrize("motion", MOTIONS, ids=lambda p: p.stem)
@pytest.mark.parametrize("skeleton", [WOLF, HUMANOID], ids=["wolf", "humanoid"])
def test_every_bundled_motion_renders_with_every_bundled_skeleton(tmp_path, motion, skeleton):
    out = tmp_path / "o.gif"
    proc = run_main(motion, "--skeleton", skeleton, "-o", out, "--size", "48x48", "-q")
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    frames, size, _, _ = gif_info(out)
    assert size == (48, 48) and frames >= 1


def centroid_x(path):
    img = np.asarray(Image.open(path).convert("RGB")).astype(int)
    # The figure's colours are saturated; the background and ground are grey.
    mask = (img.max(axis=2) - img.min(axis=2)) > 60
    return np.nonzero(mask)[1].mean()


def test_root_moving_along_plus_x_moves_the_figure_right(tmp_path):
    motion = Motion(31, False, [Curve.make(-1, "full", "position.x", [0, 30], [0.0, 1.0])])
    path = tmp_path / "slide.mot"
    path.write_bytes(write_mot(motion))
    out = tmp_path / "slide"
    proc = run_main(path, "--skeleton", HUMANOID, "-o", f"{out}/", "--size", "96x96", "-q")
    assert proc.returncode == 0, proc.stderr
    xs = [centroid_x(out / f"frame_{i:04d}.png") for i in (0, 15, 30)]
    assert xs[0] + 5 < xs[1] < xs[2] - 5, xs


def test_render_errors_are_one_line(tmp_path):
    motion = ROOT / "assets/motions/wolf_trot.mot"
    assert_one_line_error(run_main(motion, "-o", tmp_path / "a.gif"), "--skeleton")
    assert_one_line_error(run_main(motion, "--skeleton", WOLF), "-o")
    assert_one_line_error(run_main(motion, "--skeleton", WOLF, "-o", tmp_path / "nodir" / "a.gif"), "does not exist")
    assert_one_line_error(run_main(motion, "--skeleton", WOLF, "-o", tmp_path / "a.gif", "--size", "100000x100000"),
                          "--size", "outside")
    assert_one_line_error(run_main(motion, "--skeleton", WOLF, "-o", tmp_path / "a.gif", "--size", "big"),
                          "WIDTHxHEIGHT")
    assert_one_line_error(run_main(motion, "--skeleton", WOLF, "-o", tmp_path / "a.gif", "--start", "20", "--end",
                                  "3"), "before start")
    broken = tmp_path / "broken.json"
    broken.write_text('{"name": "x", "bones": [{"name": "a", "parent": "b", "translation": [0, 0, 0]}]}')
    assert_one_line_error(run_main(motion, "--skeleton", broken, "-o", tmp_path / "a.gif"), "$.bones[0].parent")
    assert not any(p.suffix in (".gif", ".part") for p in tmp_path.iterdir())


def test_refuses_to_overwrite_its_input(tmp_path):
    motion = tmp_path / "m.gif"  # a motion file with a misleading name
    motion.write_bytes((ROOT / "assets/motions/wolf_alert.mot").read_bytes())
    before = motion.read_bytes()
    assert_one_line_error(run_main(motion, "--skeleton", WOLF, "-o", motion), "input")
    assert motion.read_bytes() == before


def test_curves_for_missing_bones_are_reported_once(tmp_path):
    motion = Motion(3, False, [Curve.make(90, "full", "rotation.x", [0, 2], [0, 1]),
                               Curve.make(90, "full", "rotation.y", [0, 2], [0, 1])])
    path = tmp_path / "m.mot"
    path.write_bytes(write_mot(motion))
    proc = run_main(path, "--skeleton", WOLF, "-o", tmp_path / "a.gif", "--size", "32x32", "-q")
    assert proc.returncode == 0
    assert proc.stderr.count("no bone with .mot index 90") == 1
