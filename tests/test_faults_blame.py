"""Errors name the file at fault and what it looks like instead: a motion given as the skeleton, a
JSON file as an archive, a model as the motion, a damaged archive drawn without --skeleton."""

from __future__ import annotations

import shutil

import pytest

from conftest import ROOT, assert_one_line_error, run_main

WOLF = ROOT / "assets/skeletons/wolf.json"
IDLE = ROOT / "assets/motions/wolf_idle.mot"
MODEL = ROOT / "assets/game/creature.md"
ARCHIVE = ROOT / "assets/game/creature.dat"
GIF89 = b"GIF89a\x10\x00\x10\x00\x90\x00\x00" + bytes(range(200, 256)) * 3


def test_a_motion_given_as_the_skeleton_is_called_a_motion(tmp_path):
    bones = tmp_path / "bones.mot"
    shutil.copy(IDLE, bones)
    proc = run_main(IDLE, "--skeleton", bones, "-o", tmp_path / "a.gif")
    assert_one_line_error(proc, "bones.mot", "a .mot motion, not a skeleton")
    assert "UTF-8" not in proc.stderr


def test_a_gif_given_as_the_skeleton_is_called_a_picture(tmp_path):
    bones = tmp_path / "bones.json"
    bones.write_bytes(GIF89)
    proc = run_main(IDLE, "--skeleton", bones, "-o", tmp_path / "a.gif")
    assert_one_line_error(proc, "bones.json", "a GIF picture, not a skeleton")


@pytest.mark.parametrize("command", ["unpack", "list"])
def test_a_json_file_given_as_an_archive_is_called_json_not_encrypted(tmp_path, command):
    fake = tmp_path / "pl00.dat"
    shutil.copy(WOLF, fake)
    extra = ("-o", tmp_path / "out") if command == "unpack" else ()
    proc = run_main(command, fake, *extra)
    assert_one_line_error(proc, "pl00.dat", "a JSON file, not an archive")
    assert "encrypted" not in proc.stderr


def test_a_model_given_as_the_motion_is_called_a_model_and_not_offered_any_magic(tmp_path):
    proc = run_main(MODEL, "--skeleton", WOLF, "-o", tmp_path / "a.gif")
    assert_one_line_error(proc, "creature.md", "model, not a motion", "--model")
    assert "--any-magic" not in proc.stderr


def test_a_damaged_archive_drawn_without_skeleton_names_the_archive_and_the_byte(tmp_path):
    damaged = tmp_path / "damaged.dat"
    damaged.write_bytes(ARCHIVE.read_bytes()[:300])
    proc = run_main(damaged, "-o", tmp_path / "out")
    assert_one_line_error(proc, "damaged.dat", "byte ")
