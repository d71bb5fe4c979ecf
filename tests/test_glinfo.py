"""Golden sets record their renderer; a check elsewhere says so; --golden-per-renderer keeps one set each."""

from __future__ import annotations

import json

from conftest import ROOT, run_main
from preview.checks.glinfo import gl_info, parse_gl_strings, renderer_key, renderer_note

MOTION = ROOT / "assets/motions/wolf_idle.mot"
WOLF = ROOT / "assets/skeletons/wolf.json"
UPDATE = ["--update", "--frames", "0", "--size", "32x32"]
NVIDIA = parse_gl_strings("NVIDIA Corporation", "NVIDIA H100 80GB HBM3/PCIe/SSE2", "4.6.0 NVIDIA 550.54.15")


def test_gl_strings_and_keys():
    mesa = parse_gl_strings("Mesa/X.org", "llvmpipe (LLVM 15.0.6, 256 bits)", "4.5 (Core Profile) Mesa 22.3.6")
    assert mesa["mesa"] == "22.3.6" and NVIDIA["mesa"] is None
    assert parse_gl_strings("Intel", "Mesa Intel(R) UHD", "4.6 (Compatibility Profile) Mesa 23.2.1-1ubuntu3")[
        "mesa"] == "23.2.1-1ubuntu3"
    assert renderer_key(mesa) == "llvmpipe"
    assert renderer_key(NVIDIA) == "nvidia-h100-80gb-hbm3-pcie-sse2"
    assert renderer_key({"renderer": "()"}) == "unknown"
    assert renderer_note(None, mesa) is None and renderer_note(mesa, dict(mesa)) is None
    assert "another renderer" in renderer_note(NVIDIA, mesa)
    newer = {**mesa, "version": "4.5 (Core Profile) Mesa 24.2.8", "renderer": "llvmpipe (LLVM 19.1.7, 256 bits)"}
    assert "Mesa 24.2.8" in renderer_note(newer, mesa) and "another renderer" not in renderer_note(newer, mesa)


def test_this_machine_reports_its_renderer():
    info = gl_info("osmesa")
    assert info["vendor"] and info["renderer"] and info["version"]
    assert gl_info("osmesa") == info                        # asked once, then remembered


def test_golden_json_records_the_renderer_and_another_one_is_named_in_the_verdict(tmp_path):
    golden = tmp_path / "golden"
    assert run_main("check", MOTION, "--skeleton", WOLF, "--golden", golden, *UPDATE).returncode == 0
    meta = json.loads((golden / "golden.json").read_text())
    assert meta["renderer"] == gl_info("osmesa")
    same = run_main("check", MOTION, "--skeleton", WOLF, "--golden", golden, "--report", tmp_path / "r")
    assert same.returncode == 0 and "note" not in same.stdout
    meta["renderer"] = NVIDIA
    (golden / "golden.json").write_text(json.dumps(meta))
    other = run_main("check", MOTION, "--skeleton", WOLF, "--golden", golden, "--report", tmp_path / "r")
    assert other.returncode == 0                             # the pictures still match; the verdict says more
    assert "note: the golden set was made by another renderer (NVIDIA Corporation: NVIDIA H100" in other.stdout
    assert other.stdout.splitlines()[-1].endswith("match: 1/1 frames within tolerance")
    run = json.loads((tmp_path / "r" / "report.json").read_text())
    assert "another renderer" in run["motions"][0]["text"]


def test_one_golden_set_per_renderer(tmp_path):
    golden = tmp_path / "golden"
    here = renderer_key(gl_info("osmesa"))
    args = [MOTION, "--skeleton", WOLF, "--golden", golden, "--golden-per-renderer"]
    update = run_main("check", *args, *UPDATE)
    assert update.returncode == 0 and f"updated golden set {golden / here}" in update.stdout
    assert [p.name for p in golden.iterdir()] == [here]
    assert run_main("check", *args, "--report", tmp_path / "r").returncode == 0
    # Another renderer's set beside it is left alone, and only that one is no set for this machine.
    (golden / here).rename(golden / "nvidia-h100")
    proc = run_main("check", *args, "--report", tmp_path / "r")
    assert proc.returncode == 2
    assert f"no golden set for this machine's renderer ({here}) here; sets for: nvidia-h100" in proc.stderr
    plain = tmp_path / "plain"
    assert run_main("check", MOTION, "--skeleton", WOLF, "--golden", plain, *UPDATE).returncode == 0
    proc = run_main("check", MOTION, "--skeleton", WOLF, "--golden", plain, "--golden-per-renderer")
    assert proc.returncode == 2 and "sets for: none" in proc.stderr and "leave out --golden-per-renderer" in proc.stderr


def test_per_renderer_sets_in_a_batch(tmp_path):
    alert = ROOT / "assets/motions/wolf_alert.mot"
    golden = tmp_path / "golden"
    here = renderer_key(gl_info("osmesa"))
    args = [MOTION, alert, "--skeleton", WOLF, "--golden", golden, "--golden-per-renderer"]
    assert run_main("check", *args, *UPDATE).returncode == 0
    assert (golden / "wolf_idle" / here / "golden.json").is_file()
    assert (golden / "wolf_alert" / here / "golden.json").is_file()
    assert run_main("check", *args, "--report", tmp_path / "r").returncode == 0
