"""``watch``: what counts as a change, waiting for a file still being written, failures held a moment
and reported once, the lines said, the inputs watched; one real process at the end."""

from __future__ import annotations

import os
import queue
import signal
import subprocess
import sys
import threading
import time
from types import SimpleNamespace

import imageio.v3 as iio
import pytest

from conftest import ROOT, assert_one_line_error, run_main
from preview.errors import MotFormatError
from preview.watch.loop import file_events, located, settle, signatures, still_for, watch_inputs

WOLF = ROOT / "assets/skeletons/wolf.json"
TROT = ROOT / "assets/motions/wolf_trot.mot"
IDLE = ROOT / "assets/motions/wolf_idle.mot"


class Clock:
    """A monotonic clock that only moves when slept on; ``on_sleep`` runs at each sleep (a writer)."""

    def __init__(self, on_sleep=None):
        self.now, self.slept, self.on_sleep = 0.0, [], on_sleep

    def sleep(self, seconds):
        self.slept.append(seconds)
        self.now += seconds
        if self.on_sleep:
            self.on_sleep(len(self.slept))

    def settle(self, files, quiet_s):
        return settle(files, quiet_s, sleep=self.sleep, monotonic=lambda: self.now)


# --------------------------------------------------------------------------- settling


def test_a_file_still_being_written_is_read_once_it_stops_changing(tmp_path):
    motion = tmp_path / "a.mot"
    motion.write_bytes(b"header")

    def writer(sleeps):                       # the exporter writes three more pieces, one per look
        if sleeps <= 3:
            with motion.open("ab") as fh:
                fh.write(b"-piece")

    clock = Clock(writer)
    found = clock.settle([str(motion)], 0.05)
    assert found[str(motion)][1] == len(b"header") + 3 * len(b"-piece")       # the whole file
    # Still for 0.05 s after the last piece: no earlier than the fourth look.
    assert len(clock.slept) >= 4 and clock.now >= 0.05 * 3


def test_a_file_changed_long_ago_is_read_at_once(tmp_path):
    motion = tmp_path / "a.mot"
    motion.write_bytes(b"old")
    clock = Clock()
    later = time.time_ns() + 10 * 10**9                          # ten seconds after it was written
    assert settle([str(motion)], 0.05, sleep=clock.sleep, monotonic=lambda: clock.now, wall_ns=lambda: later)
    assert clock.slept == []


def test_a_missing_file_or_a_change_time_ahead_of_the_clock_counts_as_just_changed(tmp_path):
    motion = tmp_path / "a.mot"
    motion.write_bytes(b"x")
    found = signatures([str(motion), str(tmp_path / "gone.mot")])
    assert found[str(tmp_path / "gone.mot")] is None
    assert still_for({"gone": None}, time.time_ns()) == 0.0
    assert still_for(found, found[str(motion)][3] - 10**9) == 0.0          # another machine's clock
    assert still_for(found, found[str(motion)][3] + 2 * 10**9) == pytest.approx(2.0)
    clock = Clock()                                  # nothing there: still only once seen so for 0.05 s
    assert clock.settle([str(tmp_path / "gone.mot")], 0.05) == {str(tmp_path / "gone.mot"): None}
    assert sum(clock.slept) == pytest.approx(0.05)


# --------------------------------------------------------------------------- the loop


def inputs_of(tmp_path, **files):
    paths = {}
    for name, data in files.items():
        path = tmp_path / name.replace("_", ".")
        path.write_bytes(data)
        paths[path.name] = str(path)
    return paths


def test_renders_first_then_on_each_change_naming_what_changed(tmp_path):
    inputs = inputs_of(tmp_path, a_mot=b"1", b_json=b"x")
    motion, skeleton = (tmp_path / "a.mot"), (tmp_path / "b.json")

    def events():
        yield set()                                       # a wake-up: watching has begun
        yield {str(tmp_path / "other.txt")}               # something else: nothing of ours changed
        motion.write_bytes(b"22")
        yield {str(motion)}
        skeleton.write_bytes(b"yy")
        motion.write_bytes(b"333")
        yield {str(motion), str(skeleton)}
        yield set()

    seen = []
    watch_inputs(inputs, lambda: motion.read_bytes(), seen.append, settle_s=0, events=events())
    assert [(r.changed, r.result) for r in seen] == [((), b"1"), (("a.mot",), b"22"),
                                                     (("a.mot", "b.json"), b"333")]
    assert all(r.ok and r.seconds >= 0 for r in seen)


