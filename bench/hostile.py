"""How long and how much memory the reader takes on hostile files.

    nice -n 10 python bench/hostile.py

The files are the ones ``tests/test_fuzz.py`` bounds by allocation: a 2 kB
file claiming 254 curves of 65535 keys, 254 records sharing one 65535-key
block (~1 MB), and 254 records stepping one key at a time through one block
(refused once their distinct data outgrows the file). For each it prints the
outcome, the best wall time of a few reads, and the tracemalloc peak of one
read against the file size; for the shared block also the time to sample
every frame of every curve, which is bounded by the output, 65535 × 254
float64.
"""

from __future__ import annotations

import sys
import time
import tracemalloc
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from preview.errors import MotFormatError  # noqa: E402
from preview.mot.read import read_mot  # noqa: E402
from preview.posing.sample import sample_channels  # noqa: E402
from support.fuzzing import BLOCK_FAMILIES, claim_everything, shared_block_file, staircase_file  # noqa: E402


def read(data: bytes):
    try:
        return read_mot(data)
    except MotFormatError as err:
        return err


def best_of(fn, repeat: int = 5) -> float:
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        fn()
        times.append(time.perf_counter() - started)
    return min(times)


def main() -> None:
    cases = [(f"claims 254 × 65535 {f} keys", claim_everything(f)) for f in BLOCK_FAMILIES]
    cases.append(("254 records share one full block", shared_block_file()))
    cases += [(f"254 records step through a {f} block", staircase_file(f)) for f in BLOCK_FAMILIES]
    print(f"{'file':42s} {'bytes':>9s} {'outcome':>15s} {'read ms':>8s} {'peak MiB':>9s} {'× file':>7s}")
    for name, data in cases:
        outcome = read(data)
        spent = best_of(lambda data=data: read(data))
        tracemalloc.start()
        read(data)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        print(f"{name:42s} {len(data):9d} {type(outcome).__name__:>15s} {spent * 1e3:8.2f} "
              f"{peak / 2**20:9.2f} {peak / len(data):7.1f}")
    motion = read(shared_block_file())
    spent = best_of(lambda: sample_channels(motion), repeat=2)
    print(f"sampling the shared-block motion at all {motion.frame_count} frames × {len(motion.curves)} curves: "
          f"{spent:.2f} s")


if __name__ == "__main__":
    main()
