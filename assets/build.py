"""Build the bundled sample motions in assets/motions/ from the keyframe tables below.

    python assets/build.py        (or ./tasks assets)

Each motion is a table: bone name → channel → keys ``(frame, value)``.
Angles are in degrees here (stored as radians); positions are offsets from
the skeleton's rest translation in metres (the file stores the absolute
value, which replaces the rest value); scales are factors. Tangents are made
smooth (Catmull–Rom, wrapping around for loops) and converted to the format's
per-unit-t convention. Every motion uses one curve family for its animated
curves and single-pose curves for bones that only hold a pose, so the set
covers all four families for both skeletons.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from preview.mot.layout import CHANNEL_NAMES  # noqa: E402
from preview.mot.motion import Curve, Motion  # noqa: E402
from preview.mot.write import write_mot  # noqa: E402
from preview.skeletons.loader import load_skeleton  # noqa: E402


def smooth_tangents(frames, values, loop: bool):
    """Catmull–Rom slopes per frame, turned into (incoming, outgoing) tangents per unit t."""
    f = np.asarray(frames, dtype=float)
    v = np.asarray(values, dtype=float)
    n = len(f)
    if n == 1:
        return np.zeros(1), np.zeros(1)
    slope = np.empty(n)
    for k in range(n):
        if 0 < k < n - 1:
            slope[k] = (v[k + 1] - v[k - 1]) / (f[k + 1] - f[k - 1])
        elif loop and n > 2:
            # The first and last keys are the same pose one cycle apart.
            slope[k] = (v[1] - v[-2]) / ((f[1] - f[0]) + (f[-1] - f[-2]))
        else:
            slope[k] = 0.0  # ease in/out at the ends of a one-shot
    span_in = np.diff(f, prepend=f[0] - (f[1] - f[0]))
    span_out = np.diff(f, append=f[-1] + (f[-1] - f[-2]))
    return slope * span_in, slope * span_out


def build(definition: dict, skeleton) -> Motion:
    loop = definition["loop"]
    curves = []
    for bone_name, channels in definition["curves"].items():
        b = skeleton.names.index(bone_name)
        index = int(skeleton.indices[b])
        for channel_name, keys in channels.items():
            channel = CHANNEL_NAMES.index(channel_name)
            frames = [k[0] for k in keys]
            values = np.array([k[1] for k in keys], dtype=float)
            if channel < 3:
                values = values + skeleton.rest[b, channel]
            elif channel < 6:
                values = np.radians(values)
            family = "single" if len(keys) == 1 and frames[0] == 0 else definition["family"]
            if family == "single":
                curves.append(Curve.make(index, "single", channel, [0], values[:1]))
                continue
            t_in, t_out = smooth_tangents(frames, values, loop)
            curves.append(Curve.make(index, family, channel, frames, values, t_in, t_out))
    return Motion(definition["frames"], loop, curves)


def cycle(period: int, amplitude: float, phase: float = 0.0, offset: float = 0.0, keys: int = 8,
          repeat: int = 1):
    """Keys of ``repeat`` sine cycles of ``period`` frames, first and last equal (for loops). ``phase`` in cycles."""
    return [(round(period * i / keys), offset + amplitude * math.sin(2 * math.pi * (i / keys + phase)))
            for i in range(keys * repeat + 1)]


# --------------------------------------------------------------------------
# The wolf faces +X with Y up: rotation.z swings a leg forward (+) and back (−).

TROT = 24  # frames per stride: 0.8 s


def wolf_trot():
    legs = {}
    # Diagonal pairs move together: front-left with hind-right.
    for leg, phase in (("front_upper_l", 0.0), ("hind_upper_r", 0.0), ("front_upper_r", 0.5), ("hind_upper_l", 0.5)):
        legs[leg] = {"rotation.z": cycle(TROT, 24, phase)}
        lower = leg.replace("upper", "lower")
        bend = -1 if leg.startswith("front") else 1
        # The lower leg folds while the leg swings forward (second half of its sine), and is straight in stance.
        legs[lower] = {"rotation.z": [(f, bend * max(0.0, -v) * 1.6) for f, v in cycle(TROT, 24, phase + 0.25)]}
    return {
        "name": "wolf_trot", "skeleton": "wolf", "frames": TROT + 1, "loop": True, "family": "quantized",
        "curves": {
            **legs,
            "pelvis": {"position.y": cycle(TROT // 2, 0.025, 0.25, keys=4, repeat=2),
                       "rotation.z": cycle(TROT, 3)},
            "chest": {"rotation.z": cycle(TROT, -3)},
            "head": {"rotation.z": cycle(TROT // 2, 4, keys=4, repeat=2)},
            "tail1": {"rotation.z": [(0, 20)], "rotation.y": cycle(TROT, 15)},
            "tail2": {"rotation.y": cycle(TROT, 15, -0.15)},
        },
    }


def wolf_idle():
    period = 90  # 3 s
    return {
        "name": "wolf_idle", "skeleton": "wolf", "frames": period + 1, "loop": True, "family": "semi",
        "curves": {
            "chest": {"scale.y": cycle(period // 2, 0.04, offset=1.0, keys=4, repeat=2),
                      "scale.z": cycle(period // 2, 0.04, offset=1.0, keys=4, repeat=2)},
            "neck": {"rotation.y": [(0, 0), (20, 0), (35, 30), (55, 30), (70, -20), (85, 0), (90, 0)],
                     "rotation.z": [(0, 5), (35, 15), (55, 15), (90, 5)]},
            "head": {"rotation.z": [(0, 0), (40, -10), (60, -10), (90, 0)]},
            "jaw": {"rotation.z": [(0, 0), (40, 0), (48, -20), (56, 0), (90, 0)]},
            "tail1": {"rotation.z": [(0, 10)], "rotation.y": cycle(period // 3, 25, keys=6, repeat=3)},
            "pelvis": {"position.y": [(0, 0), (45, -0.01), (90, 0)]},
        },
    }


def wolf_pounce():
    # A one-shot leap forward with root motion: crouch, spring, fly, land, recover.
    return {
        "name": "wolf_pounce", "skeleton": "wolf", "frames": 61, "loop": False, "family": "full",
        "curves": {
            "root": {"position.x": [(0, 0), (14, 0), (22, 0.5), (34, 1.5), (40, 1.7), (60, 1.75)],
                     "position.y": [(0, 0), (14, 0), (22, 0.25), (28, 0.4), (34, 0.1), (40, 0), (60, 0)]},
            "pelvis": {"position.y": [(0, 0), (14, -0.15), (20, 0.02), (36, 0.02), (42, -0.12), (60, 0)],
                       "rotation.z": [(0, 0), (14, -8), (22, 18), (32, -5), (40, -12), (52, 0), (60, 0)]},
            "neck": {"rotation.z": [(0, 0), (14, -15), (24, 10), (40, -10), (60, 0)]},
            "front_upper_l": {"rotation.z": [(0, 0), (14, -20), (22, 60), (34, 45), (40, 0), (60, 0)]},
            "front_upper_r": {"rotation.z": [(0, 0), (14, -15), (22, 55), (34, 40), (40, 0), (60, 0)]},
            "front_lower_l": {"rotation.z": [(0, 0), (14, -40), (22, 0), (40, 0), (60, 0)]},
            "front_lower_r": {"rotation.z": [(0, 0), (14, -35), (22, 0), (40, 0), (60, 0)]},
            "hind_upper_l": {"rotation.z": [(0, 0), (14, 35), (22, -50), (34, 20), (42, 25), (60, 0)]},
            "hind_upper_r": {"rotation.z": [(0, 0), (14, 30), (22, -45), (34, 20), (42, 25), (60, 0)]},
            "hind_lower_l": {"rotation.z": [(0, 0), (14, 40), (22, 0), (42, 30), (60, 0)]},
            "hind_lower_r": {"rotation.z": [(0, 0), (14, 40), (22, 0), (42, 30), (60, 0)]},
            "tail1": {"rotation.z": [(0, 10), (22, 40), (40, 15), (60, 10)]},
        },
    }


def wolf_alert():
    # A held pose in single-pose curves only: head up, tail raised, a front paw lifted.
    return {
        "name": "wolf_alert", "skeleton": "wolf", "frames": 1, "loop": False, "family": "single",
        "curves": {
            "neck": {"rotation.z": [(0, 25)]}, "head": {"rotation.z": [(0, -20)], "rotation.y": [(0, 15)]},
            "tail1": {"rotation.z": [(0, 50)]}, "tail2": {"rotation.z": [(0, -20)]},
            "front_upper_r": {"rotation.z": [(0, 40)]}, "front_lower_r": {"rotation.z": [(0, -80)]},
            "pelvis": {"rotation.z": [(0, 4)]},
        },
    }


# --------------------------------------------------------------------------
# The humanoid faces +Z in a T-pose: arms come down with rotation.z on the
# upper arms (−75° left, +75° right); rotation.x swings a leg (− forward);
# rotation.y swings a lowered arm (− forward).

ARMS_DOWN = {"l_upper_arm": {"rotation.z": [(0, -75)]}, "r_upper_arm": {"rotation.z": [(0, 75)]}}
WALK = 32  # frames per stride


def humanoid_walk():
    curves = {k: dict(v) for k, v in ARMS_DOWN.items()}
    for side, phase in (("l", 0.0), ("r", 0.5)):
        curves[f"{side}_upper_leg"] = {"rotation.x": cycle(WALK, -28, phase)}
        curves[f"{side}_lower_leg"] = {"rotation.x": [(f, max(0.0, v) * 2.2) for f, v in cycle(WALK, 28, phase + 0.3)]}
        curves[f"{side}_foot"] = {"rotation.x": cycle(WALK, 12, phase + 0.1)}
        # Arms swing against the leg of the same side.
        curves[f"{side}_upper_arm"]["rotation.y"] = cycle(WALK, 22 if side == "l" else -22, phase + 0.5)
        curves[f"{side}_lower_arm"] = {"rotation.y": [(0, -15 if side == "l" else 15)]}
    curves["hips"] = {"position.y": cycle(WALK // 2, 0.03, 0.25, keys=4, repeat=2),
                      "rotation.y": cycle(WALK, 6)}
    curves["chest"] = {"rotation.y": cycle(WALK, -9)}
    return {"name": "humanoid_walk", "skeleton": "humanoid", "frames": WALK + 1, "loop": True,
            "family": "quantized", "curves": curves}


def humanoid_idle():
    period = 60
    curves = {k: dict(v) for k, v in ARMS_DOWN.items()}
    curves["hips"] = {"position.x": cycle(period, 0.03), "rotation.z": cycle(period, 3)}
    curves["chest"] = {"scale.x": cycle(period // 2, 0.025, offset=1.0, keys=4, repeat=2),
                       "rotation.z": cycle(period, -4)}
    curves["head"] = {"rotation.y": [(0, 0), (15, 25), (30, 25), (45, -10), (60, 0)]}
    curves["l_upper_arm"]["rotation.y"] = cycle(period, 5)
    curves["r_upper_arm"]["rotation.y"] = cycle(period, -5)
    return {"name": "humanoid_idle", "skeleton": "humanoid", "frames": period + 1, "loop": True,
            "family": "semi", "curves": curves}


def humanoid_jump():
    # A standing long jump toward +X (the hips turn the body to face +X), with root motion.
    return {
        "name": "humanoid_jump", "skeleton": "humanoid", "frames": 71, "loop": False, "family": "full",
        "curves": {
            "hips": {"rotation.y": [(0, 90)],
                     "position.x": [(0, 0), (16, -0.05), (24, 0.3), (36, 1.1), (44, 1.35), (70, 1.4)],
                     "position.y": [(0, 0), (16, -0.3), (24, 0.05), (30, 0.35), (38, 0.1), (44, -0.25), (70, 0)]},
            "chest": {"rotation.x": [(0, 0), (16, 30), (24, -5), (36, 10), (44, 35), (70, 0)]},
            "l_upper_leg": {"rotation.x": [(0, 0), (16, -70), (24, 5), (34, -80), (44, -75), (70, 0)]},
            "r_upper_leg": {"rotation.x": [(0, 0), (16, -70), (24, 5), (34, -80), (44, -75), (70, 0)]},
            "l_lower_leg": {"rotation.x": [(0, 0), (16, 110), (24, 0), (34, 60), (44, 110), (70, 0)]},
            "r_lower_leg": {"rotation.x": [(0, 0), (16, 110), (24, 0), (34, 60), (44, 110), (70, 0)]},
            "l_upper_arm": {"rotation.z": [(0, -75)],
                            "rotation.y": [(0, 0), (16, 50), (24, -120), (36, -60), (44, -30), (70, 0)]},
            "r_upper_arm": {"rotation.z": [(0, 75)],
                            "rotation.y": [(0, 0), (16, -50), (24, 120), (36, 60), (44, 30), (70, 0)]},
        },
    }


def humanoid_wave():
    # A held pose in single-pose curves only: right arm raised, head tilted.
    return {
        "name": "humanoid_wave", "skeleton": "humanoid", "frames": 1, "loop": False, "family": "single",
        "curves": {
            "l_upper_arm": {"rotation.z": [(0, -75)]},
            "r_upper_arm": {"rotation.z": [(0, -30)]}, "r_lower_arm": {"rotation.z": [(0, -80)]},
            "head": {"rotation.z": [(0, 10)]}, "hips": {"position.x": [(0, 0.05)]},
        },
    }


MOTIONS = (wolf_trot, wolf_idle, wolf_pounce, wolf_alert, humanoid_walk, humanoid_idle, humanoid_jump,
           humanoid_wave)


def main() -> int:
    out = HERE / "motions"
    out.mkdir(exist_ok=True)
    for make in MOTIONS:
        definition = make()
        skeleton = load_skeleton(HERE / "skeletons" / f"{definition['skeleton']}.json")
        data = write_mot(build(definition, skeleton))
        path = out / f"{definition['name']}.mot"
        path.write_bytes(data)
        print(f"{path.relative_to(HERE.parent)}: {len(data)} bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
