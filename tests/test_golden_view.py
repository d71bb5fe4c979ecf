"""A golden set keeps its view: a check draws under it, so a change shows where it happened.

    check --update ──golden.json "view" (camera, light, radii, floor), "bones", each frame's "joints"
    check ──drawn under that view──▶ pixels that differ near the moved bones only; the bones named, most moved first
"""

from __future__ import annotations

import contextlib
import io
import json
import shutil
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from conftest import ROOT, assert_one_line_error, run_main
from preview.checks.findings import moved_bones, moved_words, skeleton_digest, view_changes
from preview.skeletons.loader import load_skeleton
from preview.view.camera import screen_box
from support.motions import turned

TROT = ROOT / "assets/motions/wolf_trot.mot"
WOLF = ROOT / "assets/skeletons/wolf.json"
HEAD_AND_BELOW = ("head", "jaw", "jaw_tip", "snout")


@pytest.fixture(scope="module")
def trot_set(tmp_path_factory):
    """The trot's golden set at 128×128, frames 0, 6, 12."""
    golden = tmp_path_factory.mktemp("view") / "golden"
    proc = run_main("check", TROT, "--skeleton", WOLF, "--golden", golden, "--update", "--size", "128x128",
                    "--frames", "0,6,12")
    assert proc.returncode == 0, proc.stderr
    return golden


def copied(trot_set, tmp_path):
    return shutil.copytree(trot_set, tmp_path / "golden")


def test_the_set_records_the_view_the_bones_and_their_joints(trot_set):
    meta = json.loads((trot_set / "golden.json").read_text())
    view = meta["view"]
    assert view["camera"]["follow"] is False and len(view["camera"]["positions"]) == 1
    assert len(view["joints"]["radii"]) == len(meta["bones"]) == 29
    assert view["ground"]["height"] < 0.1 and view["ground"]["tile"] > 0
    assert "head" in meta["bones"] and all(len(f["joints"]) == 29 for f in meta["frames"])
    assert meta["skeleton_sha256"] == skeleton_digest(load_skeleton(WOLF))


def test_a_head_turned_3_degrees_changes_the_pixels_around_the_head_only(trot_set, tmp_path):
    golden = copied(trot_set, tmp_path)
    motion = turned(TROT, tmp_path / "trot.mot", bone=5, degrees=3)
    report, junit = tmp_path / "report", tmp_path / "junit.xml"
    proc = run_main("check", motion, "--skeleton", WOLF, "--golden", golden, "--report", report, "--junit", junit)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    summary = json.loads((report / "summary.json").read_text())
    assert summary["moved"][0][0] == "head"
    assert {name for name, _ in summary["moved"]} <= set(HEAD_AND_BELOW)
    meta = json.loads((golden / "golden.json").read_text())
    bones, camera = meta["bones"], meta["view"]["camera"]
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = camera["orientation"], camera["positions"][0]
    pad = max(meta["view"]["joints"]["radii"])
    for frame in summary["frames"]:
        assert frame["share"] < 0.02, frame
        joints = np.array(meta["frames"][frame["index"]]["joints"])[[bones.index(b) for b in HEAD_AND_BELOW]]
        left, top, right, bottom = screen_box(joints, pose, yfov=camera["yfov"], size=(128, 128), pad=pad,
                                              margin=3)
        box = frame["box"]
        assert box is not None and left <= box[0] and top <= box[1] and box[2] <= right and box[3] <= bottom, \
            (box, (left, top, right, bottom))
    assert "FAIL moved most: head, " in proc.stdout
    message = ET.parse(junit).getroot().find("testcase/failure").get("message")
    assert message.startswith("head, ") and "px" in message


def test_a_changed_extent_is_a_finding_of_its_own_and_refit_draws_under_the_new_fit(trot_set, tmp_path):
    golden = copied(trot_set, tmp_path)
    motion = turned(TROT, tmp_path / "trot.mot", bone=3, degrees=25)         # the chest: the front rises
    proc = run_main("check", motion, "--skeleton", WOLF, "--golden", golden, "--report", tmp_path / "r")
    assert proc.returncode == 1
    assert "FAIL view: the fitted camera moved" in proc.stdout and "the figure's extent changed" in proc.stdout
    refit = run_main("check", motion, "--skeleton", WOLF, "--golden", golden, "--report", tmp_path / "r2", "--refit")
    assert refit.returncode == 1 and "FAIL view" not in refit.stdout
    assert "note: drawn under the view fitted now (--refit)" in refit.stdout


def test_an_older_set_without_a_view_is_checked_with_a_note_to_refresh_it(trot_set, tmp_path):
    golden = copied(trot_set, tmp_path)
    meta = json.loads((golden / "golden.json").read_text())
    for key in ("view", "bones", "skeleton_sha256"):
        del meta[key]
    for frame in meta["frames"]:
        del frame["joints"]
    (golden / "golden.json").write_text(json.dumps(meta))
    proc = run_main("check", TROT, "--skeleton", WOLF, "--golden", golden, "--report", tmp_path / "r")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "note: the golden set records no view" in proc.stdout and "--update" in proc.stdout


