"""Smoothing and encoding in a second process (preview.output.process): the output one process writes, the
child's errors raised in the parent, and nothing left behind however the run stops."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import ROOT, run_main
from preview.errors import OutputError
from preview.output import process as encoder
from preview.output.registry import open_writer, write_frames
from preview.render.antialias import smooth_edges
from support.images import read_animation, read_gif, read_video

WOLF = ROOT / "assets/skeletons/wolf.json"
TROT = ROOT / "assets/motions/wolf_trot.mot"
IDLE = ROOT / "assets/motions/wolf_idle.mot"


def drawn(n=6, size=(48, 64)):
    """Pictures with hard diagonal edges (what smoothing changes) and the boxes to smooth them in."""
    height, width = size
    y, x = np.mgrid[:height, :width]
    out = []
    for i in range(n):
        pixels = np.full((height, width, 3), 230, np.uint8)
        inside = (x - 2 * i) > 0.6 * y + 5
        pixels[inside] = (40, 90, 160)
        out.append((pixels, (4, 4, width - 4, height - 4)))
    return out


def in_one_process(items, target, kind, **options):
    frames = [smooth_edges(p, box) for p, box in items]
    write_frames(frames, open_writer(target, kind, fps=30, loop=True, **options))
    return frames


def apart(items, target, kind, **options):
    process = encoder.EncodingProcess().open(target, kind, fps=30, loop=True, **options)
    encoder.write_drawn(((p.copy(), box) for p, box in items), process)
    return process


@pytest.mark.parametrize("kind, name", [("gif", "a.gif"), ("png-dir", "frames"), ("mp4", "a.mp4"),
                                        ("webp", "a.webp")])
def test_the_second_process_writes_what_one_process_writes(tmp_path, kind, name):
    items = drawn()
    palette = {"palette_frames": [items[0][0]]} if kind == "gif" else {}
    (tmp_path / "one").mkdir()
    (tmp_path / "two").mkdir()
    smoothed = in_one_process(items, str(tmp_path / "one" / name), kind, **palette)
    assert not np.array_equal(smoothed[0], items[0][0])              # the smoothing did something
    process = apart(items, str(tmp_path / "two" / name), kind, **palette)
    assert process.count == len(items) and process.size == (64, 48)
    assert process.summary(30, True).startswith("6 frames, 64×48, 0.20 s")
    one, two = tmp_path / "one" / name, tmp_path / "two" / name
    if kind == "gif":
        (a, *a_rest), (b, *b_rest) = read_gif(one), read_gif(two)
        assert len(a) == len(items) and np.array_equal(a, b) and a_rest == b_rest
    elif kind == "mp4":
        a, b = read_video(one)[1], read_video(two)[1]
        assert len(a) == len(items) and np.array_equal(a, b)
    elif kind == "webp":
        (a, *a_rest), (b, *b_rest) = read_animation(one), read_animation(two)
        assert np.array_equal(a, b) and a_rest == b_rest and np.array_equal(a, smoothed)    # lossless
    else:
        files = sorted(os.listdir(one))
        assert files == sorted(os.listdir(two)) and len(files) == len(items)
        assert all((one / f).read_bytes() == (two / f).read_bytes() for f in files)
    assert sorted(os.listdir(tmp_path / "two")) == [name]             # no temporary file left


def test_an_error_in_the_second_process_is_raised_in_the_first_and_leaves_nothing(tmp_path):
    items = drawn(4)
    items[2] = (np.zeros((10, 10, 3), np.uint8), None)                # another size
    target = str(tmp_path / "a.gif")
    with pytest.raises(OutputError, match="frame 2 is 10×10, the first was 64×48") as caught:
        apart(items, target, "gif", palette_frames=[items[0][0]])
    assert caught.value.file == target
    assert os.listdir(tmp_path) == []


def test_an_output_that_cannot_be_opened_is_the_writers_error(tmp_path):
    (tmp_path / "taken").write_text("a file where the directory should be")
    with pytest.raises(OutputError, match="cannot write") as caught:
        apart(drawn(2), str(tmp_path / "taken" / "frames"), "png-dir")
    assert "taken" in caught.value.file


def test_an_interrupt_midway_leaves_nothing(tmp_path):
    def frames():
        for i, item in enumerate(drawn(8)):
            if i == 5:
                raise KeyboardInterrupt
            yield item

    process = encoder.EncodingProcess().open(str(tmp_path / "a.gif"), "gif", fps=30, loop=True,
                                             palette_frames=[drawn(1)[0][0]])
    with pytest.raises(KeyboardInterrupt):
        encoder.write_drawn(frames(), process)
    assert process._process is None                                   # waited for: it has exited
    assert os.listdir(tmp_path) == []                                 # and removed its file first


def test_a_killed_parent_leaves_nothing(tmp_path):
    """SIGKILL of the drawing process: the encoding process reads end-of-file, removes its
    temporary file and exits."""
    script = (
        "import os, signal, sys\n"
        "import numpy as np\n"
        "from preview.output import process as encoder\n"
        "p = encoder.EncodingProcess().open(sys.argv[1], 'gif', fps=30, loop=True,\n"
        "                                   palette_frames=[np.zeros((32, 32, 3), np.uint8)])\n"
        "for i in range(5):\n"
        "    p.add(np.full((32, 32, 3), 20 * i, np.uint8))\n"
        "import time\n"
        "while not any(n.endswith('.part') for n in os.listdir(os.path.dirname(sys.argv[1]))):\n"
        "    time.sleep(0.01)\n"                # the child is writing its temporary file
        "print(p._process.pid, flush=True)\n"
        "os.kill(os.getpid(), signal.SIGKILL)\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-c", script, str(tmp_path / "a.gif")], capture_output=True,
                          text=True, env=env, timeout=60)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    child = int(proc.stdout.split()[0])
    deadline = time.monotonic() + 20
    while os.path.exists(f"/proc/{child}") and time.monotonic() < deadline:
        if open(f"/proc/{child}/stat").read().split()[2] == "Z":
            break                                                      # exited, not yet reaped
        time.sleep(0.05)
    assert os.listdir(tmp_path) == []


def test_a_long_output_is_encoded_apart_with_the_same_frames(tmp_path, monkeypatch):
    started = []

    class Recording(encoder.EncodingProcess):
        def __init__(self):
            started.append(self)
            super().__init__()

    monkeypatch.setattr(encoder, "EncodingProcess", Recording)
    monkeypatch.setattr(encoder, "MIN_PIXELS", 49 * 48 * 48)          # small enough for a quick test
    common = (TROT, "--skeleton", WOLF, "--fps", "60", "--size", "48x48", "-q")   # 49 frames
    assert run_main(*common, "-o", tmp_path / "two.gif").returncode == 0
    assert len(started) == 1
    monkeypatch.setattr(encoder, "MIN_PIXELS", 10**12)
    assert run_main(*common, "-o", tmp_path / "one.gif").returncode == 0
    assert len(started) == 1
    one, two = read_gif(tmp_path / "one.gif"), read_gif(tmp_path / "two.gif")
    assert len(one[0]) == 49 and np.array_equal(one[0], two[0]) and one[1:] == two[1:]


def test_only_large_outputs_outside_daemon_workers_go_apart(monkeypatch):
    """A --jobs worker is a daemon process, which multiprocessing forbids to start children
    (it would fail each long job): there the command encodes in threads."""
    import multiprocessing
    from types import SimpleNamespace

    assert encoder.worthwhile(120, 480, 480) and encoder.worthwhile(30, 960, 960)
    assert not encoder.worthwhile(119, 480, 480) and not encoder.worthwhile(3000, 32, 32)
    monkeypatch.setattr(multiprocessing, "current_process", lambda: SimpleNamespace(daemon=True))
    assert not encoder.worthwhile(10_000, 480, 480)


def test_a_second_process_that_cannot_start_is_a_warning_and_the_command_encodes_itself(tmp_path, monkeypatch):
    fake = tmp_path / "python"
    fake.write_text("#!/bin/sh\necho 'ModuleNotFoundError: No module named preview' >&2\nexit 3\n")
    fake.chmod(0o755)
    monkeypatch.setattr(encoder.sys, "executable", str(fake))
    monkeypatch.setattr(encoder, "MIN_PIXELS", 1)
    proc = run_main(TROT, "--skeleton", WOLF, "--fps", "60", "--size", "48x48", "-q", "-o", tmp_path / "a.gif")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.splitlines() == [
        f"mot-preview: warning: {tmp_path / 'a.gif'}: the encoding process did not start (exit status 3: "
        "ModuleNotFoundError: No module named preview); encoding in this process"]
    assert len(read_gif(tmp_path / "a.gif")[0]) == 49
    assert sorted(os.listdir(tmp_path)) == ["a.gif", "python"]


def _fails(code):
    def fail(*args, **kwargs):
        raise OSError(code, os.strerror(code))
    return fail


@pytest.mark.parametrize("how", ["read-only", "no inode", "full", "tiny"])
def test_frames_go_over_the_socket_when_dev_shm_cannot_hold_the_ring(tmp_path, monkeypatch, caplog, how):
    """/dev/shm read-only or out of inodes (the shared file cannot be made), full or too small for the
    ring (it cannot be reserved: Docker gives 64 MiB): no SIGBUS, no error, the same output, one warning."""
    import errno
    import logging
    import tempfile

    items = drawn()
    in_one_process(items, str(tmp_path / "one.gif"), "gif", palette_frames=[items[0][0]])
    if how in ("read-only", "no inode"):
        real = tempfile.TemporaryFile
        code = errno.EROFS if how == "read-only" else errno.ENOSPC
        monkeypatch.setattr(encoder.tempfile, "TemporaryFile",
                            lambda *a, dir=None, **k: _fails(code)() if dir == "/dev/shm" else real(*a, dir=dir, **k))
    else:
        monkeypatch.setattr(encoder.os, "posix_fallocate", _fails(errno.ENOSPC if how == "full" else errno.EFBIG))
    caplog.set_level(logging.WARNING, logger="preview")
    process = apart(items, str(tmp_path / "two.gif"), "gif", palette_frames=[items[0][0]])
    assert process.count == len(items)
    assert np.array_equal(read_gif(tmp_path / "one.gif")[0], read_gif(tmp_path / "two.gif")[0])
    warnings = [r.getMessage() for r in caplog.records]
    assert len(warnings) == 1 and "/dev/shm" in warnings[0] and "socket" in warnings[0], warnings


@pytest.mark.slow
def test_sigterm_to_a_real_command_encoding_apart_exits_130_and_leaves_nothing(tmp_path):
    """As a user runs it: python -m preview, a large GIF (121 frames of 480 × 480, encoded apart),
    SIGTERM once the encoding process writes; both processes gone, the earlier output kept."""
    out = tmp_path / "a.gif"
    out.write_bytes(b"earlier output")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "preview", str(TROT), "--skeleton", str(WOLF), "--fps", "150",
                             "--size", "480x480", "-q", "-o", str(out)], stderr=subprocess.PIPE, text=True, env=env)
    try:
        deadline = time.monotonic() + 60
        while not any(p.name.endswith(".part") for p in tmp_path.iterdir()):
            assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read() if proc.stderr else ""
            time.sleep(0.005)
        encoders = [int(p) for p in os.listdir("/proc") if p.isdigit() and _is_encoder_of(int(p), proc.pid)]
        assert len(encoders) == 1
        proc.send_signal(signal.SIGTERM)
        stderr = proc.communicate(timeout=60)[1]
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130 and stderr.splitlines() == ["mot-preview: interrupted"], stderr
    assert not os.path.exists(f"/proc/{encoders[0]}") or _state(encoders[0]) == "Z"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif"] and out.read_bytes() == b"earlier output"


def _state(pid: int) -> str:
    return open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0]


def _is_encoder_of(pid: int, parent: int) -> bool:
    try:
        stat = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
        return int(stat[1]) == parent and b"preview.output.process" in open(f"/proc/{pid}/cmdline", "rb").read()
    except OSError:
        return False


def test_a_failure_at_the_childs_commit_is_one_line_naming_the_output(tmp_path):
    """The child's writer fails at commit (here: a directory took the target's name meanwhile): the
    parent raises it as the command would, and the temporary file goes."""
    target = tmp_path / "a.gif"
    items = drawn(3)

    def frames():
        yield from items
        target.mkdir()                                   # after the last frame, before the commit

    process = encoder.EncodingProcess().open(str(target), "gif", fps=30, loop=True,
                                             palette_frames=[items[0][0]])
    with pytest.raises(OutputError, match="cannot write") as caught:
        encoder.write_drawn(frames(), process)
    assert caught.value.file == str(target)
    assert os.listdir(tmp_path) == ["a.gif"] and target.is_dir() and os.listdir(target) == []


@pytest.mark.parametrize("kind, name", [("gif", "a.gif"), ("png-dir", "frames"), ("png-pattern", "f_%04d.png"),
                                        ("mp4", "a.mp4")])
def test_a_dying_encoding_process_leaves_nothing_behind(tmp_path, kind, name):
    """The child killed while it writes: the parent removes its temporary file or directory of frames."""
    from preview.errors import OutputError

    target = str(tmp_path / name)
    (tmp_path / "mine.txt").write_text("not the encoder's")
    palette = {"palette_frames": [drawn(1)[0][0]]} if kind == "gif" else {}
    process = encoder.EncodingProcess().open(target, kind, fps=30, loop=True, **palette)
    items = drawn(40)
    with pytest.raises(OutputError, match="the encoding process stopped"):
        for i, item in enumerate(items):
            process.add(*item)
            if i == 3:
                deadline = time.monotonic() + 20
                while not any(n.endswith(".part") for n in os.listdir(tmp_path)):   # it is writing
                    assert time.monotonic() < deadline
                    time.sleep(0.01)
                os.kill(process._process.pid, signal.SIGKILL)
        process.commit()
    process.abort()
    assert os.listdir(tmp_path) == ["mine.txt"]


@pytest.mark.skipif(not sys.platform.startswith("linux") or os.confstr("CS_GNU_LIBC_VERSION") is None,
                    reason="glibc's mallopt")
def test_the_child_keeps_its_freed_memory_under_glibc():
    """The child sets glibc's thresholds (a fresh interpreter here, as the child is): a failed call
    would bring back a page fault for every page of every frame, and nothing else would fail."""
    code = "from preview.output.child import keep_freed_memory as k; print(k())"
    result = subprocess.run([sys.executable, "-c", code],
                            cwd=ROOT, capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert result.stdout.split() == ["True"], result.stderr


def test_the_child_starts_with_single_threaded_blas_and_this_package_on_its_path(tmp_path):
    from preview.output.child import child_environment

    env = child_environment({"PATH": os.environ.get("PATH", ""), "PYTHONPATH": "/elsewhere"})
    assert env["OPENBLAS_NUM_THREADS"] == "1"
    assert env["PYTHONPATH"].split(os.pathsep) == [str(ROOT), "/elsewhere"]
    assert child_environment({"OPENBLAS_NUM_THREADS": "4"})["OPENBLAS_NUM_THREADS"] == "4"
    # Found through that path alone (no site-packages, so not through an installed copy).
    found = subprocess.run([sys.executable, "-S", "-c", "import preview; print(preview.__file__)"], cwd=tmp_path,
                           env=env, capture_output=True, text=True)
    assert found.stdout.strip() == str(ROOT / "preview" / "__init__.py"), found.stderr
