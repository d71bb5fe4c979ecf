"""A commit is all or nothing, and the exit status says which: a signal during a commit is held until
the output is in place; once it is, the command ends as a success and says a signal came after."""

from __future__ import annotations

import os
import signal

import pytest

from conftest import ROOT, run_main

WOLF = ROOT / "assets/skeletons/wolf.json"
IDLE = ROOT / "assets/motions/wolf_idle.mot"


def signal_after(monkeypatch, module, name, sig=signal.SIGTERM, nth=1):
    """Replace ``module.name`` by the real function followed by ``sig`` to this process (the Python
    handler then runs at the next instruction, inside the commit); returns how many calls were made."""
    real, calls = getattr(module, name), {"n": 0}

    def call(*args, **kwargs):
        result = real(*args, **kwargs)
        calls["n"] += 1
        if calls["n"] == nth:
            os.kill(os.getpid(), sig)
        return result

    monkeypatch.setattr(module, name, call)
    return calls


def strays(directory) -> list[str]:
    return sorted(n for n in os.listdir(directory) if n.startswith("."))


def assert_committed(proc, output):
    """Exit 0, the summary, and one line saying a signal came once the output was written."""
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    assert any(line.startswith(f"mot-preview: wrote {output}") for line in lines), lines
    after = [line for line in lines if "after" in line and "SIGTERM" in line]
    assert len(after) == 1 and str(output) in after[0], lines


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_right_after_a_gifs_rename_is_reported_and_the_run_succeeds(tmp_path, monkeypatch, sig):
    from preview.files import atomic as swap

    out = tmp_path / "out.gif"
    out.write_bytes(b"earlier")
    signal_after(monkeypatch, swap.os, "replace", sig)
    proc = run_main(IDLE, "--skeleton", WOLF, "-o", out, "--size", "24x24", "--end", "1")
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes()[:3] == b"GIF"
    assert f"{sig.name} came after {out} was written" in proc.stderr
    assert strays(tmp_path) == []


def test_a_png_directory_is_committed_as_one_swap(tmp_path, monkeypatch):
    from preview.files import atomic as swap

    out = tmp_path / "frames"
    assert run_main(IDLE, "--skeleton", WOLF, "-o", f"{out}/", "--size", "16x16", "--end", "2").returncode == 0
    (out / "notes.txt").write_text("mine")
    before = {n: (out / n).read_bytes() for n in os.listdir(out)}
    replaced = []
    monkeypatch.setattr(swap.os, "replace", lambda a, b, real=os.replace: (replaced.append(b), real(a, b)))
    proc = run_main(IDLE, "--skeleton", WOLF, "-o", out, "--size", "16x16", "--start", "5", "--end", "6")
    assert proc.returncode == 0, proc.stderr
    assert replaced == []                                # no frame renamed on its own
    assert sorted(os.listdir(out)) == ["frame_0000.png", "frame_0001.png", "notes.txt"]
    assert (out / "notes.txt").read_bytes() == before["notes.txt"]
    assert (out / "frame_0000.png").read_bytes() != before["frame_0000.png"]
    assert strays(tmp_path) == []


def test_a_signal_during_a_png_directorys_swap_is_held_until_it_is_done(tmp_path, monkeypatch):
    from preview.files import atomic as swap

    out = tmp_path / "frames"
    assert run_main(IDLE, "--skeleton", WOLF, "-o", f"{out}/", "--size", "16x16", "--end", "2").returncode == 0
    signal_after(monkeypatch, swap, "exchange")
    proc = run_main(IDLE, "--skeleton", WOLF, "-o", out, "--size", "16x16", "--start", "5", "--end", "8")
    assert_committed(proc, out)
    assert sorted(os.listdir(out)) == [f"frame_{i:04d}.png" for i in range(4)]
    assert strays(tmp_path) == []


def test_a_signal_while_the_old_golden_set_is_removed_finishes_the_clean_up(tmp_path, monkeypatch):
    from preview.files import atomic as swap

    golden = tmp_path / "golden"
    update = ("check", IDLE, "--skeleton", WOLF, "--golden", golden, "--update", "--size", "16x16")
    assert run_main(*update, "--frames", "0,1,2").returncode == 0
    signal_after(monkeypatch, swap.shutil, "rmtree")
    proc = run_main(*update, "--frames", "3")
    assert proc.returncode == 0, proc.stderr
    assert "SIGTERM came after" in proc.stderr and str(golden) in proc.stderr
    assert sorted(os.listdir(golden)) == ["frame_0000.png", "golden.json"]
    assert strays(tmp_path) == []


def test_a_golden_set_through_a_symlink_is_updated_where_it_lives(tmp_path):
    real = tmp_path / "sets" / "wolf"
    real.parent.mkdir()
    link = tmp_path / "golden"
    def update(golden, frames):
        return run_main("check", IDLE, "--skeleton", WOLF, "--golden", golden, "--update", "--size", "16x16",
                        "--frames", frames)

    assert update(real, "0,1").returncode == 0
    link.symlink_to(real, target_is_directory=True)
    proc = update(link, "4")
    assert proc.returncode == 0, proc.stderr
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert sorted(os.listdir(real)) == ["frame_0000.png", "golden.json"]
    assert strays(tmp_path) == [] and strays(real.parent) == []
    assert run_main("check", IDLE, "--skeleton", WOLF, "--golden", link).returncode == 0


