"""`check --update` is atomic: interrupted or on a full disk, the earlier golden set is left whole."""

from __future__ import annotations

import errno
import os
import subprocess
import uuid

import numpy as np
import pytest

from conftest import ROOT, assert_one_line_error, run_main

WOLF = ROOT / "assets/skeletons/wolf.json"
IDLE = ROOT / "assets/motions/wolf_idle.mot"


def snapshot(directory) -> dict[str, bytes]:
    return {name: (directory / name).read_bytes() for name in sorted(os.listdir(directory))}


def update(golden, *extra):
    return run_main("check", IDLE, "--skeleton", WOLF, "--golden", golden, "--update", *extra)


@pytest.fixture
def earlier_set(tmp_path):
    golden = tmp_path / "golden"
    proc = update(golden, "--size", "32x32", "--frames", "0,10")
    assert proc.returncode == 0, proc.stderr
    (golden / "README.txt").write_text("what this set is for")
    return golden


def strays(parent) -> list[str]:
    return sorted(n for n in os.listdir(parent) if n.startswith("."))


def test_an_update_replaces_the_set_and_keeps_other_files(earlier_set):
    proc = update(earlier_set, "--size", "40x32", "--frames", "0,5,10,20")
    assert proc.returncode == 0, proc.stderr
    names = sorted(os.listdir(earlier_set))
    assert names == ["README.txt", "frame_0000.png", "frame_0001.png", "frame_0002.png", "frame_0003.png",
                     "golden.json"]
    assert strays(earlier_set.parent) == []
    assert run_main("check", IDLE, "--skeleton", WOLF, "--golden", earlier_set).returncode == 0


def test_fewer_frames_remove_the_earlier_ones(earlier_set):
    assert update(earlier_set, "--size", "32x32", "--frames", "3").returncode == 0
    assert sorted(os.listdir(earlier_set)) == ["README.txt", "frame_0000.png", "golden.json"]


@pytest.mark.parametrize("failure", [KeyboardInterrupt, OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))])
@pytest.mark.parametrize("exchange", [True, False])
def test_a_failed_update_leaves_the_earlier_set_byte_for_byte(earlier_set, monkeypatch, failure, exchange):
    from PIL import Image

    from preview.files import atomic as swap

    before = snapshot(earlier_set)
    real_save, calls = Image.Image.save, {"n": 0}

    def save(self, fp, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            raise failure
        return real_save(self, fp, *args, **kwargs)

    monkeypatch.setattr(Image.Image, "save", save)
    if not exchange:
        monkeypatch.setattr(swap, "exchange", lambda a, b: False)
    proc = update(earlier_set, "--size", "40x40", "--frames", "0,5,10,20")
    if failure is KeyboardInterrupt:
        assert proc.returncode == 130 and "interrupted" in proc.stderr
    else:
        assert_one_line_error(proc, "golden", "disk full", "earlier set is unchanged")
    assert snapshot(earlier_set) == before
    assert strays(earlier_set.parent) == []


def test_an_interrupt_while_swapping_without_the_exchange_puts_the_earlier_set_back(earlier_set, monkeypatch):
    from preview.files import atomic as swap

    before = snapshot(earlier_set)
    real_rename, calls = os.rename, {"n": 0}

    def rename(a, b):
        calls["n"] += 1
        if calls["n"] == 2:          # the new set into place: the old one is already aside
            raise KeyboardInterrupt
        return real_rename(a, b)

    monkeypatch.setattr(swap, "exchange", lambda a, b: False)
    monkeypatch.setattr(swap.os, "rename", rename)
    assert update(earlier_set, "--size", "40x40", "--frames", "0").returncode == 130
    assert snapshot(earlier_set) == before
    assert strays(earlier_set.parent) == []


def test_the_exchange_swaps_two_directories(tmp_path):
    from preview.files.atomic import exchange

    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "x").write_text("a")
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "y").write_text("b")
    if not exchange(str(tmp_path / "a"), str(tmp_path / "b")):
        pytest.skip("this file system has no RENAME_EXCHANGE; the two-rename fallback is tested above")
    assert os.listdir(tmp_path / "a") == ["y"] and os.listdir(tmp_path / "b") == ["x"]


def test_a_broken_golden_json_is_replaced_by_an_update(earlier_set):
    (earlier_set / "golden.json").write_text('{"format": 1, "render": {"zoom": "x"}}')
    assert run_main("check", IDLE, "--skeleton", WOLF, "--golden", earlier_set).returncode == 2
    assert update(earlier_set, "--size", "32x32", "--frames", "0").returncode == 0
    assert run_main("check", IDLE, "--skeleton", WOLF, "--golden", earlier_set).returncode == 0


def test_an_update_on_a_really_full_disk(tmp_path):
    if os.geteuid() != 0:
        pytest.skip("a real full disk needs root to mount a small tmpfs; the fake ENOSPC above still runs")
    disk = tmp_path / f"disk-{uuid.uuid4().hex[:8]}"
    disk.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=96k", "tmpfs", str(disk)], capture_output=True,
                          text=True)
    if proc.returncode != 0:
        pytest.skip(f"mount -t tmpfs is not permitted here: {proc.stderr.strip()}")
    try:
        golden = disk / "golden"
        assert update(golden, "--size", "32x32", "--frames", "0").returncode == 0
        before = snapshot(golden)
        proc = update(golden, "--size", "256x256", "--frames", ",".join(map(str, range(0, 60, 2))))
        assert_one_line_error(proc, str(golden), "disk full")
        assert snapshot(golden) == before and strays(disk) == []
        assert run_main("check", IDLE, "--skeleton", WOLF, "--golden", golden).returncode == 0
    finally:
        subprocess.run(["umount", "-l", str(disk)], check=False)


def test_save_golden_returns_the_final_paths(tmp_path):
    from preview.checks.golden import load_frames, load_meta, save_golden
    from preview.view.options import RenderOptions

    frames = [np.full((16, 16, 3), v, np.uint8) for v in (10, 200)]
    paths = save_golden(str(tmp_path / "g"), frames, [0, 1.5], RenderOptions(size=(16, 16)))
    assert paths == [str(tmp_path / "g" / "frame_0000.png"), str(tmp_path / "g" / "frame_0001.png")]
    meta = load_meta(str(tmp_path / "g"))
    assert [f["time"] for f in meta["frames"]] == [0.0, 1.5]
    assert [int(f[0, 0, 0]) for f in load_frames(str(tmp_path / "g"), meta)] == [10, 200]
