"""Coverage-guided fuzzing of the .mot reader with atheris (libFuzzer).

    nice -n 10 python bench/fuzz.py --runs 100000 [--corpus DIR] [--seed N] [libFuzzer flags ...]

Seeds are writer-made files of every family (single, quantized, semi, full,
unknown codes, mixed) in Okami's and God Hand's layouts, the bundled sample
motions and a few hand-made hostile files; libFuzzer mutates them, steered by coverage of ``preview.mot`` and
``preview.posing.sample``. Every input goes through ``tests/support/fuzzing.check_all_modes``,
the same oracle as ``tests/test_fuzz.py``: a Motion that samples cleanly, or a
MotFormatError whose offset lies in the file. Anything else is counted as a
failure, its input saved under ``out/fuzz/``, and the run goes on.

At the end it prints how many inputs ran, how many were Motions and how many
MotFormatErrors (with the commonest error kinds), the failures, and the time;
it exits 1 if there was any failure. An input that runs past libFuzzer's
``-timeout`` (10 s here) or past ``-rss_limit_mb`` stops the run as a failure
of its own.

The process grows by about 0.8 kB per input under atheris' instrumentation
(800 MB after a million inputs); the same oracle in a plain Python loop stays
flat, so it is not the reader. Past ~2 million inputs, run in pieces that
keep one ``--corpus`` rather than raising ``-rss_limit_mb``.
"""

from __future__ import annotations

import argparse
import atexit
import collections
import hashlib
import os
import re
import struct
import sys
import tempfile
import time
import traceback
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

import atheris  # noqa: E402

with atheris.instrument_imports(include=["preview"]):
    pass

from preview.errors import MotFormatError  # noqa: E402
from preview.mot.layout import TERMINATOR  # noqa: E402
from preview.mot.motion import Motion  # noqa: E402
from preview.mot.write import write_mot  # noqa: E402
from support.fuzzing import BLOCK_FAMILIES, FAMILY_NAMES, check_all_modes, random_motion  # noqa: E402

FAILURES = ROOT / "out" / "fuzz"


class Tally:
    """What the inputs led to, printed once at exit."""

    def __init__(self):
        self.inputs = self.motions = self.errors = self.warned = 0
        self.error_kinds: collections.Counter[str] = collections.Counter()
        self.failures: dict[str, tuple[int, str, Path]] = {}  # kind -> (count, traceback, saved input)
        self.started = time.perf_counter()

    def record(self, data: bytes) -> None:
        self.inputs += 1
        try:
            outcome = check_all_modes(data)
        except Exception as exc:  # any other exception is the failure being hunted
            self.fail(data, exc)
            return
        if isinstance(outcome, Motion):
            self.motions += 1
            self.warned += bool(outcome.warnings)
        else:
            self.errors += 1
            self.error_kinds[error_kind(outcome)] += 1

    def fail(self, data: bytes, exc: BaseException) -> None:
        frame = traceback.extract_tb(exc.__traceback__)[-1]
        kind = f"{type(exc).__name__} at {Path(frame.filename).name}:{frame.lineno}"
        count, text, path = self.failures.get(kind, (0, "", None))
        if path is None:
            FAILURES.mkdir(parents=True, exist_ok=True)
            path = FAILURES / f"failure-{hashlib.sha1(data).hexdigest()[:12]}.mot"
            path.write_bytes(data)
            text = "".join(traceback.format_exception(exc))
        self.failures[kind] = (count + 1, text, path)

    def report(self) -> None:
        spent = time.perf_counter() - self.started
        print("\n=== .mot reader campaign ===", flush=True)
        print(f"inputs: {self.inputs}  in {spent:.1f} s ({self.inputs / max(spent, 1e-9):.0f}/s)")
        print(f"Motion: {self.motions}  (with warnings: {self.warned})")
        print(f"MotFormatError: {self.errors}")
        for kind, n in self.error_kinds.most_common(12):
            print(f"    {n:8d}  {kind}")
        failed = sum(n for n, _, _ in self.failures.values())
        print(f"other exceptions: {failed}")
        for kind, (n, text, path) in self.failures.items():
            print(f"--- {n} × {kind}; first input saved as {path}\n{text}")
        sys.stdout.flush()


def error_kind(err: MotFormatError) -> str:
    """The first words of an error message with its numbers as N: "key N is at frame N, not"."""
    return " ".join(re.sub(r"\d+", "N", err.message).split()[:7])


def seeds(seed: int) -> list[bytes]:
    """Writer-made files of all families, the bundled motions, and hand-made hostile files."""
    rng = np.random.default_rng(seed)
    out = []
    for families in [(f,) for f in FAMILY_NAMES + ("unknown",)] + [FAMILY_NAMES + ("unknown",)] * 6:
        for _ in range(4):
            out.append(write_mot(random_motion(rng, families)))
        for _ in range(2):  # the same in God Hand's layout, which the reader tells from the bytes
            try:
                out.append(write_mot(random_motion(rng, families), game="godhand"))
            except ValueError:  # an unknown code God Hand reads as a curve, or no frame to store
                pass
    out += [p.read_bytes() for p in sorted((ROOT / "assets" / "motions").glob("*.mot"))]
    # Two records sharing one block, and one pointing into the middle of another's.
    keys = b"".join(struct.pack("<HHfff", f, 0xFFFF, f / 4, 0.5, -0.5) for f in range(6))
    head = b"mtb3" + struct.pack("<HBB", 8, 4, 1)
    shared = (head + struct.pack("<bBHI", 0, 80, 6, 40) + struct.pack("<bBHI", 1, 80, 6, 40)
              + struct.pack("<bBHI", 2, 84, 3, 88) + TERMINATOR + keys)
    out += [shared, shared + bytes(48)]  # refused for overlap; read with room for it
    # A count claim far beyond the file, in each block family.
    for family in BLOCK_FAMILIES:
        code = {"quantized": 16, "semi": 50, "full": 80}[family]
        out.append(b"mtb3" + struct.pack("<HBB", 30, 3, 0) + struct.pack("<bBHI", -1, code, 0xFFFF, 32) * 2
                   + TERMINATOR + bytes(24))
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=100_000, help="inputs to run (default 100000)")
    parser.add_argument("--corpus", type=Path, help="keep the corpus here (default: a temporary folder)")
    parser.add_argument("--seed", type=int, default=1, help="seed of the writer-made seed files")
    args, libfuzzer_args = parser.parse_known_args(argv)

    corpus = args.corpus or Path(tempfile.mkdtemp(prefix="mot-fuzz-"))
    corpus.mkdir(parents=True, exist_ok=True)
    for data in seeds(args.seed):
        (corpus / f"seed-{hashlib.sha1(data).hexdigest()[:12]}").write_bytes(data)

    tally = Tally()

    def report_and_exit():
        tally.report()
        if tally.failures:
            os._exit(1)  # libFuzzer would exit 0 after its runs; a failure must not

    atexit.register(report_and_exit)
    atheris.Setup([sys.argv[0], f"-atheris_runs={args.runs}", "-max_len=4096", "-timeout=10",
                   "-rss_limit_mb=2048", "-print_final_stats=1", *libfuzzer_args, str(corpus)],
                  tally.record)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
