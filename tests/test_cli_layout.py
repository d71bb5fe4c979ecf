"""preview.cli as a package: parser defaults that cannot drift from the library's, the warning handler
main installs for a command and removes after it, batch jobs whose warnings name their motion."""

from __future__ import annotations

import dataclasses
import logging

from conftest import ROOT, run_main

TROT = ROOT / "assets/motions/wolf_trot.mot"
WOLF = ROOT / "assets/skeletons/wolf.json"


def test_the_picture_defaults_are_render_options_own():
    from preview.cli.common import render_options
    from preview.cli.parser import build_parser
    from preview.mot.layout import FPS
    from preview.view.options import RenderOptions

    args = build_parser().parse_args(["render", "a.mot", "-o", "a.gif"])
    defaults = {f.name: f.default for f in dataclasses.fields(RenderOptions)}
    options = render_options(args)
    for name in ("size", "azimuth", "elevation", "distance", "zoom", "follow", "backend", "ground", "antialias"):
        assert getattr(options, name) == defaults[name], name
    assert args.fps == FPS


def test_the_compare_and_encode_defaults_are_the_library_constants():
    from preview.checks import compare
    from preview.cli.parser import build_parser
    from preview.convert import encode

    check = build_parser().parse_args(["check", "a.mot", "--golden", "g"])
    assert (check.tolerance, check.max_share, check.min_ssim) == (
        compare.DEFAULT_TOLERANCE, compare.DEFAULT_MAX_SHARE, compare.DEFAULT_MIN_SSIM)
    enc = build_parser().parse_args(["encode", "a.bvh", "-o", "a.mot"])
    assert enc.max_error == encode.DEFAULT_MAX_ERROR


def _ours():
    from preview.cli.common import StderrWarnings

    return [h for h in logging.getLogger("preview").handlers if isinstance(h, StderrWarnings)]


def test_a_library_warning_is_printed_once_by_the_command_and_the_handler_goes_with_it(tmp_path):
    # --entry with a JSON skeleton is a warning of the command; 2 of the wolf's .mot bones missing
    # from a one-bone skeleton is the library's (pipeline) warning through the logger.
    skeleton = tmp_path / "one.json"
    skeleton.write_text('{"name": "one", "bones": [{"name": "root", "index": -1, "parent": null, '
                        '"translation": [0, 0, 0]}, {"name": "pelvis", "index": 0, "parent": "root", '
                        '"translation": [0, 1, 0]}]}')
    before = _ours()
    proc = run_main("dump", TROT, "--skeleton", skeleton, "--entry", "1")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    assert lines and all(line.startswith("mot-preview: warning: ") for line in lines), lines
    assert len(lines) == len(set(lines)), lines                   # nothing printed twice
    assert any("--entry 1" in line for line in lines)
    assert any("the skeleton has no bone with .mot index" in line for line in lines)
    assert _ours() == before == []                                # main removed what it installed


def test_a_batch_job_names_its_motion_in_its_warnings(capsys):
    from preview.cli.common import printing_warnings, warn
    from preview.log import warn as library_warn

    with printing_warnings():
        with printing_warnings("b.mot"):
            library_warn("the camera follows")
            warn("b.mot: already named")
        library_warn("after the job")
    assert capsys.readouterr().err.splitlines() == [
        "mot-preview: warning: b.mot: the camera follows",
        "mot-preview: warning: b.mot: already named",
        "mot-preview: warning: after the job"]
    assert _ours() == []


def test_a_notice_is_a_note_and_quiet_hides_it(capsys):
    from preview.cli.common import printing_warnings
    from preview.log import info, warn

    with printing_warnings():
        info("the camera follows it")
        warn("a real problem")
    with printing_warnings(quiet=True):
        info("not shown")
        warn("still shown")
    assert capsys.readouterr().err.splitlines() == [
        "mot-preview: note: the camera follows it", "mot-preview: warning: a real problem",
        "mot-preview: warning: still shown"]
    assert _ours() == []


def test_the_follow_camera_is_a_note_on_update_and_silent_under_q(tmp_path):
    from conftest import ROOT, run_main

    motion, wolf = ROOT / "assets/motions/wolf_pounce.mot", ROOT / "assets/skeletons/wolf.json"
    common = ["check", motion, "--skeleton", wolf, "--update", "--size", "32x32", "--end", "60", "--speed", "6"]
    travelling = run_main(*common, "--golden", tmp_path / "b")
    quiet = run_main(*common, "--golden", tmp_path / "c", "-q")
    assert travelling.returncode == quiet.returncode == 0, travelling.stderr
    assert travelling.stderr.startswith("mot-preview: note: the figure travels 1.78 units") and \
        "the camera follows it" in travelling.stderr
    assert quiet.stderr == ""
