"""Batches that stop: interrupt the parent, the whole group, or kill the parent outright — the
workers go too, clean their temporary files, and earlier outputs stay byte for byte."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from conftest import ROOT, run_main
from preview.mot.motion import Curve, Motion
from preview.mot.write import write_mot

WOLF = ROOT / "assets/skeletons/wolf.json"


def descendants(pid: int) -> list[int]:
    """Every process below ``pid`` (from /proc): the workers, and the forkserver they were forked from."""
    parents = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            parents[int(entry.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    found, frontier = [], [pid]
    while frontier:
        below = [child for child, parent in parents.items() if parent in frontier]
        found += below
        frontier = below
    return found


def parent_of(pid: int) -> int | None:
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
    except OSError:
        return None


def alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


#: Seconds after which a wait is a hang, not a slow machine.
HANG = 120


def wait_until(condition, proc: subprocess.Popen | None, what: str) -> None:
    """Poll ``condition()`` until it holds; fail if ``proc`` exits first or after :data:`HANG` seconds."""
    deadline = time.monotonic() + HANG
    while not condition():
        if proc is not None and proc.poll() is not None:
            pytest.fail(f"exited {proc.returncode} before {what}: {proc.communicate()}")
        if time.monotonic() > deadline:
            pytest.fail(f"waited {HANG} s for {what}")
        time.sleep(0.05)


def long_motion(path: Path, frames: int = 3000) -> Path:
    """A motion that takes seconds to render after its last worker starts writing (3 000 frames of
    32×32: about 8 s here), so a batch of it is surely still running when stopped; fewer frames to
    plan than minutes' worth would be, and a worker that does not stop finishes it soon."""
    curve = Curve.make(-1, "full", "rotation.y", [0, frames - 1], [0.0, frames / 50])
    path.write_bytes(write_mot(Motion(frames, True, [curve])))
    return path


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="finds the workers through /proc (Linux)")
@pytest.mark.parametrize("how", ["SIGTERM to the parent", "SIGINT to the group", "SIGTERM to the group",
                                 "SIGHUP to the group", "SIGKILL to the parent"])
def test_a_stopped_batch_stops_its_workers_and_keeps_earlier_outputs(tmp_path, how):
    """Earlier outputs stay; with SIGTERM to the group (a CI job cancelled) the batch makes its
    directory, and removes it again: the command waits for its workers' clean-up, which it cannot if
    the process they were forked from went first. SIGHUP (a terminal closed) is SIGTERM; nothing is left
    in the temporary directory either (multiprocessing's ``pymp-*``, the forkserver's socket)."""
    a, b = long_motion(tmp_path / "a.mot"), long_motion(tmp_path / "b.mot")
    out = tmp_path / "out"
    made = how == "SIGTERM to the group"
    if not made:
        out.mkdir()
        (out / "a.gif").write_bytes(b"earlier a")
        (out / "b.gif").write_bytes(b"earlier b")
    temporary = Path(tempfile.mkdtemp(prefix="mp"))     # short: the forkserver's socket lives in it
    env = dict(os.environ, PYTHONPATH=str(ROOT), TMPDIR=str(temporary))
    proc = subprocess.Popen([sys.executable, "-m", "preview", str(a), str(b), "--skeleton", str(WOLF), "-o", str(out),
                             "--jobs", "2", "--size", "32x32"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env, start_new_session=True)
    try:
        # Conditions, not timings: signal once both workers are writing (however long a busy machine
        # takes to start them), then wait until they are gone. The deadlines only keep a hang from
        # blocking the suite; a worker that went on instead of stopping would finish its render and
        # replace an earlier output, which the checks below catch.
        wait_until(lambda: out.is_dir() and len([p for p in os.listdir(out) if p.endswith(".part")]) >= 2, proc,
                   "both workers writing")
        below = descendants(proc.pid)       # the workers, the forkserver, multiprocessing's resource tracker
        # The workers are what the forkserver forked (or, spawned, the command's children that are
        # not the resource tracker).
        workers = [p for p in below if parent_of(p) != proc.pid or
                   b"resource_tracker" not in Path(f"/proc/{p}/cmdline").read_bytes() and
                   b"forkserver" not in Path(f"/proc/{p}/cmdline").read_bytes()]
        assert len(workers) >= 2, (below, workers)
        if how == "SIGTERM to the parent":
            proc.send_signal(signal.SIGTERM)
        elif how.endswith("to the group"):
            os.killpg(proc.pid, getattr(signal, how.split()[0]))
        else:
            proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=HANG)
        # The command waits for its workers: none is left running when it has exited.
        left = [w for w in workers if alive(w)]
        stdout, stderr = proc.communicate(timeout=HANG)
        if how != "SIGKILL to the parent":
            assert left == [], (left, stderr)
        wait_until(lambda: not any(alive(p) for p in below), None, "every process below the command to go")
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    if how != "SIGKILL to the parent":
        assert proc.returncode == 130, (proc.returncode, stderr)
        assert stderr.splitlines() == ["mot-preview: interrupted"], stderr
        assert os.listdir(temporary) == [], stderr
    shutil.rmtree(temporary)      # a killed parent cannot remove multiprocessing's: it is not asked to
    if made:
        assert sorted(os.listdir(tmp_path)) == ["a.mot", "b.mot"], (sorted(os.listdir(tmp_path)), stderr)
        return
    assert (out / "a.gif").read_bytes() == b"earlier a" and (out / "b.gif").read_bytes() == b"earlier b"
    assert sorted(os.listdir(out)) == ["a.gif", "b.gif"], (sorted(os.listdir(out)), stderr)
    assert sorted(os.listdir(tmp_path)) == ["a.mot", "b.mot", "out"]


