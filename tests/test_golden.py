"""Golden images: the bundled motions rendered and compared with tests/golden/.

Run ``pytest --update-golden`` to rewrite the set after a deliberate change
of the picture (look at old and new first): it writes each case as
``mot-preview check --update`` does, the view included, and a check draws
under that view. A failure writes expected, actual and diff PNGs under
test-results/golden/<case>/ and names it. The pictures depend on the
installed versions (Mesa, numpy, Pillow): use the lock's .venv.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from conftest import ROOT, run_cli, run_main
from preview.checks.compare import compare_sequences, verdict_lines, write_report
from preview.checks.golden import load_frames, load_meta, options_from_settings
from preview.mot.read import read_mot
from preview.posing.posed import PosedMotion
from preview.render.motion import figure_renderer
from preview.skeletons.loader import load_skeleton
from preview.view.options import RenderOptions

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


def render(motion, skeleton, times, options, pin=None):
    with figure_renderer(PosedMotion(motion, skeleton, times), skeleton, options, warn=None, pin=pin) as renderer:
        return list(renderer.frames())


def write_case(case: str, directory: Path) -> None:
    """The case's golden set in ``directory``, as ``--update-golden`` writes it: ``mot-preview check --update``."""
    skeleton_name, times = CASES[case]
    options = OPTIONS[skeleton_name]
    proc = run_main("check", ASSETS / "motions" / f"{case}.mot", "--skeleton",
                    ASSETS / "skeletons" / f"{skeleton_name}.json", "--golden", directory, "--update", "-q",
                    "--frames", ",".join(f"{t:g}" for t in times), "--size", "x".join(map(str, options.size)),
                    "--azimuth", options.azimuth, "--elevation", options.elevation)
    assert proc.returncode == 0, proc.stderr


def check_against_golden(case: str, motion, skeleton, report: Path | None = None) -> tuple[bool, str]:
    directory = GOLDEN / case
    meta = load_meta(str(directory))
    options = options_from_settings(meta["render"])
    times = [e["time"] for e in meta["frames"]]
    expected = load_frames(str(directory), meta)
    actual = render(motion, skeleton, times, options, pin=meta.get("view"))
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
    if update_golden:
        shutil.rmtree(GOLDEN / case, ignore_errors=True)
        write_case(case, GOLDEN / case)
        return
    passed, message = check_against_golden(case, motion, skeleton)
    assert passed, message


@pytest.mark.parametrize("case", CASES)
def test_update_golden_would_write_exactly_what_is_recorded(case, tmp_path, update_golden):
    """Not within tolerance: the same settings, view and joints, and every PNG pixel for pixel. What
    made the set (``renderer``, GL strings) is left out: the same pictures may come from another one."""
    if update_golden:
        pytest.skip("--update-golden rewrites the sets instead")
    write_case(case, tmp_path / case)
    recorded, fresh = GOLDEN / case, tmp_path / case
    assert sorted(p.name for p in fresh.iterdir()) == sorted(p.name for p in recorded.iterdir())
    old, new = (json.loads((d / "golden.json").read_text()) for d in (recorded, fresh))
    new.pop("renderer", None)
    old.pop("renderer", None)
    assert old.keys() == new.keys() and all(old[k] == new[k] for k in old), \
        f"{case}: golden.json would change in {[k for k in old.keys() | new.keys() if old.get(k) != new.get(k)]}"
    for entry in new["frames"]:
        a, b = (np.asarray(Image.open(d / entry["file"]).convert("RGB")) for d in (recorded, fresh))
        changed = int(np.count_nonzero((a != b).any(axis=2))) if a.shape == b.shape else -1
        assert changed == 0, f"{case}/{entry['file']}: {changed} pixels would change (-1: the size)"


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


@pytest.mark.slow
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