def test_two_inputs_from_one_archive_both_change_with_it(tmp_path):
    archive = tmp_path / "creature.dat"
    archive.write_bytes(b"v1")
    inputs = {"creature.dat:0001.mot": str(archive), "creature.dat:0000.md": str(archive)}

    def events():
        yield set()
        archive.write_bytes(b"v22")
        yield {str(archive)}

    seen = []
    watch_inputs(inputs, lambda: None, seen.append, settle_s=0, events=events())
    assert [r.changed for r in seen] == [(), ("creature.dat:0001.mot", "creature.dat:0000.md")]


def broken(path):
    raise MotFormatError("record count runs past the end of the file", offset=4, file=str(path))


def test_a_broken_file_is_reported_once_and_the_watch_goes_on(tmp_path):
    inputs = inputs_of(tmp_path, a_mot=b"good")
    motion = tmp_path / "a.mot"

    def render():
        if motion.read_bytes() == b"cut":
            broken(motion)
        return motion.read_bytes()

    def events():
        yield set()
        motion.write_bytes(b"cut")
        yield {str(motion)}
        yield {str(motion)}                  # the same broken file again: no second report
        motion.write_bytes(b"fixed")
        yield {str(motion)}

    seen = []
    watch_inputs(inputs, render, seen.append, settle_s=0, hold_s=0, events=events())
    assert [r.ok for r in seen] == [True, False, True]
    assert isinstance(seen[1].error, MotFormatError) and seen[1].changed == ("a.mot",)
    assert seen[2].result == b"fixed"


def test_a_failure_on_a_file_the_writer_finishes_meanwhile_is_not_reported(tmp_path):
    inputs = inputs_of(tmp_path, a_mot=b"good")
    motion = tmp_path / "a.mot"
    tries = []

    def render():
        tries.append(motion.read_bytes())
        if len(tries) == 2:                      # read half-way: the writer pauses, then finishes
            motion.write_bytes(b"the whole new file")
            broken(motion)
        return motion.read_bytes()

    def events():
        yield set()
        motion.write_bytes(b"half")
        yield {str(motion)}

    seen = []
    watch_inputs(inputs, render, seen.append, settle_s=0, hold_s=0.2, events=events())
    assert tries == [b"good", b"half", b"the whole new file"]
    assert [(r.ok, r.result) for r in seen] == [(True, b"good"), (True, b"the whole new file")]


def test_a_failure_on_a_file_that_stays_broken_is_reported_after_the_hold(tmp_path, monkeypatch):
    import preview.watch.loop

    inputs = inputs_of(tmp_path, a_mot=b"cut")
    motion = tmp_path / "a.mot"
    waits = []

    def settle_recorded(files, quiet_s):
        waits.append(quiet_s)
        return settle(files, quiet_s)

    monkeypatch.setattr(preview.watch.loop, "settle", settle_recorded)
    seen = []
    watch_inputs(inputs, lambda: broken(motion), seen.append, settle_s=0, hold_s=0.2, events=iter([set()]))
    assert [r.ok for r in seen] == [False]
    assert waits == [0, 0.2]                 # settled, failed, then given the hold before the error counts


def test_anything_but_bad_input_ends_the_watch():
    with pytest.raises(ZeroDivisionError):                 # a bug: a traceback, not a line
        watch_inputs({}, lambda: 1 / 0, lambda r: None, settle_s=0, events=iter([set()]))


def test_file_events_name_the_watched_files_replaced_or_rewritten_and_nothing_else(tmp_path):
    motion, other = tmp_path / "a.mot", tmp_path / "out.gif"
    motion.write_bytes(b"1")
    events = file_events([str(motion)])
    assert next(events) == set()                             # watching: within WAKE_MS, nothing yet
    other.write_bytes(b"not watched")
    (tmp_path / "new.mot").write_bytes(b"2")
    os.replace(tmp_path / "new.mot", motion)                 # saved by a rename, as editors do
    changed = set()
    deadline = time.monotonic() + 30
    while not changed and time.monotonic() < deadline:
        changed = {path for _, path in next(events)}
    assert changed == {located(str(motion))}
    events.close()


# --------------------------------------------------------------------------- the command


def watch_main(tmp_path, monkeypatch, *args, changes=()):
    """``mot-preview watch ARGS`` in this process, its file events the callables ``changes`` (each
    changes the files, then is one event), then the watch ends."""
    import preview.watch.loop

    def events(files):
        yield set()
        for change in changes:
            change()
            yield {"changed"}

    monkeypatch.setattr(preview.watch.loop, "file_events", events)
    return run_main("watch", *args, cwd=tmp_path)


