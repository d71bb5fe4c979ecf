"""A command's inputs are read by one set of functions (preview/inputs/load.py), for the command line and
for the check alike: the same objects, the same words when they are wrong.

    path ──read_motion / load_rig / load_drawn / motion_times──▶ Motion, Skeleton, Model, frames, or one PreviewError
"""

from __future__ import annotations

import argparse

import pytest

from conftest import ROOT
from preview.checks.check import CheckRequest
from preview.checks.draw import load_drawn as check_drawn
from preview.checks.draw import read_motion as check_motion
from preview.checks.draw import selected_times as check_times
from preview.cli.common import load_drawn as cli_drawn
from preview.cli.common import load_motion as cli_motion
from preview.cli.common import selected_times as cli_times
from preview.errors import MotFormatError, SkeletonError, UsageError
from preview.inputs.load import load_drawn, load_rig, motion_times, read_motion

MOTION = str(ROOT / "assets/motions/wolf_trot.mot")
SKELETON = str(ROOT / "assets/skeletons/wolf.json")
MODEL = str(ROOT / "assets/game/creature.md")


def args(**given) -> argparse.Namespace:
    base = dict(command="render", motion=MOTION, skeleton=SKELETON, model=None, bones=False, entry=None,
                index_map=None, skin=None, up=None, scale=None, root=None, ps2=False, any_magic=False,
                strict=False, game=None, bvh_positions=None, fps=30.0, start=0.0, end=None, speed=1.0)
    return argparse.Namespace(**{**base, **given})


def test_the_command_line_and_the_check_read_the_same_motion_skeleton_and_frames():
    request = CheckRequest(motion=MOTION, golden="unused", skeleton=SKELETON, start=2.0, end=9.0, speed=0.5)
    a, b = cli_motion(MOTION, args()), check_motion(request)
    assert a.frame_count == b.frame_count
    assert [(c.bone, c.code) for c in a.curves] == [(c.bone, c.code) for c in b.curves]
    (sa, ma), (sb, mb) = cli_drawn(args()), check_drawn(request)
    assert ma is mb is None and sa.names == sb.names and (sa.parents == sb.parents).all()
    times = [list(map(float, t)) for t in (cli_times(a, args(start=2.0, end=9.0, speed=0.5)),
                                           check_times(b, request, 30.0),
                                           motion_times(a, fps=30.0, start=2.0, end=9.0, speed=0.5))]
    assert times[0] == times[1] == times[2] and times[0][0] == 2.0 and len(times[0]) == 15


@pytest.mark.parametrize("given", [dict(start=-5.0), dict(end=1e6), dict(speed=0.0)])
def test_a_frame_range_out_of_bounds_is_the_same_usage_error_on_both_paths(given):
    motion = read_motion(MOTION)
    with pytest.raises(UsageError) as cli:
        cli_times(motion, args(**given))
    with pytest.raises(UsageError) as library:
        check_times(motion, CheckRequest(motion=MOTION, golden="unused", skeleton=SKELETON, **given), 30.0)
    assert str(cli.value) == str(library.value) and str(cli.value).startswith(f"--{next(iter(given))} ")


def test_an_unreadable_motion_names_the_file_on_both_paths(tmp_path):
    missing = str(tmp_path / "gone.mot")
    for read in (lambda: cli_motion(missing, args()), lambda: read_motion(missing)):
        with pytest.raises(MotFormatError) as error:
            read()
        assert error.value.file == missing and "cannot read" in error.value.message


def test_entry_on_a_rig_that_is_not_a_game_model_is_ignored_with_a_warning():
    said = []
    skeleton = load_rig(SKELETON, entry=1, warn=said.append)
    assert skeleton.names and said == [f"--entry 1: {SKELETON} is not a game model (.md, .mdb, .scr); "
                                       "--entry is ignored"]


def test_bones_without_a_model_and_a_rig_with_nothing_drawn_are_refused(tmp_path):
    with pytest.raises(UsageError, match="--bones draws the skeleton over a --model mesh"):
        load_drawn(skeleton=SKELETON, bones=True)
    hidden = tmp_path / "hidden.json"
    hidden.write_text('{"name": "hidden", "bones": [{"name": "root", "index": -1, "parent": null, '
                      '"translation": [0, 0, 0], "draw": false}]}')
    with pytest.raises(SkeletonError, match="nothing to draw"):
        load_drawn(skeleton=str(hidden))


def test_a_model_is_drawn_on_its_own_skeleton_unless_one_is_given():
    own, model = load_drawn(skeleton=None, model=MODEL)
    assert own is None and len(model.skeleton.names) == 21
    given, again = load_drawn(skeleton=SKELETON, model=MODEL)
    assert given.names == load_rig(SKELETON).names and len(again.meshes) == len(model.meshes)
