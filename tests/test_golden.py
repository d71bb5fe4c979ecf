"""Golden images: the bundled motions rendered and compared with tests/golden/.

Run ``pytest --update-golden`` to rewrite the set after a deliberate change
of the picture (look at old and new first). A failure writes expected,
actual and diff PNGs under test-results/golden/<case>/ and names it.
"""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, run_cli, run_main
from preview.compare import compare_sequences, verdict_lines, write_report
from preview.golden import load_frames, load_meta, options_from_settings, save_golden
from preview.mot import read_mot
from preview.pipeline import render_motion
from preview.render import RenderOptions
from preview.skeleton import load_skeleton

GOLDEN = ROOT / "tests" / "golden"
RESULTS = ROOT / "test-results" / "golden"
ASSETS = ROOT / "assets"

# One motion per curve family for each skeleton, three frames each (a held
# pose has one). The humanoid is seen from three-quarters to test the camera
# options too.
CASES = {
    "wolf_trot": ("wolf", [0, 6, 12]),         # quantized
    "wolf_idle": ("wolf", [0, 40, 60]),        # semi-precision
    "wolf_pounce": ("wolf", [0, 22, 34]),      # full precision, root motion
    "wolf_alert": ("wolf", [0]),               # single pose
    "humanoid_walk": ("humanoid", [0, 8, 16]),
    "humanoid_idle": ("humanoid", [0, 15, 45]),
    "humanoid_jump": ("humanoid", [0, 24, 36]),
    "humanoid_wave": ("humanoid", [0]),
}
OPTIONS = {
    "wolf": RenderOptions(size=(160, 160)),
    "humanoid": RenderOptions(size=(160, 160), azimuth=30.0, elevation=10.0),
}


def render(motion, skeleton, times, options):
    return list(render_motion(motion, skeleton, times, options, warn=None))


def check_against_golden(case: str, motion, skeleton, report: Path | None = None) -> tuple[bool, str]:
    directory = GOLDEN / case
    meta = load_meta(str(directory))
    options = options_from_settings(meta["render"])
    times = [e["time"] for e in meta["frames"]]
    expected = load_frames(str(directory), meta)
    actual = render(motion, skeleton, times, options)
    comparison = compare_sequences(expected, actual)
    report = report or RESULTS / case
    if not comparison.passed:
        write_report(comparison, expected, actual, str(report), [f"{t:g}" for t in times])
    return comparison.passed, "\n".join(verdict_lines(comparison)) + f"\ndiffs in {report}"


def load_case(case):
    skeleton_name, _ = CASES[case]
    return read_mot(ASSETS / "motions" / f"{case}.mot"), load_skeleton(ASSETS / "skeletons" / f"{skeleton_name}.json")


@pytest.mark.parametrize("case", CASES)
def test_bundled_motion_matches_golden(case, update_golden):
    motion, skeleton = load_case(case)
    skeleton_name, times = CASES[case]
    if update_golden:
        options = OPTIONS[skeleton_name]
        shutil.rmtree(GOLDEN / case, ignore_errors=True)
        save_golden(str(GOLDEN / case), render(motion, skeleton, times, options), times, options,
                    motion=f"{case}.mot", skeleton=f"{skeleton_name}.json")
        return
    passed, message = check_against_golden(case, motion, skeleton)
    assert passed, message


def test_a_bone_rotated_a_few_degrees_fails(tmp_path):
    motion, skeleton = load_case("wolf_trot")
    leg = skeleton.indices[skeleton.names.index("front_upper_l")]
    (curve,) = [c for c in motion.curves if c.bone == leg and c.channel_name == "rotation.z"]
    curve.values = curve.values + np.radians(3)
    passed, message = check_against_golden("wolf_trot", motion, skeleton, tmp_path)
    assert not passed
    assert message.count("FAIL frame") == 3
    assert (tmp_path / "frame_0_diff.png").exists() and (tmp_path / "summary.json").exists()


def test_one_joint_colour_changed_fails(tmp_path):
    motion, skeleton = load_case("humanoid_walk")
    colors = np.array(skeleton.colors)
    colors[skeleton.names.index("head")] = (0.0, 0.62, 0.45)  # grey head turned green
    recoloured = dataclasses.replace(skeleton, colors=colors)
    passed, message = check_against_golden("humanoid_walk", motion, recoloured, tmp_path)
    assert not passed, message


def test_rerendering_the_same_input_passes():
    motion, skeleton = load_case("wolf_pounce")
    assert check_against_golden("wolf_pounce", motion, skeleton)[0]
    assert check_against_golden("wolf_pounce", motion, skeleton)[0]


def test_renders_are_identical_in_one_process_and_across_processes(tmp_path):
    motion, skeleton = load_case("humanoid_jump")
    options = RenderOptions(size=(96, 96))
    first = render(motion, skeleton, [0, 30], options)
    second = render(motion, skeleton, [0, 30], options)
    assert all(np.array_equal(a, b) for a, b in zip(first, second))
    out = []
    for k, run in enumerate((run_cli, run_main)):       # another process, then this one again
        directory = tmp_path / f"p{k}"
        proc = run(ASSETS / "motions/humanoid_jump.mot", "--skeleton", ASSETS / "skeletons/humanoid.json",
                   "-o", f"{directory}/", "--size", "96x96", "--end", "30", "--speed", "30", "-q")
        assert proc.returncode == 0, proc.stderr
        out.append([(directory / f"frame_{i:04d}.png").read_bytes() for i in (0, 1)])
    assert out[0] == out[1]
    from PIL import Image
    assert np.array_equal(np.asarray(Image.open(tmp_path / "p0" / "frame_0001.png")), first[1])


def test_golden_sets_record_their_settings():
    for case, (skeleton_name, times) in CASES.items():
        meta = load_meta(str(GOLDEN / case))
        assert [e["time"] for e in meta["frames"]] == times
        assert meta["render"]["size"] == list(OPTIONS[skeleton_name].size)
        assert Path(GOLDEN / case / meta["frames"][0]["file"]).exists()


def test_a_golden_set_without_the_antialias_key_is_checked_without_antialiasing():
    settings = {"size": [160, 160], "azimuth": 0.0}
    assert options_from_settings(settings).antialias == "none"        # made before antialiasing existed
    assert options_from_settings({**settings, "antialias": "fxaa"}).antialias == "fxaa"
    assert options_from_settings({**settings, "antialias": False}).antialias is False
    assert RenderOptions().antialias == "fxaa"                          # what a new set records
