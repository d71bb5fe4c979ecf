"""The README's "Python API" code runs as written.

    README.md "## Python API" ```python blocks ──joined──▶ one fresh interpreter, in a folder holding the
    files they name (walk.mot, rig.bvh, rig.glb, clip.bvh) ──▶ its outputs and a few results checked here

The blocks are the promise: when this fails, the README (or the library it describes) is wrong.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT
from preview.mot.motion import Curve, Motion
from preview.mot.write import write_mot
from support.rigs import two_skin_rig

FRAMES = 12

# Joints Hips and Spine, as a motion-capture tool writes them (centimetres, Y up); the motion turns Spine.
BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 90 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 20 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 30 0
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.0333333
0 90 0 0 0 0 0 0 0
0 91 2 0 5 0 10 0 0
0 92 4 0 10 0 20 0 0
"""


def python_api_blocks(text: str) -> list[str]:
    """The ```python blocks between "## Python API" and the next "## " heading, in order."""
    section = text.split("\n## Python API\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"^```python\n(.*?)^```$", section, flags=re.S | re.M)


def walk_mot() -> bytes:
    """A looping motion on .mot indices -1 (bobbing up and down) and 0 (turning about X)."""
    frames = [0, FRAMES // 2, FRAMES - 1]
    return write_mot(Motion(FRAMES, True, [
        Curve.make(-1, "full", "position.y", frames, [0.0, 0.05, 0.0]),
        Curve.make(0, "full", "rotation.x", frames, [0.0, 0.4, 0.0])]))


def z_up_centimetres(gltf):
    """``gltf`` (Y up, metres, translations and uniform scales only) as a Z-up tool in centimetres writes
    it: each translation (x, y, z) becomes 100 · (x, −z, y)."""
    for node in gltf.nodes:
        if node.translation is not None:
            x, y, z = node.translation
            node.translation = [100.0 * x, -100.0 * z, 100.0 * y]
    return gltf


@pytest.mark.slow
def test_python_api_blocks_run_as_written(tmp_path):
    blocks = python_api_blocks((ROOT / "README.md").read_text(encoding="utf-8"))
    assert len(blocks) >= 2, "README.md's Python API section lost its code blocks"
    (tmp_path / "walk.mot").write_bytes(walk_mot())
    (tmp_path / "rig.bvh").write_text(BVH)
    (tmp_path / "clip.bvh").write_text(BVH)
    z_up_centimetres(two_skin_rig()).save(str(tmp_path / "rig.glb"))
    report = ("\nimport json as _json\n"
              "print(_json.dumps({'positions': list(positions.shape), 'first': list(first.shape),"
              " 'first_dtype': str(first.dtype), 'frames': list(frames.shape), 'rig': list(rig.names),"
              " 'encoded_map': encoded.index_map, 'encoded_frames': encoded.motion.frame_count}))\n")
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.run([sys.executable, "-c", "\n".join(blocks) + report], capture_output=True, text=True,
                          cwd=tmp_path, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout.strip().splitlines()[-1])

    times = np.arange(FRAMES)     # 30 frames a second of a 30 fps motion: every motion frame once
    assert got["positions"] == [len(times), 3, 3]          # Hips, Spine and Spine's End Site
    assert got["frames"] == [len(times), 320, 320, 3]
    assert got["first"] == [320, 320, 3] and got["first_dtype"] == "uint8"
    assert got["rig"] == ["pet_root", "pet_tail"]
    assert set(got["encoded_map"]) == {"Hips", "Spine"} and got["encoded_frames"] == 3
    for name in ("walk.mp4", "walk.glb"):
        assert (tmp_path / name).stat().st_size > 0, name
