"""Time a big batch: N small motions rendered, golden sets written, checked, as one shard and as two.

    .venv/bin/python bench/batch.py [--count 500] [--jobs 2] [--size 64x64] [--only update,check] [--quick]

The motions are the bundled wolf trot with one curve shifted a little per
motion (so no two files are the same), ten frames each (``--end 9``). Prints
the wall time of each command (``render``, ``check --update``, ``check``,
``check --shard 1/2`` + ``2/2``, ``report merge``) as a whole process, from
start to exit, and the time per motion. ``--quick``: 40 motions.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
sys.path.insert(0, ROOT)

from preview.mot.read import read_mot  # noqa: E402
from preview.mot.write import write_mot  # noqa: E402


def make_motions(directory: str, count: int) -> list[str]:
    source = read_mot(os.path.join(ROOT, "assets/motions/wolf_trot.mot"))
    paths = []
    for i in range(count):
        motion = read_mot(os.path.join(ROOT, "assets/motions/wolf_trot.mot"))
        curve = motion.curves[0]
        curve.values = np.asarray(source.curves[0].values) + np.float32(i * 1e-4)
        path = os.path.join(directory, f"m{i:04d}.mot")
        with open(path, "wb") as fh:
            fh.write(write_mot(motion))
        paths.append(path)
    return paths


def timed(label: str, argv: list[str], count: int, expect: tuple[int, ...] = (0,)) -> float:
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "preview", *argv], capture_output=True, text=True, cwd=ROOT)
    seconds = time.perf_counter() - start
    if proc.returncode not in expect:
        raise SystemExit(f"{label}: exit {proc.returncode}\n{proc.stderr[-2000:]}")
    print(f"{label:<34} {seconds:8.1f} s   {seconds / max(count, 1) * 1000:7.1f} ms/motion", flush=True)
    return seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--count", type=int, default=500)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--size", default="64x64")
    parser.add_argument("--only", default="render,update,check,shards,merge",
                        help="which commands, comma-separated (check, shards and merge need update)")
    parser.add_argument("--quick", action="store_true", help="40 motions")
    args = parser.parse_args()
    count = 40 if args.quick else args.count
    work = tempfile.mkdtemp(prefix="mot-preview-batch-")
    try:
        os.makedirs(os.path.join(work, "in"))
        motions = make_motions(os.path.join(work, "in"), count)
        skeleton = os.path.join(ROOT, "assets/skeletons/wolf.json")
        common = ["--skeleton", skeleton, "--jobs", str(args.jobs)]
        golden, out = os.path.join(work, "golden"), os.path.join(work, "out")
        print(f"{count} motions of 10 frames, {args.size}, --jobs {args.jobs}, {os.cpu_count()} CPUs")
        only = set(args.only.split(","))
        if "render" in only:
            timed("render (GIF each)", [*motions, *common, "-o", out, "--end", "9", "--size", args.size], count)
        if "update" in only:
            timed("check --update (3 frames each)", ["check", *motions, *common, "--golden", golden, "--update",
                                                     "--frames", "0,4,9", "--size", args.size], count)
        if "check" in only:
            timed("check", ["check", *motions, *common, "--golden", golden, "--report", os.path.join(work, "r")],
                  count)
        if only & {"shards", "merge"}:
            shards = 0.0
            for k in (1, 2):
                shards += timed(f"check --shard {k}/2", ["check", *motions, *common, "--golden", golden, "--shard",
                                                         f"{k}/2", "--report", os.path.join(work, f"r{k}")],
                                count // 2)
            print(f"{'  both shards, one after the other':<34} {shards:8.1f} s")
        if "merge" in only:
            timed("report merge", ["report", "merge", os.path.join(work, "r1"), os.path.join(work, "r2"), "-o",
                                   os.path.join(work, "merged"), "--junit", os.path.join(work, "junit.xml")], count)
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
