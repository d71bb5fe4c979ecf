"""Several motions in one command: one summary line each, and one broken file never stops the others."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from PIL import Image

from conftest import ROOT, assert_one_line_error, run_main
from support.images import gif_info

ASSETS = ROOT / "assets"
WOLF = ASSETS / "skeletons" / "wolf.json"
SMALL = ["--size", "32x32"]


@pytest.fixture
def motions(tmp_path):
    """Two good wolf motions (25 frames and a single pose) and a truncated one, in the order given."""
    trot, alert = tmp_path / "trot.mot", tmp_path / "alert.mot"
    shutil.copy(ASSETS / "motions" / "wolf_trot.mot", trot)
    shutil.copy(ASSETS / "motions" / "wolf_alert.mot", alert)
    broken = tmp_path / "broken.mot"
    broken.write_bytes(trot.read_bytes()[:30])
    return trot, broken, alert


def test_render_several_into_a_directory(tmp_path, motions):
    trot, broken, alert = motions
    proc = run_main(trot, broken, alert, "--skeleton", WOLF, "-o", tmp_path / "out", "--end", "4", *SMALL)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stdout.splitlines()
    assert len(lines) == 3
    assert lines[0] == f"{trot}: ok (wrote {tmp_path / 'out' / 'trot.gif'}: 5 frames, 32×32, 0.17 s, loops)"
    assert lines[1].startswith(f"{broken}: error: byte 24: record count")
    assert lines[2].startswith(f"{alert}: ok (wrote ")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["alert.gif", "trot.gif"]
    assert gif_info(tmp_path / "out" / "trot.gif")[:2] == (5, (32, 32))
    assert gif_info(tmp_path / "out" / "alert.gif")[:2] == (5, (32, 32))   # --end 4 holds the single pose
    assert "3 motions: 2 ok, 0 failed, 1 error" in proc.stderr


def test_jobs_in_worker_processes_write_the_same_files(tmp_path, motions):
    trot, broken, alert = motions
    args = [trot, broken, alert, "--skeleton", WOLF, "--end", "4", *SMALL, "--format", "webp"]
    serial = run_main(*args, "-o", tmp_path / "serial")
    parallel = run_main(*args, "-o", tmp_path / "parallel", "--jobs", "2")   # workers are processes all the same
    assert serial.returncode == parallel.returncode == 2, parallel.stderr
    assert parallel.stdout.replace("parallel", "serial") == serial.stdout
    for name in ("trot.webp", "alert.webp"):
        assert (tmp_path / "serial" / name).read_bytes() == (tmp_path / "parallel" / name).read_bytes()
    assert "Traceback" not in parallel.stderr


def test_check_several_against_a_golden_directory(tmp_path, motions):
    trot, broken, alert = motions
    golden, report = tmp_path / "golden", tmp_path / "report"
    update = run_main("check", trot, alert, "--skeleton", WOLF, "--golden", golden, "--update", "--frames", "0,6",
                      *SMALL)
    assert update.returncode == 0, update.stderr
    assert sorted(p.name for p in golden.iterdir()) == ["alert", "trot"]
    ok = run_main("check", trot, alert, "--skeleton", WOLF, "--golden", golden, "--report", report)
    assert ok.returncode == 0, ok.stdout + ok.stderr
    assert ok.stdout.splitlines() == [f"{trot}: ok (2/2 frames within tolerance)",
                                      f"{alert}: ok (2/2 frames within tolerance)"]
    # trot's golden frames now show the alert pose: that check fails, the other still passes.
    shutil.rmtree(golden / "trot")
    shutil.copytree(golden / "alert", golden / "trot")
    failed = run_main("check", trot, alert, "--skeleton", WOLF, "--golden", golden, "--report", report)
    assert failed.returncode == 1
    first, second = failed.stdout.splitlines()
    assert first.startswith(f"{trot}: FAIL (") and f"report in {report / 'trot'}" in first
    assert second.startswith(f"{alert}: ok")
    assert (report / "trot").is_dir() and not (report / "alert").exists()
    # A broken motion and a motion without a golden set are errors (exit 2); the others are still checked.
    errors = run_main("check", trot, broken, alert, "--skeleton", WOLF, "--golden", golden / "trot",
                      "--report", report)
    assert errors.returncode == 2
    assert [line.split(": ", 2)[1] for line in errors.stdout.splitlines()] == ["error", "error", "error"]
    assert "no golden set here" in errors.stdout.splitlines()[0]


@pytest.mark.parametrize("extra, needles", [
    (["-o", "out.gif"], ["-o out.gif", "expected a directory"]),
    (["-o", "missing/deeper/out"], ["does not exist"]),
    (["-o", "out", "--jobs", "0"], ["--jobs 0"]),
    (["-o", "out", "--size", "3x3"], ["--size 3x3"]),
])
def test_batch_usage_errors_are_one_line(tmp_path, motions, extra, needles):
    trot, _, alert = motions
    proc = run_main(trot, alert, "--skeleton", WOLF, *extra, cwd=tmp_path)
    assert_one_line_error(proc, *needles)
    assert proc.stdout == ""


def test_same_stem_twice_is_refused(tmp_path, motions):
    trot, _, _ = motions
    other = tmp_path / "sub"
    other.mkdir()
    shutil.copy(trot, other / "trot.mot")
    assert_one_line_error(run_main(trot, other / "trot.mot", "--skeleton", WOLF, "-o", tmp_path / "out"),
                          "would both write 'trot'")


def test_one_motion_keeps_its_old_meaning_of_a_directory(tmp_path, motions):
    trot, _, _ = motions
    out = tmp_path / "frames"
    out.mkdir()
    proc = run_main(trot, "--skeleton", WOLF, "-o", out, "--end", "2", *SMALL)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == "" and f"wrote {out}: 3 frames" in proc.stderr
    assert sorted(p.name for p in out.iterdir()) == ["frame_0000.png", "frame_0001.png", "frame_0002.png"]
    assert np.asarray(Image.open(out / "frame_0000.png")).shape == (32, 32, 3)
