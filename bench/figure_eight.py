"""A long travelling motion to look at: an 8.5 s figure-eight walk for the bundled humanoid.

    python bench/figure_eight.py eight.mot
    mot-preview eight.mot --skeleton assets/skeletons/humanoid.json --sheet 12 --azimuth 90 -o eight.png

The bundled walk's gait (``assets/build.py``), repeated for eight strides,
while the hips follow a lemniscate of Gerono 4.4 m wide (about 13 m of
path) and turn to face the way they go; written with
:func:`preview.mot.write.write_mot`. The default camera follows it.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "assets"))

import build  # noqa: E402  (assets/build.py: the bundled motions' tables and helpers)

from preview.mot.write import write_mot  # noqa: E402
from preview.skeletons.loader import load_skeleton  # noqa: E402

STRIDES = 8
LOBE = 2.2          # metres from the crossing to each lobe's far end


def figure_eight() -> dict:
    """The motion as a table for :func:`build.build`: bone → channel → keys (degrees, metres)."""
    stride, frames = build.WALK, build.WALK * STRIDES
    curves = {k: dict(v) for k, v in build.ARMS_DOWN.items()}
    for side, phase in (("l", 0.0), ("r", 0.5)):
        knee = build.cycle(stride, 28, phase + 0.3, repeat=STRIDES)
        curves[f"{side}_upper_leg"] = {"rotation.x": build.cycle(stride, -28, phase, repeat=STRIDES)}
        curves[f"{side}_lower_leg"] = {"rotation.x": [(f, max(0.0, v) * 2.2) for f, v in knee]}
        curves[f"{side}_foot"] = {"rotation.x": build.cycle(stride, 12, phase + 0.1, repeat=STRIDES)}
        curves[f"{side}_upper_arm"]["rotation.y"] = build.cycle(stride, 22 if side == "l" else -22, phase + 0.5,
                                                                repeat=STRIDES)
        curves[f"{side}_lower_arm"] = {"rotation.y": [(0, -15 if side == "l" else 15)]}
    keys = np.arange(0, frames + 1, 4)
    s = 2.0 * math.pi * keys / frames
    x, z = LOBE * np.sin(s), LOBE * np.sin(s) * np.cos(s)
    heading = np.degrees(np.unwrap(np.arctan2(LOBE * np.cos(s), LOBE * np.cos(2.0 * s))))
    curves["hips"] = {"position.y": build.cycle(stride // 2, 0.03, 0.25, keys=4, repeat=2 * STRIDES),
                      "position.x": list(zip(keys.tolist(), x.tolist())),
                      "position.z": list(zip(keys.tolist(), z.tolist())),
                      "rotation.y": list(zip(keys.tolist(), heading.tolist()))}
    curves["chest"] = {"rotation.y": build.cycle(stride, -9, repeat=STRIDES)}
    return {"name": "figure_eight", "skeleton": "humanoid", "frames": frames + 1, "loop": False,
            "family": "full", "curves": curves}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("output", help="the .mot to write")
    args = ap.parse_args(argv)
    skeleton = load_skeleton(ROOT / "assets" / "skeletons" / "humanoid.json")
    Path(args.output).write_bytes(write_mot(build.build(figure_eight(), skeleton)))
    print(f"wrote {args.output}: {build.WALK * STRIDES + 1} frames", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
