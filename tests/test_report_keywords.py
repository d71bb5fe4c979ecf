"""The run report's writers take what they record as keywords, not the command line's Namespace."""

from __future__ import annotations

import argparse
import json
from types import SimpleNamespace

import pytest


def test_a_single_report_records_the_golden_set_and_shard_it_is_given(tmp_path):
    from preview.checks.report import write_single_report

    junit = tmp_path / "verdict.xml"
    run = write_single_report("walk.mot", False, "1/3 frames differ", report_dir=str(tmp_path / "r"),
                              golden="golden/walk", junit=str(junit), shard="2/3")
    on_disk = json.loads((tmp_path / "r" / "report.json").read_text())
    assert on_disk["golden"] == run["golden"] == "golden/walk" and on_disk["shard"] == "2/3"
    assert on_disk["counts"] == {"ok": 0, "FAIL": 1, "error": 0}
    assert [(m["motion"], m["status"], m["dir"]) for m in on_disk["motions"]] == [("walk.mot", "FAIL", ".")]
    assert "walk.mot" in junit.read_text() and (tmp_path / "r" / "index.html").is_file()


def test_a_batch_report_without_shard_or_junit_records_neither(tmp_path):
    from preview.batch.jobs import JobResult
    from preview.checks.report import write_batch_report
    from preview.checks.verdict import OK

    report = tmp_path / "r"
    jobs = [SimpleNamespace(report=str(report / "a"), golden="g/a"), SimpleNamespace(report=str(report / "b"),
                                                                                     golden="g/b")]
    results = [JobResult("a.mot", OK, "3/3 frames within tolerance"), JobResult("b.mot", OK, "3/3")]
    run = write_batch_report(jobs, results, report_dir=str(report), golden="g")
    assert "shard" not in run and run["golden"] == "g"
    assert [(m["motion"], m["dir"], m["golden"]) for m in run["motions"]] == [("a.mot", "a", "g/a"),
                                                                             ("b.mot", "b", "g/b")]
    assert sorted(p.name for p in report.iterdir()) == ["index.html", "report.json"]


def test_the_command_line_says_where_in_one_place():
    from preview.cli.common import report_place

    args = argparse.Namespace(report="check-report", golden="g", junit=None, shard="1/2")
    assert report_place(args) == {"report_dir": "check-report", "golden": "g", "junit": None, "shard": "1/2"}
    with pytest.raises(TypeError):                      # the library no longer takes the Namespace
        from preview.checks.report import write_single_report

        write_single_report(args, True, "ok")