def test_a_signal_while_the_encoding_process_commits_is_held_until_it_is_done(tmp_path, monkeypatch):
    from preview.output import process as encoder

    monkeypatch.setattr(encoder, "MIN_PIXELS", 1)
    real = encoder.EncodingProcess._receive

    def receive(self):
        reply = real(self)
        if reply[0] == "done":         # the child has renamed the output: the parent is still in commit()
            os.kill(os.getpid(), signal.SIGTERM)
        return reply

    monkeypatch.setattr(encoder.EncodingProcess, "_receive", receive)
    out = tmp_path / "out.gif"
    out.write_bytes(b"earlier")
    proc = run_main(IDLE, "--skeleton", WOLF, "-o", out, "--size", "24x24", "--end", "1")
    assert_committed(proc, out)
    assert out.read_bytes()[:3] == b"GIF" and strays(tmp_path) == []


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_a_signal_before_the_commit_still_interrupts_and_keeps_the_earlier_output(tmp_path, monkeypatch, sig):
    """SIGHUP (a terminal closed) is handled as SIGTERM is."""
    from preview.output import registry as write

    out = tmp_path / "out.gif"
    out.write_bytes(b"earlier")
    signal_after(monkeypatch, write.GifWriter, "_quantize", sig, nth=2)
    proc = run_main(IDLE, "--skeleton", WOLF, "-o", out, "--size", "24x24", "--end", "2")
    assert proc.returncode == 130 and proc.stderr.splitlines() == ["mot-preview: interrupted"]
    assert out.read_bytes() == b"earlier" and strays(tmp_path) == []


def test_a_signal_once_every_worker_has_handed_back_its_result_still_stops_the_batch(tmp_path, monkeypatch):
    """--jobs: the parent is signalled after the last job's output was staged but before it read the
    result: the batch has put nothing in place yet, so it stops (exit 130), the earlier output stays
    and what the workers staged goes."""
    import multiprocessing.connection
    import time

    from preview.batch import workers

    real_wait = multiprocessing.connection.wait

    def wait(conns, timeout=None):
        if not all(hasattr(c, "poll") for c in conns):          # a process's sentinel (join)
            return real_wait(conns, timeout)
        deadline = time.monotonic() + 60
        while len(real_wait(conns, 0)) < len(conns) and time.monotonic() < deadline:
            time.sleep(0.01)                     # until every busy worker has written its result
        os.kill(os.getpid(), signal.SIGTERM)
        return real_wait(conns, timeout)

    monkeypatch.setattr(workers.multiprocessing.connection, "wait", wait)
    alert = ROOT / "assets/motions/wolf_alert.mot"
    out = tmp_path / "out"
    out.mkdir()
    (out / "wolf_idle.gif").write_bytes(b"earlier")
    proc = run_main(IDLE, alert, "--skeleton", WOLF, "-o", out, "--jobs", "2", "--size", "16x16", "--end", "1")
    assert proc.returncode == 130 and proc.stderr.splitlines() == ["mot-preview: interrupted"], proc.stderr
    assert sorted(os.listdir(out)) == ["wolf_idle.gif"] and (out / "wolf_idle.gif").read_bytes() == b"earlier"


MOTIONS = [IDLE, ROOT / "assets/motions/wolf_alert.mot", ROOT / "assets/motions/wolf_trot.mot"]
#: A batch of each kind: the command, with ``{}`` where each run's own options go.
BATCHES = {
    "gif": (*MOTIONS, "--skeleton", WOLF, "-o", "{out}", "--size", "16x16"),
    "apng": (*MOTIONS, "--skeleton", WOLF, "-o", "{out}", "--size", "16x16", "--format", "apng"),
    "png-dir": (*MOTIONS, "--skeleton", WOLF, "-o", "{out}", "--size", "16x16", "--format", "png-dir"),
    "png-pattern": (*MOTIONS, "--skeleton", WOLF, "-o", "{out}", "--size", "16x16", "--format", "png-pattern"),
    "check --update": ("check", *MOTIONS, "--skeleton", WOLF, "--golden", "{out}", "--update", "--size", "16x16"),
}


def batch(kind: str, out, *more, later: bool = False):
    """Run the batch of ``kind`` into ``out``: frames 0–3, or ``later`` 0–1 (a PNG sequence then has
    frames of the earlier, longer run to remove)."""
    args = [out if a == "{out}" else a for a in BATCHES[kind]]
    if kind == "check --update":
        frames = ("--frames", "0,1" if later else "0,1,2,3")
    else:
        frames = ("--end", "1" if later else "3")
    return run_main(*args, *frames, *more)