def test_a_batch_that_made_its_directory_and_wrote_nothing_removes_it(tmp_path):
    broken = tmp_path / "broken.mot"
    broken.write_bytes(b"mtb3")
    other = tmp_path / "other.mot"
    other.write_bytes(b"mtb3\x01")
    proc = run_main(broken, other, "--skeleton", WOLF, "-o", tmp_path / "out", "--size", "32x32")
    assert proc.returncode == 2
    assert not (tmp_path / "out").exists()
    (tmp_path / "kept").mkdir()
    run_main(broken, other, "--skeleton", WOLF, "-o", tmp_path / "kept", "--size", "32x32")
    assert (tmp_path / "kept").is_dir()      # it was there before: not ours to remove


@pytest.mark.slow
def test_a_worker_that_dies_is_one_error_and_a_new_one_takes_the_next_job(tmp_path):
    import threading

    from preview.batch.workers import Pool
    from preview.checks.verdict import OK
    from preview.cli.batch import batch_jobs
    from preview.cli.commands.render import render_job
    from preview.cli.parser import build_parser

    a = long_motion(tmp_path / "a.mot", 3000)
    out = tmp_path / "out"
    args = build_parser().parse_args(["render", str(a), str(ROOT / "assets/motions/wolf_alert.mot"), "--skeleton",
                                      str(WOLF), "-o", str(out), "--size", "32x32"])
    args.argv = []
    jobs = batch_jobs(args, render_job)
    with Pool(1) as pool:
        def writing() -> bool:
            try:                        # the job may not have made the directory yet
                return any(p.endswith(".part") for p in os.listdir(out))
            except FileNotFoundError:
                return False

        def kill_when_writing():
            deadline = time.monotonic() + HANG
            while not writing() and time.monotonic() < deadline:
                time.sleep(0.02)
            for process, _ in list(pool.workers.values()):
                process.kill()

        killer = threading.Thread(target=kill_when_writing)
        killer.start()
        results = dict(pool.run(jobs))
        killer.join()
    assert results[0] is None
    assert results[1].status == OK, results[1]
    assert sorted(os.listdir(out))[-1] == "wolf_alert.gif"


@pytest.mark.slow
@pytest.mark.parametrize("how", ["SIGTERM to the parent", "SIGINT to the group"])
def test_a_batch_stopped_after_a_worker_finished_an_output_replaces_none(tmp_path, how):
    """All or nothing with --jobs 2: two short motions and a long one; the long one is given out once a
    worker has finished a short one (its output staged, handed back), and the batch is stopped while
    it is drawn. No output is replaced, nothing staged stays, and the command ends within seconds."""
    short = ROOT / "assets/motions/wolf_idle.mot"
    a, b = tmp_path / "a.mot", tmp_path / "b.mot"
    shutil.copy(short, a)
    shutil.copy(short, b)
    c = long_motion(tmp_path / "c.mot")
    out = tmp_path / "out"
    out.mkdir()
    for name in ("a", "b", "c"):
        (out / f"{name}.gif").write_bytes(f"earlier {name}".encode())
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "preview", str(a), str(b), str(c), "--skeleton", str(WOLF), "-o",
                             str(out), "--jobs", "2", "--size", "32x32"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, start_new_session=True)
    try:
        wait_until(lambda: any(p.startswith(".c.gif.") and p.endswith(".part") for p in os.listdir(out)), proc,
                   "the long motion being written")
        if how == "SIGTERM to the parent":
            proc.send_signal(signal.SIGTERM)
        else:
            os.killpg(proc.pid, signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=HANG)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, (proc.returncode, stderr)
    assert stderr.splitlines() == ["mot-preview: interrupted"], stderr
    assert sorted(os.listdir(out)) == ["a.gif", "b.gif", "c.gif"], (sorted(os.listdir(out)), stderr)
    assert all((out / f"{n}.gif").read_bytes() == f"earlier {n}".encode() for n in "abc"), stdout
