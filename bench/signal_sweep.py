"""Signals at every moment of a run: SIGINT, SIGTERM and SIGHUP every 25 ms over a command's whole run,
for each output kind, batches (with and without --jobs 2) and check --update.

    nice -n 10 python bench/signal_sweep.py [--step 0.025] [--only NAME ...] [--to parent|group|both]
                                            [--start S] [--until S]

For each scenario the earlier outputs are made first (the same command over fewer frames), then one
run without a signal gives the new outputs and how long a run takes. Then the command runs again and
again from the earlier outputs, the signal going 0, 25, 50 … ms after the start (SIGINT, SIGTERM,
SIGHUP in turn; to the command, or to its whole process group as a terminal's Ctrl-C does), until a
run has ended before its signal. Every run must end in one of these ways:

* exit 130, the last line ``mot-preview: interrupted``, and every output byte for byte the earlier one;
* exit 0, and every output byte for byte the new one (a signal that came during the commit: one line
  saying so);
* killed by the signal, every output the earlier one: it came while the interpreter was starting,
  before anything of ours ran;

with no traceback, nothing hidden left beside the outputs (``.part``, ``.old``) and within
:data:`HANG` seconds (past that the run is a hang: each thread's kernel wait and, through
``-X faulthandler``, every process's Python stacks are printed, its group is killed and the sweep
goes on). A machine's load moves the moments; ``--start`` and ``--until`` sweep a part again. It
prints one line per scenario (runs, how many ended each way, the longest) and every run that broke
a rule; the exit status is 1 if any did. A check, not a benchmark: it asserts nothing about time
but the hang.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MOTIONS = ROOT / "assets/motions"
WOLF = ROOT / "assets/skeletons/wolf.json"
GAME = ROOT / "assets/game/creature.dat"
#: Seconds after which a run is a hang.
HANG = 60.0
SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

_THREE = [MOTIONS / "wolf_idle.mot", MOTIONS / "wolf_alert.mot", MOTIONS / "wolf_trot.mot"]
_PICTURE = ["--skeleton", WOLF, "--size", "32x32"]
#: name → (the command, with "{out}" for the output directory's place; its frames, earlier and new).
SCENARIOS = {
    "gif": ([_THREE[0], *_PICTURE, "-o", "{out}/idle.gif"], ["--end", "4"], []),
    "apng": ([_THREE[0], *_PICTURE, "-o", "{out}/idle.apng"], ["--end", "4"], []),
    "webp": ([_THREE[0], *_PICTURE, "-o", "{out}/idle.webp"], ["--end", "4"], []),
    "mp4": ([_THREE[0], *_PICTURE, "-o", "{out}/idle.mp4"], ["--end", "4"], []),
    "png dir": ([_THREE[0], *_PICTURE, "-o", "{out}/frames/"], [], ["--end", "4"]),
    "sheet": ([_THREE[0], *_PICTURE, "-o", "{out}/sheet.png", "--sheet", "4"], ["--end", "4"], []),
    "model": ([f"{GAME}:MOT_1", "--model", GAME, "--size", "32x32", "-o", "{out}/walk.gif"], ["--end", "4"], []),
    "batch": ([*_THREE, *_PICTURE, "-o", "{out}"], ["--end", "4"], []),
    "batch --jobs 2": ([*_THREE, *_PICTURE, "-o", "{out}", "--jobs", "2"], ["--end", "4"], []),
    "batch png dir --jobs 2": ([*_THREE, *_PICTURE, "-o", "{out}", "--format", "png-dir", "--jobs", "2"], [],
                               ["--end", "4"]),
    "check --update": (["check", _THREE[0], *_PICTURE, "--golden", "{out}/golden", "--update"],
                       ["--frames", "0,1,2"], ["--frames", "3,4"]),
    "batch check --update --jobs 2": (["check", *_THREE, *_PICTURE, "--golden", "{out}", "--update", "--jobs", "2"],
                                      ["--frames", "0,1,2"], ["--frames", "3,4"]),
}


def tree(directory: Path) -> dict[str, bytes | None]:
    """Every entry under ``directory``: a file's bytes, None for a directory, by relative path."""
    found = {}
    for root, dirs, files in os.walk(directory):
        for name in dirs:
            found[os.path.relpath(os.path.join(root, name), directory)] = None
        for name in files:
            found[os.path.relpath(os.path.join(root, name), directory)] = Path(root, name).read_bytes()
    return found


def hidden(entries) -> list[str]:
    return sorted(p for p in entries if any(part.startswith(".") for part in p.split(os.sep)))


def command(name: str, place: Path, frames: list[str]) -> list[str]:
    args, _, _ = SCENARIOS[name]
    # -X faulthandler (passed on to the workers and their server): SIGABRT prints every thread's stack.
    return [sys.executable, "-X", "faulthandler", "-m", "preview",
            *(str(a).replace("{out}", str(place)) for a in args), *frames]


def stacks(session: int) -> str:
    """What every process of a hung run is doing: each thread's kernel wait, then (SIGABRT to each,
    which -X faulthandler turns into its Python stacks on the run's stderr, read by the caller)."""
    lines = []
    pids = [int(p) for p in os.listdir("/proc") if p.isdigit()]
    for pid in pids:
        try:
            if os.getsid(pid) != session:
                continue
            command_line = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()[:120]
            waits = [f"{Path(t, 'comm').read_text().strip()}:{Path(t, 'wchan').read_text()}"
                     for t in Path(f"/proc/{pid}/task").iterdir()]
        except (OSError, ProcessLookupError):
            continue
        lines.append(f"{pid} {command_line}: {' '.join(waits)}")
    for pid in pids:
        try:
            if os.getsid(pid) == session:
                os.kill(pid, signal.SIGABRT)
        except (OSError, ProcessLookupError):
            pass
    return "\n".join(lines)


