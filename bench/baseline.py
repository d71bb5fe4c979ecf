"""The straightforward way, for the benchmark: one pyrender node per joint and bone, imageio defaults.

    python bench/baseline.py anim.mot bones.json out.gif|outdir/ [SIZE]

Decodes and poses with the project's code (so both sides draw the same
poses), renders every frame with ``NodeRenderer`` (stock pyrender offscreen
renderer, shader-cache fix applied), keeps the frames in a list and writes
them with imageio: ``imwrite(out.gif, frames, duration=…, loop=0)`` or one
``imwrite`` per PNG.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import imageio.v3 as iio  # noqa: E402
import numpy as np  # noqa: E402

from preview.mot import read_mot  # noqa: E402
from preview.pipeline import drawn_figure, pose_motion  # noqa: E402
from preview.render import NodeRenderer, RenderOptions  # noqa: E402
from preview.skeleton import load_skeleton  # noqa: E402


def main(argv) -> int:
    motion_path, skeleton_path, out = argv[:3]
    size = int(argv[3]) if len(argv) > 3 else 480
    motion, skeleton = read_mot(motion_path), load_skeleton(skeleton_path)
    positions = pose_motion(motion, skeleton, warn=None)
    with NodeRenderer(*drawn_figure(positions, skeleton), RenderOptions(size=(size, size), shadow=False)) as r:
        frames = [r.render(i) for i in range(r.frame_count)]
    if out.endswith("/"):
        os.makedirs(out, exist_ok=True)
        for i, frame in enumerate(frames):
            iio.imwrite(os.path.join(out, f"frame_{i:04d}.png"), frame)
    else:
        iio.imwrite(out, np.stack(frames), duration=1000 / 30, loop=0 if motion.loop else None)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
