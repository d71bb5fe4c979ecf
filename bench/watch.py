"""A second look at a motion: the cold command against a warm re-render by ``watch``, side by side.

    .venv/bin/python bench/watch.py [--repeats 7] [--size 480x480] [--imports 3]

The bundled demo (``assets/motions/wolf_trot.mot`` on ``wolf.json``, 25
frames, a GIF at 480 × 480 unless ``--size`` says otherwise), alternated:

* cold: ``mot-preview`` run as a user runs it, a new process each time (wall
  time from start to exit);
* warm: one ``mot-preview watch`` on a copy of the same motion, started once;
  the motion is saved again (a new file renamed over it, the same bytes, so
  the same work) and the time is taken from that rename until the output file
  is replaced (what the user waits for: the file event, the settling and the
  render), and the render's own time as the watch's line says it.

Printed: each median, wall and CPU (the cold process's, the watch's
own over the re-render: CPU moves less than wall time when other work
competes for the cores), and the ratios cold / warm. ``--imports N`` then runs
the cold command N times under ``python -X importtime`` and prints the
median import time of each package the command loads, by owner (a module's
own time, summed per top-level package), the figures of ``docs/speed.md``.

Numbers only: nothing here asserts a time. The machine may be shared: compare
the medians of one run (the load average is printed before and after).
"""

from __future__ import annotations

import argparse
import os
import queue
import re
import resource
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import defaultdict

from precompile import compile_package  # bench/precompile.py

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
DEMO = os.path.join(ROOT, "assets/motions/wolf_trot.mot")
SKELETON = os.path.join(ROOT, "assets/skeletons/wolf.json")
#: Who owns each top-level module, for the import table (anything else: "standard library and other").
OWNERS = {
    "numpy": "numpy", "scipy": "scipy (trimesh's)", "networkx": "networkx (trimesh's)", "trimesh": "trimesh",
    "pyrender": "pyrender", "pyglet": "pyglet (pyrender's viewer)", "OpenGL": "PyOpenGL", "PIL": "Pillow",
    "jsonschema": "jsonschema", "referencing": "jsonschema", "rpds": "jsonschema", "attrs": "jsonschema",
    "attr": "jsonschema", "jsonschema_specifications": "jsonschema", "tqdm": "tqdm", "preview": "preview (ours)",
    "freetype": "freetype-py (pyrender's fonts)", "tkinter": "tkinter (pyrender's viewer)",
    "_tkinter": "tkinter (pyrender's viewer)", "isal": "isal", "imageio": "imageio (pyrender's viewer)",
    "imageio_ffmpeg": "imageio-ffmpeg",
}


def command(python: str) -> list[str]:
    """How a user runs it: the console script beside this Python, else ``python -m preview``."""
    script = os.path.join(os.path.dirname(python), "mot-preview")
    return [script] if os.path.exists(script) else [python, "-m", "preview"]


def children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def process_cpu(pid: int) -> float:
    """CPU seconds process ``pid`` has used so far, all its threads (llvmpipe's too)."""
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def cold(size: str, out: str) -> tuple[float, float]:
    """(wall seconds, CPU seconds) of one cold command."""
    cpu, start = children_cpu(), time.perf_counter()
    proc = subprocess.run([*command(sys.executable), DEMO, "--skeleton", SKELETON, "-o", out, "--size", size, "-q"],
                          capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"cold command: exit {proc.returncode}\n{proc.stderr[-2000:]}")
    return wall, children_cpu() - cpu


