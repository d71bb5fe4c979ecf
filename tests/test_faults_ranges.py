"""Every number a user or a file gives is checked for range before it is used: exit 2, one line naming
the option, or the file and the place in it; a broken golden set is never a failed check (exit 1)."""

from __future__ import annotations

import json

import pytest

from conftest import ROOT, assert_one_line_error, run_main

WOLF = ROOT / "assets/skeletons/wolf.json"
IDLE = ROOT / "assets/motions/wolf_idle.mot"


@pytest.mark.parametrize("option, value", [("--zoom", "1e-300"), ("--zoom", "1e300"), ("--distance", "1e300"),
                                           ("--distance", "1e-300"), ("--fps", "0.001"), ("--fps", "1e300"),
                                           ("--elevation", "1e300"), ("--azimuth", "1e300"), ("--speed", "1e-300"),
                                           ("--scale", "1e300"), ("--scale", "1e-300"),
                                           ("--end", "1e300"), ("--start", "-1e300")])
def test_a_number_out_of_range_on_the_command_line_names_the_option(tmp_path, option, value):
    out = tmp_path / "a.gif"
    proc = run_main(IDLE, "--skeleton", WOLF, "-o", out, "--size", "16x16", "--end", "2", f"{option}={value}")
    assert_one_line_error(proc, f"{option} {float(value):g}", "expected")
    assert not out.exists()


@pytest.fixture
def golden(tmp_path):
    golden = tmp_path / "golden"
    proc = run_main("check", IDLE, "--skeleton", WOLF, "--golden", golden, "--update", "--size", "16x16",
                    "--frames", "0,1")
    assert proc.returncode == 0, proc.stderr
    return golden


def edit(golden, change):
    path = golden / "golden.json"
    meta = json.loads(path.read_text())
    change(meta)
    path.write_text(json.dumps(meta))


@pytest.mark.parametrize("key, value", [("zoom", 1e-300), ("distance", 1e300), ("elevation", 1e300),
                                        ("yfov", 1e-300), ("frame_rate", 1e-300), ("azimuth", 1e300)])
def test_a_golden_setting_out_of_range_is_one_line_naming_the_json_path(golden, key, value):
    edit(golden, lambda meta: meta["render"].__setitem__(key, value))
    proc = run_main("check", IDLE, "--skeleton", WOLF, "--golden", golden)
    assert_one_line_error(proc, "golden.json", f"$.render.{key}", "expected")


@pytest.mark.parametrize("view, where", [({"up": "w"}, "$.skeleton_view.up"),
                                         ({"scale": 1e300}, "$.skeleton_view.scale"),
                                         ({"scale": -1}, "$.skeleton_view.scale")])
def test_a_golden_skeleton_view_out_of_range_names_the_golden_set_not_an_option(golden, view, where):
    edit(golden, lambda meta: meta.__setitem__("skeleton_view", view))
    proc = run_main("check", IDLE, "--skeleton", WOLF, "--golden", golden)
    assert_one_line_error(proc, "golden.json", where)
    assert "--up" not in proc.stderr and "--scale" not in proc.stderr


def test_a_golden_frame_of_another_size_than_the_set_says_is_a_broken_set_not_a_failed_check(golden):
    from PIL import Image

    Image.new("RGB", (20, 16)).save(golden / "frame_0001.png")
    proc = run_main("check", IDLE, "--skeleton", WOLF, "--golden", golden)
    assert_one_line_error(proc, "frame_0001.png", "20×16", "16×16")


def test_a_bvh_frame_time_out_of_range_is_one_line(tmp_path):
    bvh = tmp_path / "a.bvh"
    bvh.write_text("HIERARCHY\nROOT hips\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Xrotation Yrotation Zrotation\n"
                   "  End Site\n  {\n    OFFSET 0 1 0\n  }\n}\nMOTION\nFrames: 2\nFrame Time: 1e300\n0 0 0\n0 0 0\n")
    proc = run_main("encode", bvh, "-o", tmp_path / "a.mot")
    assert_one_line_error(proc, "a.bvh", "Frame Time", "expected")


def test_a_skeleton_bone_resting_beyond_any_picture_names_the_skeleton_and_the_json_path(tmp_path):
    import warnings

    doc = json.loads(WOLF.read_text())
    doc["bones"][2]["translation"] = [0.0, 3e38, 0.0]
    skeleton = tmp_path / "far.json"
    skeleton.write_text(json.dumps(doc))
    with warnings.catch_warnings():
        warnings.simplefilter("error")               # a numpy RuntimeWarning on the way was the bug
        proc = run_main(IDLE, "--skeleton", skeleton, "-o", tmp_path / "a.gif", "--size", "16x16")
    assert_one_line_error(proc, "far.json", "$.bones[2].translation[1]", "expected")


def test_a_placement_beyond_any_picture_names_the_skeleton_and_the_json_path(tmp_path):
    doc = json.loads(WOLF.read_text())
    doc["placement"] = [[1, 0, 0, 1e308], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    skeleton = tmp_path / "placed.json"
    skeleton.write_text(json.dumps(doc))
    proc = run_main(IDLE, "--skeleton", skeleton, "-o", tmp_path / "a.gif", "--size", "16x16")
    assert_one_line_error(proc, "placed.json", "$.placement[0][3]", "expected")


def test_a_model_bone_resting_beyond_any_picture_is_the_models_error_at_its_byte(tmp_path):
    import struct

    from preview.errors import ModelFormatError
    from preview.model.read import read_model
    from support.gamefiles import hand_container, hand_mdb

    mark = struct.pack("<f", 12345.0)
    vertices = [(0.0, 0.0, 0.0, 0), (1.0, 0.0, 0.0, 0), (0.0, 1.0, 0.0, 0)]
    data = hand_container([hand_mdb([(0.0, 0.0, 0.0, -1), (12345.0, 1.0, 0.0, 0)], vertices)])
    at = data.index(mark)
    data = data[:at] + struct.pack("<f", 3e38) + data[at + 4:]
    with pytest.raises(ModelFormatError, match="expected") as caught:
        read_model(data, file="far.md")
    assert caught.value.offset == at
