"""Peak memory of every output kind at the largest picture: a table on stdout.

    python bench/frame_memory.py              # 8192 × 8192, 3 and 9 frames (about a quarter of an hour)
    python bench/frame_memory.py --quick      # 2048 × 2048 (a minute or two)
    python bench/frame_memory.py --size 4096 --frames 3,9 --kinds gif,webp

Each row runs one ``mot-preview`` render of the wolf trot in its own process
through ``bench/peak.py`` and prints its peak resident memory (VmHWM; ffmpeg
is a process of its own and not counted), with what
:meth:`preview.output.writer.Writer.held_bytes` counts for that output before
rendering. The streamed kinds (GIF, MP4, WebP, PNG frames) should peak the same for
both frame counts: they hold frame-sized buffers only. APNG and a
contact sheet hold their frames (or picture) until the end, so a row that
would pass :data:`preview.output.writer.MAX_BUFFERED_BYTES` ends in the one-line
refusal, before anything is rendered, and costs next to nothing.

Numbers only; nothing asserts. The machine may be shared: memory, unlike
time, barely depends on that.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from preview.output.registry import WRITERS  # noqa: E402

WOLF = ROOT / "assets/skeletons/wolf.json"
TROT = ROOT / "assets/motions/wolf_trot.mot"
TARGETS = {"gif": "a.gif", "mp4": "a.mp4", "png-dir": "frames/", "webp": "a.webp", "apng": "a.apng",
           "sheet": "sheet.png"}


def peak(kind: str, size: int, frames: int, work: Path) -> tuple[str, str]:
    """(peak MiB or why it stopped, CPU seconds) of one render of ``frames`` frames at size × size."""
    target = work / TARGETS[kind]
    extra = ["--sheet", str(frames)] if kind == "sheet" else ["--end", str(frames - 1)]
    with tempfile.NamedTemporaryFile(suffix=".txt") as out:
        proc = subprocess.run([sys.executable, str(ROOT / "bench/peak.py"), out.name, "-m", "preview", str(TROT),
                               "--skeleton", str(WOLF), "-o", str(target), "--size", f"{size}x{size}", "-q",
                               *extra], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=ROOT)
        hwm, cpu = Path(out.name).read_text().split()
    if proc.returncode != 0:
        said = proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else ""
        return f"refused ({int(hwm) / 1024:.0f} MiB): {said.split(': ', 2)[-1][:70]}", cpu
    return f"{int(hwm) / 1024:.0f}", cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2048 × 2048 instead of 8192 × 8192")
    parser.add_argument("--size", type=int, help="picture side in pixels (default 8192, 2048 with --quick)")
    parser.add_argument("--frames", default="3,9", help="frame counts (a sheet's tiles), comma-separated")
    parser.add_argument("--kinds", default=",".join(TARGETS), help="output kinds, comma-separated")
    args = parser.parse_args()
    size = args.size or (2048 if args.quick else 8192)
    counts = [int(n) for n in args.frames.split(",")]
    print(f"{'output':8} {'size':>11} {'frames':>6} {'counted MiB':>11} {'cpu s':>7}  peak MiB")
    for kind in args.kinds.split(","):
        for frames in counts:
            counted = WRITERS[kind].held_bytes(size, size, frames) / 2**20
            with tempfile.TemporaryDirectory() as work:
                result, cpu = peak(kind, size, frames, Path(work))
            print(f"{kind:8} {f'{size}×{size}':>11} {frames:>6} {counted:>11.0f} {float(cpu):>7.1f}  {result}",
                  flush=True)


if __name__ == "__main__":
    main()
