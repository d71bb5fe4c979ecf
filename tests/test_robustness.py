"""Bad values, interrupted and failed runs, and the exit-status contract."""

from __future__ import annotations

import errno
import os
import signal
import time

import numpy as np
import pytest

from conftest import ROOT, assert_one_line_error, run_cli, run_main
from preview.mot.motion import Curve, Motion
from preview.mot.write import write_mot

WOLF = ROOT / "assets/skeletons/wolf.json"
TROT = ROOT / "assets/motions/wolf_trot.mot"


def mot(tmp_path, name, *curves, frames=3):
    path = tmp_path / name
    path.write_bytes(write_mot(Motion(frames, False, list(curves))))
    return path


def render(*args):
    return run_main(*args, "--size", "48x48", "-q")


def test_nan_values_render_the_rest_pose_with_a_warning(tmp_path):
    path = mot(tmp_path, "nan.mot", Curve.make(-1, "full", "position.x", [0, 2], [0.0, float("nan")]))
    proc = render(path, "--skeleton", WOLF, "-o", tmp_path / "a.gif")
    assert proc.returncode == 0
    assert "non-finite value" in proc.stderr and "rest pose is used" in proc.stderr
    assert (tmp_path / "a.gif").stat().st_size > 0


@pytest.mark.parametrize("value, words", [(0.0, "zero scale on 'root'"), (-1.0, "negative scale on 'root'")])
def test_zero_and_negative_scale_are_drawn_with_a_warning(tmp_path, value, words):
    path = mot(tmp_path, "s.mot", *[Curve.make(-1, "single", f"scale.{a}", [0], [value]) for a in "xyz"])
    proc = render(path, "--skeleton", WOLF, "-o", tmp_path / "a.gif")
    assert proc.returncode == 0 and words in proc.stderr


def test_keys_beyond_the_frame_count_warn_and_still_shape_the_curve(tmp_path):
    path = mot(tmp_path, "late.mot", Curve.make(-1, "full", "position.x", [0, 10], [0.0, 1.0]), frames=3)
    proc = run_main("dump", path)
    assert proc.returncode == 0 and "past the last frame" in proc.stderr
    import json
    values = json.loads(proc.stdout)["channels"][0]["values"]
    assert len(values) == 3 and 0 < values[2] < 1


def test_positions_beyond_drawing_range_are_a_clear_error(tmp_path):
    path = mot(tmp_path, "far.mot", Curve.make(-1, "full", "position.x", [0, 2], [0.0, 1e20]))
    out = tmp_path / "a.gif"
    assert_one_line_error(render(path, "--skeleton", WOLF, "-o", out), "far.mot", "beyond what can be drawn")
    assert not out.exists()


@pytest.mark.slow
@pytest.mark.parametrize("sig, status", [(signal.SIGINT, 130), (signal.SIGTERM, 130)])
def test_interrupt_leaves_earlier_output_and_no_temporary_file(tmp_path, sig, status):
    """A real signal to this process while the command writes frames (its handler installed by main,
    as in a process of its own): the start-up of a process is test_faults_signals' business."""
    import threading

    from preview import interrupt

    path = mot(tmp_path, "long.mot", Curve.make(-1, "full", "rotation.y", [0, 2999], [0.0, 60.0]), frames=3000)
    out = tmp_path / "out.gif"
    out.write_bytes(b"earlier output")
    sent, done = threading.Event(), threading.Event()

    def interrupt_when_writing():
        while not done.is_set():     # only while the command runs: its handler is ours until then
            if any(p.name.endswith(".part") for p in tmp_path.iterdir()):   # frames are being written
                os.kill(os.getpid(), sig)
                sent.set()
                return
            time.sleep(0.005)

    old = {s: signal.getsignal(s) for s in interrupt.SIGNALS}
    sender = threading.Thread(target=interrupt_when_writing, daemon=True)
    try:
        sender.start()
        proc = run_main(path, "--skeleton", WOLF, "-o", out, "--size", "160x160", "-q")
    finally:
        done.set()
        sender.join()
        for s, handler in old.items():
            signal.signal(s, handler)
    assert sent.is_set(), "the render ended before its temporary file was seen"
    assert proc.returncode == status, proc.stderr
    assert proc.stderr.splitlines() == ["mot-preview: interrupted"]
    assert out.read_bytes() == b"earlier output"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.mot", "out.gif"]


def test_full_disk_midway_is_one_line_and_leaves_nothing_behind(tmp_path, monkeypatch, capsys):
    from preview.cli.main import main
    from preview.output import registry as write

    calls = {"n": 0}
    original = write.GifWriter.add

    def add(self, frame):
        calls["n"] += 1
        if calls["n"] == 5:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), self._tmp)
        return original(self, frame)

    monkeypatch.setattr(write.GifWriter, "add", add)
    out = tmp_path / "out.gif"
    out.write_bytes(b"earlier")
    status = main([str(TROT), "--skeleton", str(WOLF), "-o", str(out), "--size", "48x48", "-q"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and "No space left on device" in err[0]
    assert out.read_bytes() == b"earlier"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.gif"]


def test_a_render_failure_midway_leaves_nothing_behind(tmp_path, monkeypatch, capsys):
    from preview.cli.main import main
    from preview.errors import RenderError
    from preview.render.stick import FigureRenderer

    original = FigureRenderer._draw       # the GL step of render() and frames()

    def render_frame(self, frame):
        if frame == 7:
            raise RenderError("GL context lost")
        return original(self, frame)

    monkeypatch.setattr(FigureRenderer, "_draw", render_frame)
    out = tmp_path / "frames"
    status = main([str(TROT), "--skeleton", str(WOLF), "-o", f"{out}/", "--size", "48x48", "-q"])
    assert status == 2 and "GL context lost" in capsys.readouterr().err
    assert not out.exists()  # the directory made for the run is gone with it


def test_exit_status_contract(tmp_path):
    assert run_cli("frobnicate.mot", "--skeleton", WOLF, "-o", tmp_path / "a.gif").returncode == 2   # a process's
    assert run_main("info", TROT).returncode == 0
    assert run_main("info").returncode == 2  # usage
    assert run_main("--version").returncode == 0
    assert run_main().returncode == 2
    # 1 (check mismatch) is covered in test_cli_check.py, 130 above.


def test_absurd_sizes_are_refused_before_anything_is_allocated(tmp_path):
    proc = run_main(TROT, "--skeleton", WOLF, "-o", tmp_path / "a.gif", "--size", "100000x100000")
    assert_one_line_error(proc, "--size 100000x100000", "outside")
    assert list(tmp_path.iterdir()) == []
    np.testing.assert_equal(proc.stdout, "")