def test_a_following_camera_is_kept_frame_by_frame(tmp_path):
    golden = tmp_path / "golden"
    assert run_main("check", TROT, "--skeleton", WOLF, "--golden", golden, "--update", "--size", "48x48",
                    "--frames", "0,4,8", "--follow").returncode == 0
    camera = json.loads((golden / "golden.json").read_text())["view"]["camera"]
    assert camera["follow"] is True and len(camera["positions"]) == 3
    assert run_main("check", TROT, "--skeleton", WOLF, "--golden", golden, "--report", tmp_path / "r").returncode == 0


def test_another_skeleton_by_content_gets_a_note_and_the_same_one_renamed_does_not(trot_set, tmp_path):
    golden = copied(trot_set, tmp_path)
    renamed = tmp_path / "renamed.json"
    shutil.copy(WOLF, renamed)
    proc = run_main("check", TROT, "--skeleton", renamed, "--golden", golden, "--report", tmp_path / "r")
    assert proc.returncode == 0 and "skeleton differs" not in proc.stdout
    document = json.loads(WOLF.read_text())
    next(b for b in document["bones"] if b["name"] == "jaw_tip")["translation"] = [0.16, -0.01, 0]
    other = tmp_path / "other.json"
    other.write_text(json.dumps(document))
    junit = tmp_path / "junit.xml"
    proc = run_main("check", TROT, "--skeleton", other, "--golden", golden, "--report", tmp_path / "r",
                    "--junit", junit)
    assert proc.returncode == 1
    assert "note: the skeleton differs from the one the golden set was made with (wolf.json" in proc.stdout
    assert "the skeleton differs" in ET.parse(junit).getroot().find("testcase/failure").get("message")


@pytest.mark.parametrize("where, value, said", [
    (("camera", "positions"), [[0.0, 0.5, 3.0]] * 2, "expected one (the camera stood still) camera position"),
    (("camera", "orientation"), [[0, 0, 0]] * 3, "expected a rotation"),
    (("camera", "zfar"), 0.001, "expected a far plane beyond the near one"),
    (("ground", "to"), [-1e12, -1e12], "far corner"),
    (("ground", "horizon"), -5, "expected a distance at least 0"),
    (("joints", "subdivisions"), 9, "at most 4"),
    (("light",), [1, 2], "3 numbers"),
])
def test_a_recorded_view_no_renderer_can_draw_under_is_one_line(trot_set, tmp_path, where, value, said):
    golden = copied(trot_set, tmp_path)
    meta = json.loads((golden / "golden.json").read_text())
    node = meta["view"]
    for key in where[:-1]:
        node = node[key]
    node[where[-1]] = value
    (golden / "golden.json").write_text(json.dumps(meta))
    proc = run_main("check", TROT, "--skeleton", WOLF, "--golden", golden, "--report", tmp_path / "r")
    assert_one_line_error(proc, "golden.json", "$.view." + ".".join(where), said)
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("argv, said", [
    (["check", TROT, "--skeleton", WOLF, "--golden", "g", "--update", "--frames", "0,15,30"],
     "--frames 30: outside the motion, whose frames are 0..24"),
    (["check", TROT, "--skeleton", WOLF, "--golden", "g", "--update", "--frames", "-5"], "--frames -5: outside"),
    ([TROT, "--skeleton", WOLF, "--end", "300", "-o", "out.gif"], "--end 300: outside the motion"),
])
def test_frames_outside_the_motion_are_refused(tmp_path, argv, said):
    proc = run_main(*argv, cwd=tmp_path)
    assert_one_line_error(proc, said)
    assert not list(tmp_path.iterdir())


def test_view_changes_say_how_far_in_units_and_pixels():
    camera = {"follow": False, "yfov": np.radians(35.0), "znear": 0.1, "zfar": 10.0, "distance": 2.0,
              "orientation": np.eye(3).tolist(), "positions": [[0.0, 0.5, 2.0]]}
    recorded = {"camera": camera, "light": [0, 0, 1],
                "joints": {"radii": [0.02, 0.02], "depth": 2.0, "subdivisions": 1},
                "ground": {"height": 0.0, "tile": 0.25, "from": [-1, -1], "to": [1, 1], "horizon": 40.0}}
    assert view_changes(recorded, recorded, 128) == []
    moved = json.loads(json.dumps(recorded))
    moved["camera"]["positions"] = [[0.12, 0.5, 2.0]]
    moved["ground"]["height"] = -0.05
    (camera_line, floor_line) = view_changes(recorded, moved, 128)
    assert camera_line.startswith("the fitted camera moved 0.12 units (about 12.2 px at the figure)")
    assert floor_line == "the floor moved 0.05 units down: the motion's lowest point changed"
    moved["camera"]["positions"] = [[0.0, 0.5, 2.0], [0.1, 0.5, 2.0]]
    moved["camera"]["follow"] = True
    assert view_changes(recorded, moved, 128)[0].startswith("the camera would now follow the figure")


