"""`--shard K/N` splits a batch deterministically; `report merge` puts the shards' reports together again."""

from __future__ import annotations

import json
import shutil
import xml.etree.ElementTree as ET

import pytest

from conftest import ROOT, assert_one_line_error, run_cli, run_main
from preview.batch.shard import parse_shard, shard_motions
from preview.errors import UsageError
from support.motions import turned_neck

ASSETS = ROOT / "assets"
WOLF = ASSETS / "skeletons" / "wolf.json"


def test_shards_cover_every_motion_once_whatever_the_order():
    motions = [f"lib/m{i:03d}.mot" for i in range(23)][::-1]
    shards = [shard_motions(motions, f"{k}/4") for k in range(1, 5)]
    assert sorted(m for shard in shards for m in shard) == sorted(motions)
    assert sorted(len(s) for s in shards) == [5, 6, 6, 6]
    assert shards[0] == [m for m in motions if m in {f"lib/m{i:03d}.mot" for i in range(0, 23, 4)}]
    assert shard_motions(sorted(motions), "2/4") == sorted(shards[1])          # order given does not matter
    assert shard_motions(["b/x.mot", "a/y.mot"], "1/2") == ["b/x.mot"]           # by stem, not by path
    assert shard_motions(["a.mot"], "2/2") == []


@pytest.mark.parametrize("text", ["0/2", "3/2", "1/0", "x", "1/2/3", ""])
def test_bad_shards_are_refused(text):
    with pytest.raises(UsageError, match="--shard"):
        parse_shard(text)


@pytest.mark.slow
def test_sharded_checks_merge_into_one_report(tmp_path):
    names = ["idle", "alert", "trot"]
    motions = []
    for name in names:
        shutil.copy(ASSETS / "motions" / f"wolf_{name}.mot", tmp_path / f"{name}.mot")
        motions.append(tmp_path / f"{name}.mot")
    golden = tmp_path / "golden"
    for k in (1, 2):
        update = run_main("check", *motions, "--skeleton", WOLF, "--golden", golden, "--update", "--frames", "0,20",
                          "--size", "48x40", "--shard", f"{k}/2")
        assert update.returncode == 0, update.stderr
    assert sorted(p.name for p in golden.iterdir()) == sorted(names)
    turned_neck(motions[0], motions[0])                                          # idle changes
    reports = []
    for k in (1, 2):
        report = tmp_path / f"report{k}"
        proc = run_main("check", *motions, "--skeleton", WOLF, "--golden", golden, "--shard", f"{k}/2",
                        "--report", report, "--junit", tmp_path / f"junit{k}.xml")
        run = json.loads((report / "report.json").read_text())
        assert run["shard"] == f"{k}/2"
        assert [e["motion"] for e in run["motions"]] == [str(m) for m in motions if m in
                                                         shard_motions(motions, f"{k}/2")]
        reports.append((report, proc.returncode, run))
    # Sorted stems alert, idle, trot: shard 1 has alert and trot, shard 2 idle (the changed one).
    assert [r[1] for r in reports] == [0, 1]
    merged, junit = tmp_path / "merged", tmp_path / "merged.xml"
    proc = run_cli("report", "merge", reports[0][0], reports[1][0], "-o", merged, "--junit", junit)
    assert proc.returncode == 1, proc.stderr
    assert "merged 2 reports" in proc.stderr and "3 motions: 2 ok, 1 failed, 0 errors" in proc.stderr
    run = json.loads((merged / "report.json").read_text())
    assert sorted(e["motion"] for e in run["motions"]) == sorted(str(m) for m in motions)
    failed = [e for e in run["motions"] if e["status"] == "FAIL"]
    assert len(failed) == 1 and failed[0]["dir"] == "idle" and f"report in {merged / 'idle'}" in failed[0]["text"]
    assert list((merged / "idle").glob("frame_*_actual.png"))
    page = (merged / "index.html").read_text()
    assert page.count('<details open>') == 1 and page.count("<details>") == 2 and "data:image/png" in page
    suite = ET.parse(junit).getroot()
    assert (suite.get("tests"), suite.get("failures"), suite.get("errors")) == ("3", "1", "0")
    assert str(merged / "idle") in suite.find("testcase/failure").text


def test_merging_refuses_a_motion_twice_and_a_directory_without_a_report(tmp_path):
    idle = ASSETS / "motions" / "wolf_idle.mot"
    golden = tmp_path / "golden"
    assert run_main("check", idle, "--skeleton", WOLF, "--golden", golden, "--update", "--frames", "0",
                    "--size", "32x32").returncode == 0
    for name in ("a", "b"):
        run_main("check", idle, "--skeleton", WOLF, "--golden", golden, "--report", tmp_path / name)
    assert_one_line_error(run_main("report", "merge", tmp_path / "a", tmp_path / "b", "-o", tmp_path / "m"),
                          "wolf_idle", "both")
    assert_one_line_error(run_main("report", "merge", tmp_path / "a", golden, "-o", tmp_path / "m"),
                          "no report.json here")
    assert not (tmp_path / "m").exists()


def test_a_shard_renders_only_its_motions_laid_out_as_a_batch(tmp_path):
    trot = ASSETS / "motions" / "wolf_trot.mot"
    alert = ASSETS / "motions" / "wolf_alert.mot"
    proc = run_main(trot, alert, "--skeleton", WOLF, "-o", tmp_path / "out", "--end", "2", "--size", "32x32",
                    "--shard", "2/2")
    assert proc.returncode == 0, proc.stderr
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["wolf_trot.gif"]
    empty = run_main(alert, "--skeleton", WOLF, "-o", tmp_path / "none", "--end", "2", "--shard", "2/2")
    assert empty.returncode == 0 and empty.stdout == "" and "0 motions" in empty.stderr


def test_a_bad_shard_stops_the_command_before_any_work(tmp_path, capsys):
    from preview.cli.main import main

    trot = ASSETS / "motions" / "wolf_trot.mot"
    with pytest.raises(SystemExit) as exit_:
        main([str(trot), str(trot), "--skeleton", str(WOLF), "-o", str(tmp_path / "out"), "--shard", "3/2"])
    assert exit_.value.code == 2 and "expected 1 <= K <= N" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