@pytest.mark.slow
def test_the_command_says_one_line_a_render_and_one_line_a_failure(tmp_path, monkeypatch):
    motion = tmp_path / "a.mot"
    motion.write_bytes(TROT.read_bytes())
    out = tmp_path / "out.gif"
    kept = {}

    def replace():
        motion.write_bytes(IDLE.read_bytes())

    def truncate():
        kept["gif"] = out.read_bytes()
        motion.write_bytes(TROT.read_bytes()[:50])

    proc = watch_main(tmp_path, monkeypatch, "a.mot", "--skeleton", WOLF, "-o", "out.gif", "--size", "32x32",
                      "--settle", "0", changes=[replace, truncate])
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 3, proc.stderr
    assert lines[0].startswith("mot-preview: started: wrote out.gif: 25 frames, 32×32") and " in " in lines[0]
    assert lines[1].startswith("mot-preview: a.mot changed: wrote out.gif: 91 frames")
    assert lines[2].startswith("mot-preview: a.mot: ") and lines[2].endswith("; out.gif is kept as it was")
    assert out.read_bytes() == kept["gif"]
    assert len(iio.imread(out, index=None)) == 91
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.mot", "out.gif"]


def test_quiet_says_only_what_failed_and_a_first_failure_says_there_is_no_output_yet(tmp_path, monkeypatch):
    motion = tmp_path / "a.mot"
    motion.write_bytes(TROT.read_bytes()[:50])
    proc = watch_main(tmp_path, monkeypatch, "a.mot", "--skeleton", WOLF, "-o", "out.gif", "--size", "16x16",
                      "--settle", "0", "-q", changes=[lambda: motion.write_bytes(TROT.read_bytes())])
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("mot-preview: a.mot: byte "), proc.stderr
    assert lines[0].endswith("; no output yet")
    assert len(iio.imread(tmp_path / "out.gif", index=None)) == 25          # the fixed file, rendered


def test_a_directory_removed_under_the_watch_is_said(tmp_path, monkeypatch):
    import shutil

    (tmp_path / "in").mkdir()
    (tmp_path / "in" / "a.mot").write_bytes(TROT.read_bytes())
    proc = watch_main(tmp_path, monkeypatch, "in/a.mot", "--skeleton", WOLF, "-o", "out.gif", "--size", "16x16",
                      "--settle", "0", changes=[lambda: shutil.rmtree(tmp_path / "in")])
    last = proc.stderr.splitlines()[-1]
    assert last.startswith("mot-preview: in/a.mot: cannot read: No such file or directory; out.gif is kept"), last
    assert last.endswith(f"{tmp_path / 'in'} was removed: start the watch again once it is back"), last


def test_a_render_s_warnings_are_said_once_while_they_stay_the_same(tmp_path, monkeypatch):
    from preview.mot.motion import Curve, Motion
    from preview.mot.write import write_mot

    def stray(keys):              # a curve for bone 99, which the wolf lacks: a warning each render
        return write_mot(Motion(keys, True, [Curve.make(99, "full", "rotation.y", list(range(keys)), [0] * keys)]))

    motion = tmp_path / "a.mot"
    motion.write_bytes(stray(3))
    changes = [lambda: motion.write_bytes(stray(4)), lambda: motion.write_bytes(stray(5))]
    proc = watch_main(tmp_path, monkeypatch, "a.mot", "--skeleton", WOLF, "-o", "out.gif", "--size", "16x16",
                      "--settle", "0", changes=changes)
    assert proc.returncode == 0, proc.stderr
    warnings = [line for line in proc.stderr.splitlines() if "warning:" in line]
    assert len(warnings) == 1 and "99" in warnings[0], proc.stderr
    assert len([line for line in proc.stderr.splitlines() if "wrote out.gif" in line]) == 3


def test_a_large_output_finds_its_encoding_process_started_and_none_is_left(tmp_path, monkeypatch):
    from preview.output import process as encoder

    monkeypatch.setattr(encoder, "MIN_PIXELS", 1)             # every output worth a second process
    made = []

    class Counted(encoder.EncodingProcess):
        def __init__(self):
            super().__init__()
            made.append(self)

    monkeypatch.setattr(encoder, "EncodingProcess", Counted)
    motion = tmp_path / "a.mot"
    motion.write_bytes(TROT.read_bytes())
    used = []

    def replace():
        used.append(sum(p._process is None for p in made))     # the processes done with so far
        motion.write_bytes(IDLE.read_bytes())

    proc = watch_main(tmp_path, monkeypatch, "a.mot", "--skeleton", WOLF, "-o", "out.gif", "--size", "32x32",
                      "--settle", "0", changes=[replace])
    assert proc.returncode == 0, proc.stderr
    assert len(made) == 3            # the first render's, the one ready for the second, the spare after it
    assert used == [1]               # when the motion changed, the second was started and waiting
    assert all(p._process is None for p in made)                # each committed or stopped: none left
    assert len(iio.imread(tmp_path / "out.gif", index=None)) == 91
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.mot", "out.gif"]


