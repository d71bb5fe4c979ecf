"""Signals at any moment: during start-up (heavy imports, GL set-up) an interrupt still wins."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import ROOT
from preview.mot.motion import Curve, Motion
from preview.mot.write import write_mot

WOLF = ROOT / "assets/skeletons/wolf.json"


def caught_signals(pid: int) -> int:
    """The mask of signals process ``pid`` has a handler for (Linux: SigCgt in /proc/PID/status)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigCgt:"):
            return int(line.split()[1], 16)
    return 0


def armed(pid: int, directory: Path) -> bool:
    """The child has its SIGTERM handler: before that, the interpreter is still starting and SIGTERM
    ends it as it would any program (nothing of ours has run, nothing is written)."""
    return bool(caught_signals(pid) & (1 << (signal.SIGTERM - 1)))


def mapped(library: str):
    """The moment the main thread is inside the import that loads ``library`` (a part of a shared
    object's path in /proc/PID/maps): the import has begun and its modules are still running."""
    def seen(pid: int, directory: Path) -> bool:
        return library in Path(f"/proc/{pid}/maps").read_text()
    return seen


def writing(pid: int, directory: Path) -> bool:
    """Frames are being written: the output's temporary file is there beside it."""
    return any(p.name.endswith(".part") for p in directory.iterdir())


#: Where in a render's start-up a signal is sent: ``(what, reached, delay)``, the signal going
#: ``delay`` seconds after ``reached(pid, directory)`` first holds. The first few tenths of a second
#: after arming change fastest (numpy, then the command's own modules import): sampled in time.
#: Later phases are waited for as the child gets there (a fast machine is past one sooner, a busy
#: one later): trimesh imports its optional modules inside ``except BaseException`` (scipy.optimize
#: is one), PyOpenGL loads its platform's library, then frames are written. A process costs what
#: its start-up has run by then, so the late phases get one run each.
MOMENTS = [*((f"{delay} s after arming", armed, delay) for delay in (0.0, 0.01, 0.03, 0.06, 0.1, 0.15, 0.2, 0.3)),
           ("importing trimesh", mapped("scipy/optimize/"), 0.0),
           ("loading the GL library", mapped("libOSMesa"), 0.0),
           ("writing frames", writing, 0.0)]


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads the handler mask from /proc (Linux)")
def test_sigterm_across_the_start_up_window_always_exits_130_and_keeps_the_earlier_output(tmp_path):
    motion = tmp_path / "long.mot"   # long enough that no run can finish inside the window
    motion.write_bytes(write_mot(Motion(3000, True, [Curve.make(-1, "full", "rotation.y", [0, 2999], [0.0, 60.0])])))
    out = tmp_path / "out.gif"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    started = time.monotonic()
    for i, (what, reached, delay) in enumerate(MOMENTS):
        sig = signal.SIGINT if i % 4 == 3 else signal.SIGTERM
        out.write_bytes(b"earlier output")
        proc = subprocess.Popen([sys.executable, "-m", "preview", str(motion), "--skeleton", str(WOLF), "-o",
                                 str(out), "--size", "32x32", "-q"], stderr=subprocess.PIPE, text=True, env=env)
        try:
            deadline = time.monotonic() + 60
            while not reached(proc.pid, tmp_path):
                assert proc.poll() is None, f"the child exited {proc.returncode} before {what}: {proc.stderr.read()}"
                assert time.monotonic() < deadline, f"the child never got to {what}"
                time.sleep(0.005)
            time.sleep(delay)
            proc.send_signal(sig)
            stderr = proc.communicate(timeout=60)[1]
        finally:
            if proc.poll() is None:
                proc.kill()
        run = f"{sig.name} {what}"
        assert proc.returncode == 130, (run, proc.returncode, stderr)
        assert stderr.splitlines() == ["mot-preview: interrupted"], (run, stderr)
        assert out.read_bytes() == b"earlier output", run
        assert sorted(p.name for p in tmp_path.iterdir()) == ["long.mot", "out.gif"], run
    assert time.monotonic() - started < 240


def test_a_signal_inside_an_import_is_held_until_the_import_is_over(tmp_path, monkeypatch):
    """In-process: a module that swallows BaseException while importing (as trimesh does) cannot eat it."""
    from preview import interrupt

    (tmp_path / "swallows.py").write_text(
        "import os, signal, time\n"
        "try:\n"
        "    os.kill(os.getpid(), signal.SIGTERM)\n"
        "    time.sleep(0.2)\n"
        "except BaseException:\n"
        "    SWALLOWED = True\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    old = {s: signal.getsignal(s) for s in interrupt.SIGNALS}
    try:
        interrupt.arm()
        interrupt.deliver()
        with pytest.raises(KeyboardInterrupt):
            import swallows  # noqa: F401
            time.sleep(1.0)   # the held signal arrives here, just after the import
        assert not getattr(sys.modules.get("swallows"), "SWALLOWED", False)
    finally:
        sys.modules.pop("swallows", None)
        interrupt.finish()
        for s, handler in old.items():
            signal.signal(s, handler)


def test_a_signal_before_the_command_starts_is_raised_when_it_does():
    from preview import interrupt

    old = {s: signal.getsignal(s) for s in interrupt.SIGNALS}
    try:
        interrupt.arm()
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.05)
        with pytest.raises(KeyboardInterrupt):
            interrupt.deliver()
    finally:
        interrupt.finish()
        for s, handler in old.items():
            signal.signal(s, handler)


def test_the_command_arms_before_any_other_module_of_ours_and_a_library_import_does_not():
    """``python -m preview``: the handler is the first thing the package does (preview/__init__.py's
    first import), so the window before it is the interpreter's own start-up; ``import preview`` in
    someone else's program leaves their signal handlers alone."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "preview", "--version"], capture_output=True,
                          text=True, env=env, timeout=60)
    ours = [line.rsplit("|", 1)[1].strip() for line in proc.stderr.splitlines()
            if line.rsplit("|", 1)[-1].strip().startswith("preview")]
    assert ours[:2] == ["preview.interrupt", "preview.errors"], ours[:5]
    script = "import signal, preview; print(*(signal.getsignal(s) == signal.SIG_DFL for s in (1, 15)))"
    library = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=60)
    assert library.stdout.split() == ["True", "True"], library


def test_a_signal_while_the_handler_itself_loads_is_held_for_it():
    """The signals are blocked from the package's first line until its handler is in: one sent while
    preview.interrupt is being imported is exit 130, not the default death."""
    script = ("import os, signal, sys\n"
              "sys.argv[0] = 'mot-preview'\n"
              "class Hook:\n"
              "    def find_spec(self, name, path=None, target=None):\n"
              "        if name == 'preview.interrupt':\n"
              "            os.kill(os.getpid(), signal.SIGTERM)\n"
              "sys.meta_path.insert(0, Hook())\n"
              "import preview\n"
              "from preview.cli.main import main\n"
              "sys.exit(main(['info', '--help']))\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=60)
    assert proc.returncode == 130 and proc.stderr.splitlines() == ["mot-preview: interrupted"], proc
