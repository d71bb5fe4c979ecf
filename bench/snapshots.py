"""Contact sheets of the synthetic motions, to look at what the renderer draws.

    cd /work/wt-render && /work/main/.venv/bin/python bench/snapshots.py [OUT_DIR]

Writes PNGs (default directory /tmp/mot-preview): a walking humanoid from
the front, from the side with a following camera, from above, and a
trotting quadruped from the side; six frames each.
"""

from __future__ import annotations

import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(1, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))   # support.*

import imageio.v3 as iio  # noqa: E402

from preview.render.stick import FigureRenderer  # noqa: E402
from preview.view.options import RenderOptions  # noqa: E402
from support.synthetic import trotter, walker  # noqa: E402

SHEETS = {
    "walker-front": (walker(60, 21), RenderOptions(size=(320, 320))),
    "walker-side-follow": (walker(60, 21), RenderOptions(size=(320, 320), azimuth=-90, follow=True)),
    "walker60-above": (walker(60, 60), RenderOptions(size=(320, 320), azimuth=-40, elevation=40, follow=True)),
    "trotter-side-follow": (trotter(60), RenderOptions(size=(320, 320), follow=True)),
    "walker-480-antialiased": (walker(60, 21), RenderOptions(azimuth=-30, elevation=20, follow=True,
                                                             antialias=True)),
}


def main(out_dir: str = "/tmp/mot-preview") -> None:
    os.makedirs(out_dir, exist_ok=True)
    for name, ((positions, parents, colors), options) in SHEETS.items():
        with FigureRenderer(positions, parents, colors, options=options) as renderer:
            frames = list(renderer.frames([0, 10, 20, 30, 40, 59] if options.size[0] < 480 else [25]))
        rows = [np.concatenate(frames[i:i + 3], axis=1) for i in range(0, len(frames), 3)]
        path = os.path.join(out_dir, f"{name}.png")
        iio.imwrite(path, np.concatenate(rows, axis=0))
        print(path)


if __name__ == "__main__":
    main(*sys.argv[1:])
