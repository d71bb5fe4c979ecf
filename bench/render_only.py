"""Render-only timing: median milliseconds per frame, fast path vs one node per bone.

    cd /work/wt-render && /work/main/.venv/bin/python bench/render_only.py [--frames 120] [--joints 60] [--size 480]

Both renderers draw the same synthetic walk (tests/support/synthetic.py: walker) with
the same camera, light and ground; the baseline cannot draw the shadow, so
the headline comparison has it off for both. Prints numbers only; nothing
here asserts a time.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(1, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))   # support.*

from bench.node_renderer import NodeRenderer  # noqa: E402
from preview.render.stick import FigureRenderer  # noqa: E402
from preview.view.options import RenderOptions  # noqa: E402
from support.synthetic import walker  # noqa: E402


def median_ms(renderer, frames: int) -> float:
    times = []
    for f in range(frames):
        t0 = time.perf_counter()
        renderer.render(f)
        times.append(time.perf_counter() - t0)
    return 1000.0 * statistics.median(times)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--joints", type=int, default=60)
    ap.add_argument("--size", type=int, default=480)
    ap.add_argument("--backend", default="osmesa")
    args = ap.parse_args(argv)

    positions, parents, colors = walker(args.frames, args.joints)
    size = (args.size, args.size)
    cases = [
        ("baseline: node per joint/bone", NodeRenderer, RenderOptions(size=size, shadow=False, backend=args.backend)),
        ("fast path, no shadow", FigureRenderer, RenderOptions(size=size, shadow=False, backend=args.backend)),
        ("fast path, with shadow", FigureRenderer, RenderOptions(size=size, shadow=True, backend=args.backend)),
    ]
    print(f"{args.joints} joints ({args.joints - 1} bones), {args.size}x{args.size}, {args.frames} frames, "
          f"{args.backend}, {platform.machine()} {os.cpu_count()} CPUs")
    results = {}
    for name, cls, options in cases:
        with cls(positions, parents, colors, options=options) as renderer:
            median_ms(renderer, min(10, args.frames))          # warm caches
            results[name] = ms = median_ms(renderer, args.frames)
        print(f"  {name:32s} {ms:7.2f} ms/frame")
    base = results[cases[0][0]]
    for name, _, _ in cases[1:]:
        print(f"  speed-up {name:23s} {base / results[name]:6.1f}x")


if __name__ == "__main__":
    main()
