"""`mot-preview check`: golden sets for users' own CI."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from conftest import ROOT, assert_one_line_error, run_cli, run_main
from preview.mot.read import read_mot
from preview.mot.write import write_mot

MOTION = ROOT / "assets/motions/wolf_idle.mot"
WOLF = ROOT / "assets/skeletons/wolf.json"


@pytest.fixture(scope="module")
def golden_set(tmp_path_factory):
    """One golden set for the module, written by `check --update` in a real process."""
    golden = tmp_path_factory.mktemp("check") / "golden"
    proc = run_cli("check", MOTION, "--skeleton", WOLF, "--golden", golden, "--update", "--size", "80x64",
                   "--frames", "0,30,45.5", "--azimuth", "20")
    assert proc.returncode == 0, proc.stderr
    assert "updated golden set" in proc.stdout and "3 frames" in proc.stdout
    return golden


@pytest.fixture
def make_golden(golden_set):
    """A test's own copy of the module's golden set (tests change theirs)."""
    def copy(tmp_path):
        return shutil.copytree(golden_set, tmp_path / "golden")

    return copy


def test_update_then_check_passes(tmp_path, make_golden):
    golden = make_golden(tmp_path)
    meta = json.loads((golden / "golden.json").read_text())
    assert [f["time"] for f in meta["frames"]] == [0, 30, 45.5]
    assert meta["render"]["size"] == [80, 64] and meta["render"]["azimuth"] == 20
    proc = run_main("check", MOTION, "--skeleton", WOLF, "--golden", golden, "--report", tmp_path / "rep")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "match: 3/3" in proc.stdout
    assert sorted(p.name for p in (tmp_path / "rep").iterdir()) == ["index.html", "report.json"]


def test_a_changed_motion_exits_1_with_a_report(tmp_path, make_golden):
    golden = make_golden(tmp_path)
    motion = read_mot(MOTION)
    neck = [c for c in motion.curves if c.bone == 4 and c.channel_name == "rotation.y"][0]
    neck.values = neck.values + np.radians(25)
    changed = tmp_path / "changed.mot"
    changed.write_bytes(write_mot(motion))
    report = tmp_path / "rep"
    proc = run_main("check", changed, "--skeleton", WOLF, "--golden", golden, "--report", report)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    fails = [line for line in proc.stdout.splitlines() if "FAIL frame" in line]
    assert fails and all("changed.mot: FAIL frame" in line for line in fails)
    summary = json.loads((report / "summary.json").read_text())
    assert summary["passed"] is False and summary["frames_failed"] == len(fails)
    label = summary["frames"][[f["passed"] for f in summary["frames"]].index(False)]["label"]
    assert {f"frame_{label}_{k}.png" for k in ("expected", "actual", "diff")} <= {p.name for p in report.iterdir()}


def test_missing_golden_set_is_an_error_unless_updating(tmp_path):
    assert_one_line_error(run_main("check", MOTION, "--skeleton", WOLF, "--golden", tmp_path / "none"),
                          "no golden set", "--update")


def test_picture_options_without_update_are_refused(tmp_path, make_golden):
    golden = make_golden(tmp_path)
    assert_one_line_error(run_main("check", MOTION, "--skeleton", WOLF, "--golden", golden, "--size", "64x64"),
                          "--size", "golden.json", "--update")


def test_a_frame_count_mismatch_is_a_failure_not_a_crash(tmp_path, make_golden):
    golden = make_golden(tmp_path)
    meta = json.loads((golden / "golden.json").read_text())
    (golden / meta["frames"][0]["file"]).unlink()
    assert_one_line_error(run_main("check", MOTION, "--skeleton", WOLF, "--golden", golden), "frame_0000.png")
    meta["frames"][0]["file"] = "frame_0001.png"
    (golden / "golden.json").write_text("{broken")
    assert_one_line_error(run_main("check", MOTION, "--skeleton", WOLF, "--golden", golden), "golden.json")


@pytest.mark.parametrize("argv, usage, said", [
    (["check", MOTION, "--skeletn", WOLF, "--golden", "g"], "usage: mot-preview check ",
     "unrecognized arguments: --skeletn"),
    (["report", "merge", "a", "-o", "b", "--junt", "x"], "usage: mot-preview report merge ",
     "(--junt: did you mean --junit?)"),
    (["chek", MOTION, "--golden", "g"], "usage: mot-preview ", "unknown command 'chek'; did you mean 'check'?"),
])
def test_a_typo_gets_the_commands_usage_and_what_was_meant(tmp_path, argv, usage, said):
    proc = run_main(*argv, cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.startswith(usage) and said in proc.stderr, proc.stderr
    if "--skeletn" in argv:
        assert "did you mean --skeleton?" in proc.stderr
    assert not list(tmp_path.iterdir())