class Watch:
    """One ``mot-preview watch`` of a copy of the demo in ``work``; :meth:`again` saves it again."""

    def __init__(self, work: str, size: str):
        self.motion, self.out = os.path.join(work, "demo.mot"), os.path.join(work, "warm.gif")
        shutil.copy(DEMO, self.motion)
        self.proc = subprocess.Popen([*command(sys.executable), "watch", self.motion, "--skeleton", SKELETON,
                                      "-o", self.out, "--size", size], stderr=subprocess.PIPE, text=True)
        self.lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=lambda: [self.lines.put(line) for line in self.proc.stderr], daemon=True).start()
        self._render_seconds(self._line())                    # the first render, imports and all

    def _line(self) -> str:
        try:
            return self.lines.get(timeout=300)
        except queue.Empty:
            raise SystemExit("watch: no line in 300 s") from None

    @staticmethod
    def _render_seconds(line: str) -> float:
        found = re.search(r" in ([0-9.]+) s$", line.strip())
        if not found:
            raise SystemExit(f"watch said: {line.strip()}")
        return float(found.group(1))

    def again(self) -> tuple[float, float, float]:
        """Save the motion again; (seconds until the output was replaced, the render's own seconds,
        the watch's CPU seconds meanwhile)."""
        before = os.stat(self.out).st_ino
        part = self.motion + ".new"
        shutil.copy(DEMO, part)
        cpu, start = process_cpu(self.proc.pid), time.perf_counter()
        os.replace(part, self.motion)
        while os.stat(self.out).st_ino == before:         # outputs land by a rename: a new inode
            time.sleep(0.001)
        seen = time.perf_counter() - start
        render = self._render_seconds(self._line())
        return seen, render, process_cpu(self.proc.pid) - cpu

    def stop(self) -> None:
        self.proc.send_signal(signal.SIGINT)
        self.proc.wait(timeout=60)


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def import_table(size: str, runs: int, out: str) -> None:
    """Median import seconds by owner over ``runs`` cold commands under ``-X importtime``."""
    totals = []
    for _ in range(runs):
        proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "preview", DEMO, "--skeleton", SKELETON,
                               "-o", out, "--size", size, "-q"], capture_output=True, text=True)
        owners: dict[str, float] = defaultdict(float)
        for line in proc.stderr.splitlines():
            found = re.match(r"import time:\s+(\d+) \|\s+\d+ \| ( *)(\S+)", line)
            if found:
                top = found.group(3).split(".")[0]
                owners[OWNERS.get(top, "standard library and other")] += int(found.group(1)) / 1e6
        totals.append(owners)
    names = sorted({n for t in totals for n in t}, key=lambda n: -statistics.median(t.get(n, 0) for t in totals))
    print(f"\nimports of the cold command, by owner (a module's own time, median of {runs}, seconds):")
    for name in names:
        print(f"  {name:32s} {statistics.median(t.get(name, 0.0) for t in totals):6.3f}")
    print(f"  {'all imports':32s} {statistics.median(sum(t.values()) for t in totals):6.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--size", default="480x480")
    parser.add_argument("--imports", type=int, default=3, metavar="N", help="import-time runs (0: none)")
    args = parser.parse_args()
    compile_package(ROOT)               # bench/precompile.py: time what an installed package does
    work = tempfile.mkdtemp(prefix="mot-preview-watch-")
    print(f"load average before: {load()}")
    try:
        watch = Watch(work, args.size)
        try:
            colds, cold_cpus, seen, renders, cpus = [], [], [], [], []
            for _ in range(args.repeats):             # alternated, so both meet the same load
                wall, cpu = cold(args.size, os.path.join(work, "cold.gif"))
                colds.append(wall)
                cold_cpus.append(cpu)
                s, r, cpu = watch.again()
                seen.append(s)
                renders.append(r)
                cpus.append(cpu)
        finally:
            watch.stop()
        c, cc, s, r, wc = (statistics.median(v) for v in (colds, cold_cpus, seen, renders, cpus))
        print(f"demo, 25 frames at {args.size}, GIF, medians of {args.repeats} alternated runs:")
        print(f"  cold command (a new process)        {c:6.3f} s   CPU {cc:6.3f} s"
              f"   (each: {' '.join(f'{v:.2f}' for v in colds)})")
        print(f"  watch: saved -> output replaced     {s:6.3f} s   CPU {wc:6.3f} s"
              f"   (each: {' '.join(f'{v:.2f}' for v in seen)})")
        print(f"  watch: the render itself            {r:6.3f} s")
        print(f"  cold / warm: {c / s:.1f}x as the user waits, {c / r:.1f}x the render alone, {cc / wc:.1f}x in CPU")
        if args.imports:
            import_table(args.size, args.imports, os.path.join(work, "imports.gif"))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print(f"load average after: {load()}")


if __name__ == "__main__":
    main()