@pytest.mark.parametrize("args, needle", [
    (["creature.dat", "-o", "out.gif"], "watch shows one motion"),
    (["a.mot", "--skeleton", WOLF, "-o", "missing/out.gif"], "does not exist"),
    (["a.mot", "--skeleton", WOLF, "-o", "a.mot", "--format", "gif"], "is one of the input files"),
    (["a.mot", "--skeleton", "nowhere/bones.json", "-o", "out.gif"], "cannot watch it"),
    (["a.mot", "--skeleton", WOLF, "-o", "frames/", "--serve", "0"], "--serve shows one file"),
    (["a.mot", "--skeleton", WOLF, "-o", "out.gif", "--settle", "-1"], "--settle -1"),
    (["a.mot", "-o", "out.gif"], "--skeleton"),
])
def test_what_cannot_be_watched_is_refused_up_front_in_one_line(tmp_path, monkeypatch, args, needle):
    (tmp_path / "a.mot").write_bytes(TROT.read_bytes())
    (tmp_path / "creature.dat").write_bytes(b"")
    proc = watch_main(tmp_path, monkeypatch, *args)
    assert_one_line_error(proc, needle)
    assert not (tmp_path / "out.gif").exists()


def test_the_inputs_watched_are_the_files_a_render_reads(tmp_path):
    from preview.cli.commands.watch import watched_inputs

    args = SimpleNamespace(motion="game/creature.dat:0001.mot", skeleton=None, model="game/creature.dat:0000.md",
                           index_map="map.json")
    assert watched_inputs(args) == {"game/creature.dat:0001.mot": "game/creature.dat",
                                    "game/creature.dat:0000.md": "game/creature.dat", "map.json": "map.json"}
    args = SimpleNamespace(motion="clip.bvh", skeleton="clip.bvh", model=None, index_map=None)
    assert watched_inputs(args) == {"clip.bvh": "clip.bvh"}


def test_sighup_stops_it_as_ctrl_c_does_unless_the_process_ignores_it():
    from preview import interrupt

    old = {s: signal.getsignal(s) for s in (*interrupt.SIGNALS, signal.SIGHUP)}
    try:
        interrupt.arm()
        interrupt.deliver()
        signal.signal(signal.SIGHUP, signal.SIG_IGN)                       # started under nohup
        assert interrupt.catch(signal.SIGHUP) == signal.SIG_IGN
        assert signal.getsignal(signal.SIGHUP) == signal.SIG_IGN
        signal.signal(signal.SIGHUP, signal.SIG_DFL)
        assert interrupt.catch(signal.SIGHUP) == signal.SIG_DFL
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGHUP)
            time.sleep(1.0)
    finally:
        interrupt.arm()
        for s, handler in old.items():
            signal.signal(s, handler)


# --------------------------------------------------------------------------- a real process


class Stderr:
    """The lines a process writes on stderr, read in a thread, waited for one at a time."""

    def __init__(self, proc):
        self.lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=lambda: [self.lines.put(line.rstrip("\n")) for line in proc.stderr],
                         daemon=True).start()

    def next(self, timeout=120.0) -> str:
        return self.lines.get(timeout=timeout)

    def rest(self) -> list[str]:
        found = []
        while not self.lines.empty():
            found.append(self.lines.get())
        return found


@pytest.mark.slow
def test_a_real_watch_renders_again_keeps_the_last_good_output_and_leaves_nothing_on_ctrl_c(tmp_path):
    motion, out = tmp_path / "a.mot", tmp_path / "out.gif"
    motion.write_bytes(TROT.read_bytes())
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "preview", "watch", "a.mot", "--skeleton", str(WOLF),
                             "-o", "out.gif", "--size", "48x48"], cwd=tmp_path, env=env, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    stderr = Stderr(proc)
    try:
        assert stderr.next().startswith("mot-preview: started: wrote out.gif: 25 frames")
        first = out.read_bytes()
        (tmp_path / "new.mot").write_bytes(IDLE.read_bytes())
        os.replace(tmp_path / "new.mot", motion)                   # another motion, saved by a rename
        assert stderr.next().startswith("mot-preview: a.mot changed: wrote out.gif: 91 frames")
        second = out.read_bytes()
        assert second != first and len(iio.imread(out, index=None)) == 91
        motion.write_bytes(TROT.read_bytes()[:50])                 # cut short
        line = stderr.next()
        assert line.startswith("mot-preview: a.mot: ") and line.endswith("out.gif is kept as it was"), line
        time.sleep(1.0)                                            # nothing more to say about it
        assert stderr.rest() == []
        assert out.read_bytes() == second
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 130
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert stderr.next(timeout=10) == "mot-preview: interrupted"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.mot", "out.gif"]
    with pytest.raises(ProcessLookupError):               # no process of its session left
        os.killpg(proc.pid, 0)
