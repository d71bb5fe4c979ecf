"""Peak memory of whole commands against frame count and bone count: a table on stdout.

    python bench/memory.py            # up to 65 535 frames (about a quarter of an hour)
    python bench/memory.py --quick    # up to 7 200 frames (a couple of minutes)
    python bench/memory.py --quick --baseline REV    # each row also for git revision REV: before / after

Each row runs one ``mot-preview`` command in its own process through
``bench/peak.py`` and prints that process's peak resident memory (VmHWM):

- GIF and MP4 at 64×64 of a 21-bone wolf, 1 800 … 65 535 frames (streamed
  formats: posed a chunk of frames at a time, twice, so the peak grows only
  by the O(F) per-frame camera path and reductions, about 150 bytes a frame);
- GIF at 16×16 of a chain of 16 … 1 024 bones, and of 129 bones up to 65 535
  frames (flat in the frame count the same way, whatever the bone count);
- ``dump --compact`` of a 2 kB file claiming 65 534 frames × 252 curves, to
  /dev/null (streamed: one channel at a time).

Numbers only; nothing asserts. The machine may be shared: memory, unlike
time, barely depends on that.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(1, str(ROOT / "tests"))   # support.*

from preview.mot.motion import Curve, Motion  # noqa: E402
from preview.mot.write import write_mot  # noqa: E402
from support.chains import chain  # noqa: E402

WOLF = ROOT / "assets/skeletons/wolf.json"
CHANNELS = ("position.x", "position.y", "position.z", "rotation.x", "rotation.y", "rotation.z",
            "scale.x", "scale.y", "scale.z")


def motion_file(directory: Path, frames: int, bones: int = 21, curves: int | None = None) -> Path:
    """A motion of ``frames`` frames with a slow rotation on each of the first ``bones`` bones
    (or ``curves`` two-key curves cycling over bones and channels)."""
    path = directory / f"m{frames}_{bones}_{curves}.mot"
    if curves is None:
        made = [Curve.make(b - 1, "full", "rotation.z", [0, frames - 1], [0.0, 0.5]) for b in range(min(bones, 128))]
    else:
        made = [Curve.make(i % 100, "full", CHANNELS[i % 9], [0, frames - 1], [0.0, 1.0]) for i in range(curves)]
    path.write_bytes(write_mot(Motion(frames, True, made)))
    return path


def chain_file(directory: Path, bones: int) -> Path:
    path = directory / f"chain{bones}.json"
    path.write_text(json.dumps(chain(bones)))
    return path


def _peak_mib(*args, code: Path = ROOT) -> str:
    """Run ``mot-preview ARGS`` through bench/peak.py, with the package found in ``code``; its peak RSS
    in MiB (or why it failed)."""
    with tempfile.NamedTemporaryFile(suffix=".txt") as out:
        # peak.py's own folder, not the working directory, heads sys.path: PYTHONPATH puts ``code`` before the
        # installed package.
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(code), os.environ.get("PYTHONPATH")])))
        proc = subprocess.run([sys.executable, str(ROOT / "bench/peak.py"), out.name, "-m", "preview",
                               *map(str, args)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                              cwd=code, env=env)
        if proc.returncode != 0:
            return f"exit {proc.returncode}: {proc.stderr.strip().splitlines()[-1][:60]}"
        return f"{int(Path(out.name).read_text().split()[0]) / 1024:.0f}"    # VmHWM kB, then CPU seconds


def export_revision(revision: str, directory: Path) -> Path:
    """The ``preview`` package as it was at git ``revision``, unpacked under ``directory``."""
    data = subprocess.run(["git", "archive", revision, "preview"], cwd=ROOT, check=True, capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        tar.extractall(directory, filter="data")
    return directory


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="up to 7 200 frames only")
    parser.add_argument("--baseline", metavar="REV", help="also run every row on the package at git revision REV")
    args = parser.parse_args()
    frame_counts = [1800, 7200] if args.quick else [1800, 16384, 65535]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        before = export_revision(args.baseline, tmp / "before") if args.baseline else None

        def peak_mib(*command) -> str:                       # this row now, and at the baseline revision
            now = _peak_mib(*command)
            return f"{_peak_mib(*command, code=before):>9} {now:>9}" if before else now

        for kind in ("gif", "mp4"):
            for frames in frame_counts:
                m = motion_file(tmp, frames)
                rows.append((f"{kind.upper()} 64×64", 21, frames,
                             peak_mib(m, "--skeleton", WOLF, "-o", tmp / f"out.{kind}", "--size", "64x64", "-q")))
        for bones in ([16, 129] if args.quick else [16, 129, 1024]):
            m = motion_file(tmp, 1800, bones)
            rows.append(("GIF 16×16 chain", bones, 1800, peak_mib(m, "--skeleton", chain_file(tmp, bones), "-o",
                                                                   tmp / "out.gif", "--size", "16x16", "-q")))
        for frames in frame_counts[1:]:
            m = motion_file(tmp, frames, 129)
            rows.append(("GIF 16×16 chain", 129, frames, peak_mib(m, "--skeleton", chain_file(tmp, 129), "-o",
                                                                   tmp / "out.gif", "--size", "16x16", "-q")))
        claim = motion_file(tmp, 65534, curves=252)
        rows.append((f"dump --compact ({claim.stat().st_size // 1024} kB file, 252 curves)", "-", 65534,
                     peak_mib("dump", claim, "--compact")))   # stdout goes to /dev/null
    head = f"{'before':>9} {'peak MiB':>9}" if args.baseline else f"{'peak MiB':>9}"
    print(f"{'command':44} {'bones':>6} {'frames':>7} {head}")
    for what, bones, frames, peak in rows:
        print(f"{what:44} {bones!s:>6} {frames:>7} {peak:>9}")


if __name__ == "__main__":
    main()
