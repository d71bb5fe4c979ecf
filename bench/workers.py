"""How ``--jobs`` workers start: forked from a forkserver that has imported the renderer, against
spawned (each importing it again), the two alternated in the same run.

    .venv/bin/python bench/workers.py [--jobs 2,4] [--motions 8] [--repeats 5]

Each run is a whole ``mot-preview`` batch (the bundled motions, copied to
``--motions`` files, 10 frames each at 64×64, GIFs) in its own process. The
"spawn" runs patch :func:`preview.batch.workers._context` to multiprocessing's spawn
context, which is what the pool used before. Printed per ``--jobs``: median
wall time and median CPU time of the whole process tree (the command, the
forkserver, the workers, the resource tracker: this script makes itself the
children's subreaper, so orphaned descendants are reaped and counted here),
and the ratios spawn / forkserver.

Numbers only: nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
PR_SET_CHILD_SUBREAPER = 36

SPAWN = ("import multiprocessing, preview.batch.workers as w; "
         "w._context = lambda backend, preload=(): multiprocessing.get_context('spawn'); ")
RUN = "import sys; from preview.__main__ import leave; from preview.cli.main import main; leave(main(sys.argv[1:]))"


def tree_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def reap_all() -> None:
    """Wait for every descendant that is left (orphans come to this process, the subreaper)."""
    while True:
        try:
            os.wait()
        except ChildProcessError:
            return


def one_run(how: str, argv: list[str]) -> tuple[float, float]:
    code = (SPAWN if how == "spawn" else "") + RUN
    cpu0, start = tree_cpu(), time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code, *argv], cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - start
    reap_all()
    if proc.returncode != 0:
        raise SystemExit(f"{how}: exit {proc.returncode}\n{proc.stderr[-2000:]}")
    return wall, tree_cpu() - cpu0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--jobs", default="2,4", help="comma-separated --jobs values")
    parser.add_argument("--motions", type=int, default=8)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0)
    else:
        print("not Linux: no subreaper, so the forkserver's CPU may be missed")
    work = tempfile.mkdtemp(prefix="mot-preview-workers-")
    try:
        bundled = sorted(f for f in os.listdir(os.path.join(ROOT, "assets/motions")) if f.startswith("wolf_"))
        motions = []
        for i in range(args.motions):
            path = os.path.join(work, f"m{i:02d}.mot")
            shutil.copy(os.path.join(ROOT, "assets/motions", bundled[i % len(bundled)]), path)
            motions.append(path)
        print(f"{args.motions} motions of 10 frames, 64x64 GIFs, {os.cpu_count()} CPUs, "
              f"load {os.getloadavg()[0]:.2f}; medians of {args.repeats}, the two ways alternated")
        print(f"{'--jobs':>6} {'spawn wall':>11} {'fork wall':>10} {'ratio':>6} {'spawn CPU':>10} {'fork CPU':>9} "
              f"{'ratio':>6}")
        for jobs in map(int, args.jobs.split(",")):
            runs: dict[str, list[tuple[float, float]]] = {"spawn": [], "forkserver": []}
            for repeat in range(args.repeats):
                for how in ("spawn", "forkserver") if repeat % 2 == 0 else ("forkserver", "spawn"):
                    out = os.path.join(work, "out")
                    shutil.rmtree(out, ignore_errors=True)
                    runs[how].append(one_run(how, [*motions, "--skeleton", "assets/skeletons/wolf.json", "-o", out,
                                                   "--end", "9", "--size", "64x64", "--jobs", str(jobs), "-q"]))
            sw, sc = (statistics.median(r[i] for r in runs["spawn"]) for i in (0, 1))
            fw, fc = (statistics.median(r[i] for r in runs["forkserver"]) for i in (0, 1))
            print(f"{jobs:>6} {sw:10.2f}s {fw:9.2f}s {sw / fw:5.2f}x {sc:9.2f}s {fc:8.2f}s {sc / fc:5.2f}x", flush=True)
        print(f"load after: {os.getloadavg()[0]:.2f}")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