def test_a_turned_bone_is_named_before_what_hangs_from_it():
    # A chain root → arm → hand → finger, seen from 2 m along -Z; the arm turns, so hand and finger move,
    # the finger most.
    names = ["root", "arm", "hand", "finger"]
    parents = np.array([-1, 0, 1, 2])
    before = np.array([[[0, 0, 0], [0, 0.5, 0], [0.3, 0.5, 0], [0.4, 0.5, 0]]], dtype=np.float64)
    after = before.copy()
    after[0, 2:, 1] += [0.05, 0.07]
    pose = np.eye(4)
    pose[2, 3] = 2.0
    moved = moved_bones(before, names, after, names, parents, pose[None], yfov=np.radians(35.0), size=(128, 128))
    assert [name for name, _ in moved] == ["arm", "hand", "finger"]          # the root stayed: not named
    assert moved[0][1] == pytest.approx(moved[2][1]) and moved[0][1] > 1.0
    assert moved_words(moved) == f"arm, hand, finger: up to {moved[0][1]:.1f} px"
    # Bones one side lacks are left out; nothing moved, nothing named.
    assert moved_bones(before, names, before[:, :3], names[:3], parents[:3], pose[None], yfov=0.6,
                       size=(128, 128)) == []
    assert moved_words([]) == ""


class Terminal(io.StringIO):
    def isatty(self):
        return True


@pytest.mark.parametrize("quiet", [False, True])
def test_check_shows_a_progress_bar_on_a_terminal_and_none_under_q(tmp_path, quiet):
    from preview.cli.main import main

    golden = tmp_path / "golden"
    assert run_main("check", TROT, "--skeleton", WOLF, "--golden", golden, "--update", "--size", "32x32",
                    "--frames", "0,4").returncode == 0
    terminal = Terminal()
    with contextlib.redirect_stderr(terminal), contextlib.redirect_stdout(io.StringIO()):
        code = main(["check", str(TROT), "--skeleton", str(WOLF), "--golden", str(golden), "--report",
                     str(tmp_path / "r"), *(["-q"] if quiet else [])])
    assert code == 0
    shown = terminal.getvalue()
    if quiet:
        assert shown == ""
    else:
        assert "0/2 [" in shown and "frame/s" in shown, shown          # tqdm, cleared when done


def test_more_joints_than_golden_json_keeps_are_left_out_with_a_warning(tmp_path, monkeypatch):
    import preview.checks.check as check

    monkeypatch.setattr(check, "MAX_RECORDED_JOINTS", 50)              # 2 frames of 29 bones are 58
    golden = tmp_path / "golden"
    proc = run_main("check", TROT, "--skeleton", WOLF, "--golden", golden, "--update", "--size", "32x32",
                    "--frames", "0,4")
    assert proc.returncode == 0 and "more joints than golden.json keeps (50)" in proc.stderr
    meta = json.loads((golden / "golden.json").read_text())
    assert "view" in meta and not any("joints" in f for f in meta["frames"])
    assert run_main("check", TROT, "--skeleton", WOLF, "--golden", golden, "--report", tmp_path / "r").returncode == 0


@pytest.mark.parametrize("follow", [False, True])
def test_a_view_comes_back_exactly_from_its_json(follow):
    from preview.view.options import RenderOptions
    from preview.view.plan import pinned_view, plan_view, view_record
    from support.synthetic import walker

    positions, parents, colors = walker(40, 21)
    options = RenderOptions(size=(96, 64), azimuth=30.0, follow=follow)
    view = plan_view(positions, parents, colors, None, options)
    back = pinned_view(view, json.loads(json.dumps(view_record(view))), options)
    assert len(back.poses) == (40 if follow else 1)
    for name in ("poses", "radii", "light"):
        assert np.array_equal(getattr(back, name), getattr(view, name)), name
    for name in ("yfov", "znear", "zfar", "figure_depth", "ground_y", "sphere_subdivisions", "horizon_reach"):
        assert getattr(back, name) == getattr(view, name), name
    assert np.array_equal(back.ground.vertices, view.ground.vertices) and np.array_equal(back.ground.uv, view.ground.uv)
    assert all(np.array_equal(a, b) for a, b in zip(back.horizon, view.horizon))
    # Recorded for another figure, the camera and floor still come back; the radii are the figure's own.
    other = dict(view_record(view), joints={**view_record(view)["joints"], "radii": [0.1, 0.2]})
    assert np.array_equal(pinned_view(view, other, options).radii, view.radii)
