"""The Python the manual shows runs as written: the front page's blocks, then docs/python-api.md's.

    README.md's ```python blocks (not a file's contents, ``# tests/….py``) ──joined──▶ a fresh interpreter
    docs/python-api.md's ```python blocks ──joined──▶ another, in a folder holding the files they name
        (walk.mot, rig.bvh, rig.glb, clip.bvh, creature.md, creature.dat) ──▶ their outputs and results checked here

The blocks are the promise: when this fails, the page (or the library it describes) is wrong. The other pages'
python blocks are compiled by tests/test_docs.py; the front page's pytest example is run by test_pytest_plugin.py.
"""

from __future__ import annotations

import json
import os
import re
import shutil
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


def python_blocks(text: str) -> list[str]:
    """The page's ```python blocks, in order, less those that show a file's contents (first line ``# path.py``)."""
    blocks = re.findall(r"^```python\n(.*?)^```$", text, flags=re.S | re.M)
    return [b for b in blocks if not re.match(r"# [\w./-]+\.py\n", b)]


def run_blocks(blocks: list[str], report: str, cwd) -> dict:
    """The blocks joined, then ``report`` (which prints one JSON line), in a fresh interpreter in ``cwd``."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.run([sys.executable, "-c", "\n".join(blocks) + "\nimport json as _json\n" + report],
                          capture_output=True, text=True, cwd=cwd, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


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


def test_the_front_page_blocks_run_as_written(tmp_path):
    blocks = python_blocks((ROOT / "README.md").read_text(encoding="utf-8"))
    assert len(blocks) >= 1, "README.md lost its Python example"
    (tmp_path / "assets" / "motions").mkdir(parents=True)
    shutil.copy(ROOT / "assets/motions/wolf_trot.mot", tmp_path / "assets/motions")
    got = run_blocks(blocks, "print(_json.dumps({'first': [first.bone, first.channel_name, first.family],"
                             " 'frames': again.frame_count, 'trot': trot.frame_count}))", tmp_path)
    assert got == {"first": [10, "rotation.z", "quantized"], "frames": 30, "trot": 25}


def test_a_file_shown_on_a_page_is_not_run_here():
    page = "```python\n# tests/test_x.py\ndef test_x(fixture): ...\n```\n\n```python\nx = 1\n```\n"
    assert python_blocks(page) == ["x = 1\n"]


@pytest.mark.slow
def test_the_python_api_page_runs_as_written(tmp_path):
    blocks = python_blocks((ROOT / "docs" / "python-api.md").read_text(encoding="utf-8"))
    assert len(blocks) >= 4, "docs/python-api.md lost its code blocks"
    (tmp_path / "walk.mot").write_bytes(walk_mot())
    (tmp_path / "rig.bvh").write_text(BVH)
    (tmp_path / "clip.bvh").write_text(BVH)
    z_up_centimetres(two_skin_rig()).save(str(tmp_path / "rig.glb"))
    for name in ("creature.md", "creature.dat"):
        shutil.copy(ROOT / "assets/game" / name, tmp_path / name)
    report = ("import os as _os\nprint(_json.dumps({'positions': list(positions.shape), 'frames': list(frames.shape),"
              " 'frames_dtype': str(frames.dtype), 'channels': list(channels.values.shape), 'rig': list(rig.names),"
              " 'encoded_map': encoded.index_map, 'encoded_frames': encoded.motion.frame_count,"
              " 'members': members[:2], 'model_bones': len(model.skeleton.names), 'skinned': list(skinned.shape),"
              " 'reason': list(reason), 'written': sorted(_os.path.relpath(p) for p in written),"
              " 'verdicts': list(verdicts), 'nod_lines': nodded.lines}))")
    got = run_blocks(blocks, report, tmp_path)

    times = np.arange(FRAMES)     # 30 frames a second of a 30 fps motion: every motion frame once
    assert got["positions"] == [len(times), 3, 3]          # Hips, Spine and Spine's End Site
    assert got["frames"] == [len(times), 320, 320, 3] and got["frames_dtype"] == "uint8"
    assert got["channels"][0] == FRAMES
    assert got["rig"] == ["pet_root", "pet_tail"]
    assert set(got["encoded_map"]) == {"Hips", "Spine"} and got["encoded_frames"] == 3
    assert got["members"] == [[0, "MD", "0000.md"], [1, "MOT", "0001.mot"]]
    assert got["model_bones"] == 21 and got["skinned"] == [320, 320, 3]
    assert got["reason"][:2] == ["<bytes>", "byte 16"]
    assert got["written"] == [os.path.join("golden", "walk", name)
                              for name in ("frame_0000.png", "frame_0001.png", "frame_0002.png", "golden.json")]
    assert got["verdicts"] == ["ok", "3/3 frames within tolerance", "FAIL"]      # another motion fails the set
    assert any("frame" in line for line in got["nod_lines"][1:-1]) and (tmp_path / "nod-report").is_dir()
    for name in ("walk.mp4", "walk.glb", "nod.mot"):
        assert (tmp_path / name).stat().st_size > 0, name
