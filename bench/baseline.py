"""The straightforward way, for the benchmark: one pyrender node per joint and bone, imageio defaults.

    python bench/baseline.py anim.mot bones.json out.gif|out.mp4|out.webp|outdir/|sheet.png [SIZE] [SHEET_N]

Decodes and poses with the project's code (so both sides draw the same
poses), renders every frame with ``NodeRenderer`` (stock pyrender offscreen
renderer, shader-cache mend applied where needed), keeps the frames in a list and writes
them with imageio: ``imwrite(out.gif, frames, duration=…, loop=0)``, the
same for ``.webp``, ``imwrite(out.mp4, frames, fps=30)``, or one ``imwrite``
per PNG. A ``.png`` with SHEET_N renders those N frames only and pastes them
into a grid with Pillow.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import imageio.v3 as iio  # noqa: E402
import numpy as np  # noqa: E402

from bench.node_renderer import NodeRenderer  # noqa: E402
from preview.mot.read import read_mot  # noqa: E402
from preview.posing.posed import pose_motion  # noqa: E402
from preview.render.motion import drawn_figure  # noqa: E402
from preview.skeletons.loader import load_skeleton  # noqa: E402
from preview.view.options import RenderOptions  # noqa: E402


def main(argv) -> int:
    motion_path, skeleton_path, out = argv[:3]
    size = int(argv[3]) if len(argv) > 3 else 480
    motion, skeleton = read_mot(motion_path), load_skeleton(skeleton_path)
    positions = pose_motion(motion, skeleton, warn=None)
    sheet = int(argv[4]) if len(argv) > 4 else None
    with NodeRenderer(*drawn_figure(positions, skeleton), RenderOptions(size=(size, size), shadow=False)) as r:
        shown = np.linspace(0, r.frame_count - 1, sheet).round().astype(int) if sheet else range(r.frame_count)
        frames = [r.render(i) for i in shown]
    if sheet:
        from PIL import Image
        columns = int(np.ceil(np.sqrt(sheet)))
        grid = Image.new("RGB", (columns * size, int(np.ceil(sheet / columns)) * size), (255, 255, 255))
        for k, frame in enumerate(frames):
            grid.paste(Image.fromarray(frame), ((k % columns) * size, (k // columns) * size))
        grid.save(out)
    elif out.endswith(".mp4"):
        iio.imwrite(out, np.stack(frames), fps=30)
    elif out.endswith("/"):
        os.makedirs(out, exist_ok=True)
        for i, frame in enumerate(frames):
            iio.imwrite(os.path.join(out, f"frame_{i:04d}.png"), frame)
    else:
        iio.imwrite(out, np.stack(frames), duration=1000 / 30, loop=0 if motion.loop else None)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