def run(argv: list[str], delay: float | None, sig: int, group: bool):
    """One run; the signal ``delay`` seconds after the start (None: none). Returns (exit status or None
    for a hang, stderr, seconds, whether the signal was sent)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    start = time.monotonic()
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env,
                            start_new_session=True)
    sent = False
    try:
        if delay is not None:
            try:
                proc.wait(delay)
            except subprocess.TimeoutExpired:
                if group:
                    os.killpg(proc.pid, sig)
                else:
                    proc.send_signal(sig)
                sent = True
        try:
            stderr = proc.communicate(timeout=HANG)[1]
        except subprocess.TimeoutExpired:
            waits = stacks(proc.pid)
            time.sleep(1.0)
            os.killpg(proc.pid, signal.SIGKILL)
            return None, waits + "\n" + proc.communicate()[1], time.monotonic() - start, sent
        return proc.returncode, stderr, time.monotonic() - start, sent
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        try:
            os.killpg(proc.pid, signal.SIGKILL)       # workers, should any be left (each is a finding)
        except ProcessLookupError:
            pass


def restore(saved: Path, out: Path) -> None:
    shutil.rmtree(out, ignore_errors=True)
    shutil.copytree(saved, out, symlinks=True)


def sweep(name: str, step: float, to: str, work: Path, start: float = 0.0, until: float | None = None) -> list[str]:
    """Every run of scenario ``name``, the signals from ``start`` seconds on (to ``until``); returns
    the rules broken, one line each."""
    _, earlier, new = SCENARIOS[name]
    out, saved = work / "out", work / "saved"
    out.mkdir()
    code, stderr, _, _ = run(command(name, out, earlier), None, 0, False)
    assert code == 0, (name, stderr)
    old_tree = tree(out)
    shutil.copytree(out, saved, symlinks=True)
    code, stderr, seconds, _ = run(command(name, out, new), None, 0, False)
    assert code == 0, (name, stderr)
    new_tree = tree(out)
    restore(saved, out)
    code, stderr, _, _ = run(command(name, out, new), None, 0, False)
    same = tree(out) == new_tree               # the new outputs come out byte for byte the same each time
    broken, counts, longest, runs = [], {"130": 0, "0": 0, "0, said after": 0, "killed": 0}, seconds, 0
    i = round(start / step)
    while until is None or i * step <= until:
        delay, sig = i * step, SIGNALS[i % len(SIGNALS)]
        group = to == "group" or (to == "both" and i % 2 == 1)
        restore(saved, out)
        code, stderr, seconds, sent = run(command(name, out, new), delay, sig, group)
        runs += 1
        longest = max(longest, seconds)
        now = tree(out)
        moment = f"{name}: {signal.Signals(sig).name} to the {'group' if group else 'command'} at {delay:.3f} s"
        if code is None:
            broken.append(f"{moment}: still running after {HANG:.0f} s (a hang):\n    "
                          + "\n    ".join(stderr.strip().splitlines()))
        elif "Traceback" in stderr:
            broken.append(f"{moment}: a traceback:\n    " + "\n    ".join(stderr.strip().splitlines()))
        elif code == 130:
            counts["130"] += 1
            if stderr.splitlines()[-1:] != ["mot-preview: interrupted"]:
                broken.append(f"{moment}: exit 130 and {stderr.strip()!r}")
            if {p: v for p, v in now.items() if p not in hidden(now)} != old_tree:
                broken.append(f"{moment}: exit 130 but the outputs are not the earlier ones")
        elif code < 0 and -code == sig:
            # Killed by it: it came before the interpreter had the handler (nothing of ours had run).
            counts["killed"] += 1
            if {p: v for p, v in now.items() if p not in hidden(now)} != old_tree:
                broken.append(f"{moment}: killed by the signal, and the outputs are not the earlier ones")
        elif code == 0:
            counts["0, said after" if "came after" in stderr else "0"] += 1
            visible = {p: v for p, v in now.items() if p not in hidden(now)}
            if same and visible != new_tree or not same and set(visible) != set(new_tree):
                broken.append(f"{moment}: exit 0 but the outputs are not the new ones")
        else:
            broken.append(f"{moment}: exit {code}: {stderr.strip()!r}")
        if hidden(now):
            broken.append(f"{moment}: left {hidden(now)}")
        if not sent:
            break                   # the run was over before its signal: every moment has been tried
        i += 1
    print(f"{name}: {runs} runs, {step * 1000:.0f} ms apart: {counts['130']} exit 130, {counts['0']} exit 0, "
          f"{counts['0, said after']} exit 0 saying a signal came after, {counts['killed']} killed before "
          f"the handler was in; the longest {longest:.1f} s; "
          f"{len(broken)} broken" + ("" if same else " (outputs not the same bytes each run: names compared)"),
          flush=True)
    for line in broken:
        print(f"  {line}", flush=True)
    return broken


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--step", type=float, default=0.025, help="seconds between the moments tried")
    parser.add_argument("--only", nargs="+", choices=list(SCENARIOS), help="these scenarios only")
    parser.add_argument("--to", choices=["parent", "group", "both"], default="both",
                        help="signal the command, its process group, or each in turn (default)")
    parser.add_argument("--start", type=float, default=0.0, help="the first moment tried (seconds)")
    parser.add_argument("--until", type=float, help="the last moment tried (default: until a run ends first)")
    options = parser.parse_args()
    broken = []
    for name in options.only or SCENARIOS:
        with tempfile.TemporaryDirectory(prefix="sweep") as work:
            broken += sweep(name, options.step, options.to, Path(work), options.start, options.until)
    return 1 if broken else 0


if __name__ == "__main__":
    sys.exit(main())
