"""The check as a library call: CheckRequest ──check──▶ CheckResult, the same the command line, its batches
and the pytest plugin make; it raises the library's errors, never prints or exits; batch jobs are typed."""

from __future__ import annotations

import dataclasses
import json
import pickle

import numpy as np
import pytest

from conftest import ROOT, run_main
from preview.batch.jobs import Job, job_arguments
from preview.checks.check import CheckRequest, CheckResult, StaleGoldenError, check
from preview.checks.golden import GoldenError
from preview.errors import UsageError
from preview.mot.read import read_mot
from preview.mot.write import write_mot
from preview.view.options import RenderOptions

IDLE = ROOT / "assets/motions/wolf_idle.mot"
WOLF = ROOT / "assets/skeletons/wolf.json"
SMALL = RenderOptions(size=(40, 32), azimuth=20.0)


def request(tmp_path, **fields) -> CheckRequest:
    return CheckRequest(str(IDLE), str(tmp_path / "golden"), skeleton=str(WOLF), report=str(tmp_path / "report"),
                        **fields)


@pytest.fixture
def golden_set(tmp_path):
    return check(request(tmp_path, update=True, options=SMALL, frames=(0, 30)))


def test_an_update_then_a_check_say_in_lines_what_the_command_prints(tmp_path, golden_set, capsys):
    assert golden_set == CheckResult(str(IDLE), "ok", (golden_set.summary,), golden_set.summary,
                                     str(tmp_path / "golden"), updated=True, written=golden_set.written)
    assert golden_set.summary == f"updated golden set {tmp_path / 'golden'}: 2 frames"
    assert sorted(p.split("/")[-1] for p in golden_set.written) == ["frame_0000.png", "frame_0001.png",
                                                                     "golden.json"]
    result = check(request(tmp_path))
    assert result.passed and result.verdict == "ok" and result.report is None and result.written == ()
    assert result.lines == (f"{IDLE}: match: 2/2 frames within tolerance",)
    assert [f.passed for f in result.comparison.frames] == [True, True]
    assert capsys.readouterr() == ("", "")                  # the library prints nothing
    cli = run_main("check", IDLE, "--skeleton", WOLF, "--golden", tmp_path / "golden", "--report",
                   tmp_path / "cli-report")
    assert cli.returncode == 0 and cli.stdout.splitlines() == list(result.lines)


def test_a_changed_motion_fails_with_its_report_written(tmp_path, golden_set):
    motion = read_mot(IDLE)
    neck = [c for c in motion.curves if c.bone == 4 and c.channel_name == "rotation.y"][0]
    neck.values = neck.values + np.radians(25)
    changed = tmp_path / "changed.mot"
    changed.write_bytes(write_mot(motion))
    result = check(dataclasses.replace(request(tmp_path), motion=str(changed)))
    assert not result.passed and result.verdict == "FAIL" and result.report == str(tmp_path / "report")
    assert result.lines[-2].endswith("MISMATCH: 0/2 frames within tolerance")
    assert result.lines[-1] == f"{changed}: report in {tmp_path / 'report'}"
    assert all(p.startswith(str(tmp_path / "report")) for p in result.written)
    assert {"summary.json", "summary.txt"} <= {p.split("/")[-1] for p in result.written}
    assert json.loads((tmp_path / "report" / "summary.json").read_text())["golden"] == str(tmp_path / "golden")


def test_what_cannot_be_checked_raises_the_librarys_errors(tmp_path):
    with pytest.raises(GoldenError, match="no golden set here"):
        check(request(tmp_path))
    with pytest.raises(UsageError, match="a check needs a skeleton or a model"):
        check(CheckRequest(str(IDLE), str(tmp_path / "golden")))
    with pytest.raises(UsageError, match="--frames 99: outside the motion"):
        check(request(tmp_path, update=True, options=SMALL, frames=(99,)))


def test_a_request_asking_for_other_settings_than_the_set_was_made_with_is_stale(tmp_path, golden_set):
    assert check(request(tmp_path, options=SMALL, frames=(0, 30))).passed      # the same settings
    with pytest.raises(StaleGoldenError) as stale:
        check(request(tmp_path, options=dataclasses.replace(SMALL, zoom=2.0), frames=(0, 15), up="z"))
    assert stale.value.settings == ["zoom", "frames", "up"]
    assert str(stale.value) == (f"{IDLE}: the golden set {tmp_path / 'golden'} was made with other settings "
                                "(zoom, frames, up)")


@pytest.mark.parametrize("fields, said", [
    ({"up": "x"}, "up 'x': expected one of y, z"),
    ({"game": "okami2"}, "game 'okami2': expected one of"),
    ({"tolerance": 2.5}, "tolerance 2.5: expected a whole number"),
    ({"frames": ()}, "expected at least one finite frame number"),
    ({"frames": (0, float("nan"))}, "expected at least one finite frame number"),
    ({"options": RenderOptions(backend="vulkan")}, "backend 'vulkan': expected one of"),
])
def test_a_request_is_checked_when_it_is_made(tmp_path, fields, said):
    with pytest.raises(UsageError, match=said.replace("(", r"\(")):
        request(tmp_path, **fields)


def test_the_frames_of_a_request_are_floats():
    assert CheckRequest("a.mot", "g", frames=[0, 15]).frames == (0.0, 15.0)


def test_batch_jobs_are_typed_and_a_checks_task_is_its_request(tmp_path):
    from preview.cli.batch import batch_jobs
    from preview.cli.commands.check import check_job, check_request
    from preview.cli.parser import build_parser

    jobs = job_arguments(["a/walk.mot", "b/run.mot"], golden="g", report="r")
    assert jobs == [Job("a/walk.mot", golden="g/walk", report="r/walk"), Job("b/run.mot", golden="g/run",
                                                                              report="r/run")]
    args = build_parser().parse_args(["check", "a/walk.mot", "b/run.mot", "--skeleton", "wolf.json", "--golden", "g",
                                      "--update", "--size", "40x32", "--frames", "0,3"])
    args.argv = []
    made = batch_jobs(args, check_job, lambda job: check_request(args, job.motion, job.golden, job.report))
    assert [job.work for job in made] == [check_job, check_job]
    walk = made[0].task
    assert isinstance(walk, CheckRequest) and (walk.motion, walk.golden, walk.report) == ("a/walk.mot", "g/walk",
                                                                                          "check-report/walk")
    assert walk.update and walk.frames == (0.0, 3.0) and walk.options.size == (40, 32)
    assert pickle.loads(pickle.dumps(made[0])) == made[0]          # what a worker process is sent


def test_a_frames_list_that_does_not_parse_is_one_usage_error_for_a_whole_batch(tmp_path):
    """As a bad --size is: what every job of a batch shares is checked once, before any job."""
    from conftest import assert_one_line_error

    proc = run_main("check", IDLE, ROOT / "assets/motions/wolf_alert.mot", "--skeleton", WOLF, "--golden",
                    tmp_path / "g", "--update", "--frames", "x")
    assert_one_line_error(proc, "--frames 'x': expected comma-separated frame numbers")
    assert proc.stdout == "" and not (tmp_path / "g").exists()
