"""`check --accept-failing`: the reviewed report's failing frames become the golden ones, nothing is rendered."""

from __future__ import annotations

import json
import shutil

import pytest

from conftest import ROOT, run_main
from support.motions import turned_neck

ASSETS = ROOT / "assets"
WOLF = ASSETS / "skeletons" / "wolf.json"


@pytest.fixture
def failed_check(tmp_path):
    """Golden sets of two motions at frames 0, 20, 55; then idle's neck turns at its key of frame 55 only,
    so that frame fails and frames 0 and 20 still pass."""
    idle, alert = tmp_path / "idle.mot", tmp_path / "alert.mot"
    shutil.copy(ASSETS / "motions" / "wolf_idle.mot", idle)
    shutil.copy(ASSETS / "motions" / "wolf_alert.mot", alert)
    golden, report = tmp_path / "golden", tmp_path / "report"
    common = [idle, alert, "--skeleton", WOLF, "--golden", golden]
    assert run_main("check", *common, "--update", "--frames", "0,20,55", "--size", "48x40").returncode == 0
    turned_neck(idle, idle, keys=3)                                  # key 3 of the neck curve is frame 55
    proc = run_main("check", *common, "--report", report)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    summary = json.loads((report / "idle" / "summary.json").read_text())
    assert [f["passed"] for f in summary["frames"]] == [True, True, False]
    return common, golden, report


def pictures(directory):
    return {p.name: p.read_bytes() for p in sorted(directory.glob("*.png"))}


def test_only_the_failing_frames_are_replaced_and_nothing_is_rendered(failed_check, monkeypatch):
    common, golden, report = failed_check
    before = {name: pictures(golden / name) for name in ("idle", "alert")}
    meta = json.loads((golden / "idle" / "golden.json").read_text())

    def no_rendering(*args, **kwargs):
        raise AssertionError("--accept-failing rendered a frame")

    monkeypatch.setattr("preview.render.motion.render_motion", no_rendering)
    monkeypatch.setattr("preview.render.motion.render_positions", no_rendering)
    proc = run_main("check", *common, "--report", report, "--accept-failing")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].endswith(f"idle.mot: ok (accepted 1 failing frame (55) into {golden / 'idle'})")
    assert lines[1].endswith("alert.mot: ok (it passed in the report; nothing to accept)")
    after = pictures(golden / "idle")
    assert after["frame_0002.png"] == (report / "idle" / "frame_55_actual.png").read_bytes()
    assert after["frame_0000.png"] == before["idle"]["frame_0000.png"]
    assert after["frame_0001.png"] == before["idle"]["frame_0001.png"]
    assert pictures(golden / "alert") == before["alert"]
    # golden.json: the same but for the accepted frame's joints, now the pose that was accepted.
    accepted = json.loads((golden / "idle" / "golden.json").read_text())
    summary = json.loads((report / "idle" / "summary.json").read_text())
    assert accepted["frames"][2]["joints"] == summary["actual_joints"]["2"] != meta["frames"][2]["joints"]
    accepted["frames"][2]["joints"] = meta["frames"][2]["joints"]
    assert accepted == meta
    assert not list(golden.rglob("*.part"))
    monkeypatch.undo()
    again = run_main("check", *common, "--report", report)
    assert again.returncode == 0, again.stdout


def test_a_motion_changed_since_the_report_is_refused(failed_check):
    common, golden, report = failed_check
    idle = common[0]
    before = pictures(golden / "idle")
    turned_neck(idle, idle, keys=2)
    proc = run_main("check", *common, "--report", report, "--accept-failing")
    assert proc.returncode == 2
    assert "idle.mot: error: the motion changed since the report was written" in proc.stdout
    assert pictures(golden / "idle") == before


def test_accepting_needs_a_report_and_excludes_update(tmp_path, failed_check):
    common, _, report = failed_check
    proc = run_main("check", *common, "--report", tmp_path / "nowhere", "--accept-failing")
    assert proc.returncode == 2 and "no report.json here" in proc.stderr
    proc = run_main("check", *common, "--report", report, "--accept-failing", "--update")
    assert proc.returncode == 2 and "give one" in proc.stderr


def test_a_single_motion_is_accepted_from_its_report(tmp_path):
    idle = tmp_path / "idle.mot"
    shutil.copy(ASSETS / "motions" / "wolf_idle.mot", idle)
    golden, report = tmp_path / "golden", tmp_path / "report"
    common = [idle, "--skeleton", WOLF, "--golden", golden, "--report", report]
    assert run_main("check", *common[:5], "--update", "--frames", "0,20,55", "--size", "48x40").returncode == 0
    turned_neck(idle, idle, keys=3)
    assert run_main("check", *common).returncode == 1
    proc = run_main("check", *common, "--accept-failing")
    assert proc.returncode == 0 and "accepted 1 failing frame (55)" in proc.stdout
    assert run_main("check", *common).returncode == 0


def test_frames_from_another_renderer_are_accepted_with_a_warning(failed_check):
    common, golden, report = failed_check
    meta = json.loads((golden / "idle" / "golden.json").read_text())
    meta["renderer"] = {**meta["renderer"], "renderer": "Some GPU"}
    (golden / "idle" / "golden.json").write_text(json.dumps(meta))
    proc = run_main("check", *common, "--report", report, "--accept-failing")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "warning: " in proc.stderr and "the rest of" in proc.stderr and "Some GPU" in proc.stderr


def test_an_archive_members_digest_is_that_of_its_bytes():
    """A failing check of ``ARCHIVE.dat:MEMBER`` records the member's digest, not the archive's (nor a crash)."""
    import hashlib

    from preview.checks.accept import file_digest
    from preview.model.archive import read_archive

    archive = ASSETS / "game" / "creature.dat"
    data = archive.read_bytes()
    member = next(m for m in read_archive(data, file=str(archive)).members if m.name.endswith(".mot"))
    expected = hashlib.sha256(data[member.offset:member.offset + member.size]).hexdigest()
    assert file_digest(f"{archive}:{member.name}") == expected
    assert file_digest(f"{archive}:{member.name}") != file_digest(str(archive))