def tree(directory) -> dict[str, bytes | None]:
    """Every file under ``directory`` and its bytes (None: a directory), by relative path."""
    found = {}
    for root, dirs, files in os.walk(directory):
        for name in dirs:
            found[os.path.relpath(os.path.join(root, name), directory)] = None
        for name in files:
            path = os.path.join(root, name)
            with open(path, "rb") as fh:
                found[os.path.relpath(path, directory)] = fh.read()
    return found


def hidden(directory) -> list[str]:
    """Hidden names anywhere under ``directory``: temporary files and directories (``.part``, ``.old``)."""
    return sorted(p for p in tree(directory) if any(part.startswith(".") for part in p.split(os.sep)))


@pytest.mark.parametrize("kind", list(BATCHES))
def test_a_batch_stopped_once_its_first_output_is_finished_replaces_none(tmp_path, monkeypatch, kind):
    """All or nothing: the first job's output is finished when the signal comes, the second job is
    stopped, and the first one's output is not put in place either (nor a longer run's frames removed)."""
    from preview.checks import golden
    from preview.output import writer

    out = tmp_path / "out"
    assert batch(kind, out).returncode == 0
    before = tree(out)
    if kind == "check --update":
        signal_after(monkeypatch, golden, "save_golden")
    else:
        signal_after(monkeypatch, writer.Writer, "commit")
    proc = batch(kind, out, later=True)
    assert proc.returncode == 130, proc.stderr
    lines = proc.stderr.splitlines()          # a PNG sequence's warning says what would have gone
    assert lines[-1] == "mot-preview: interrupted" and not any("removed" in line for line in lines), lines
    assert tree(out) == before
    assert strays(tmp_path) == []


@pytest.mark.parametrize("kind, where", [("gif", "os.replace"), ("png-dir", "exchange"),
                                         ("check --update", "exchange")])
def test_a_signal_while_a_batch_puts_its_outputs_in_place_is_held_until_all_are(tmp_path, monkeypatch, kind, where):
    from preview.files import atomic as swap

    out = tmp_path / "out"
    assert batch(kind, out).returncode == 0
    before = tree(out)
    signal_after(monkeypatch, swap.os if where == "os.replace" else swap, where.split(".")[-1])
    proc = batch(kind, out, later=True)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    assert lines[-2:] == ["mot-preview: 3 motions: 3 ok, 0 failed, 0 errors",
                          f"mot-preview: SIGTERM came after {out} was written; it is complete"], lines
    after = tree(out)
    changed = {p.split(os.sep)[0] for p in set(before) | set(after) if before.get(p) != after.get(p)}
    assert len(changed) == 3, changed                # every motion's output is the new one
    assert hidden(out) == [] and strays(tmp_path) == []


def test_a_batch_whose_outputs_the_encoding_process_writes_replaces_none_when_stopped(tmp_path, monkeypatch):
    """The encoding process stages a batch's output too: handed to the batch, not renamed by the child."""
    from preview.output import process as encoder

    monkeypatch.setattr(encoder, "MIN_PIXELS", 1)
    out = tmp_path / "out"
    assert batch("gif", out).returncode == 0
    before = tree(out)
    real = encoder.EncodingProcess._receive

    def receive(self):
        reply = real(self)
        if reply[0] == "done":         # the first output is finished, in the child
            os.kill(os.getpid(), signal.SIGTERM)
        return reply

    monkeypatch.setattr(encoder.EncodingProcess, "_receive", receive)
    proc = batch("gif", out, later=True)
    assert proc.returncode == 130 and proc.stderr.splitlines() == ["mot-preview: interrupted"], proc.stderr
    assert tree(out) == before and strays(tmp_path) == []
    monkeypatch.setattr(encoder.EncodingProcess, "_receive", real)
    proc = batch("gif", out, later=True)
    assert proc.returncode == 0, proc.stderr
    assert all(tree(out)[name] != before[name] for name in before) and strays(tmp_path) == []


def test_a_batch_of_workers_stopped_once_the_first_has_handed_back_its_output_replaces_none(tmp_path, monkeypatch):
    """--jobs 2: the parent is signalled as soon as the first result is in the pipe: the workers stop,
    and the output the first one finished is dropped with the rest."""
    import multiprocessing.connection
    import time

    from preview.batch import workers

    real_wait, sent = multiprocessing.connection.wait, []

    def wait(conns, timeout=None):
        if sent or not all(hasattr(c, "poll") for c in conns):          # a process's sentinel (join)
            return real_wait(conns, timeout)
        deadline = time.monotonic() + 60
        while not real_wait(conns, 0) and time.monotonic() < deadline:
            time.sleep(0.01)                     # until a worker has written its result
        sent.append(os.kill(os.getpid(), signal.SIGTERM))
        return real_wait(conns, timeout)

    out = tmp_path / "out"
    assert batch("gif", out).returncode == 0
    before = tree(out)
    monkeypatch.setattr(workers.multiprocessing.connection, "wait", wait)
    proc = batch("gif", out, "--jobs", "2", later=True)
    assert proc.returncode == 130 and proc.stderr.splitlines() == ["mot-preview: interrupted"], proc.stderr
    assert tree(out) == before and strays(tmp_path) == []
