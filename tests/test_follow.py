"""The default camera follows a travelling figure and keeps it large; in-place motions keep the fixed fit."""

import math

import numpy as np
import pytest

from preview.view.follow import decide_follow
from preview.view.options import RenderOptions
from preview.view.plan import plan_view
from support.projection import perspective, project
from support.synthetic import walker


def long_walk(frames=450, turn_deg=0.0):
    """A 15 s walk: straight along +Z, or turning ``turn_deg`` over its length (a curve)."""
    positions, parents, colors = walker(frames, 21)
    if turn_deg:
        # Bend the path: turn each frame's figure about the start point, more as it goes.
        angle = np.radians(turn_deg) * np.arange(frames) / frames
        c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
        x, z = positions[..., 0].copy(), positions[..., 2].copy()
        positions[..., 0], positions[..., 2] = c * x + s * z, -s * x + c * z
    return positions, parents, colors


def screen_heights(positions, parents, colors, options):
    """The figure's height in each frame as a share of the picture's height, from projected joints."""
    view = plan_view(positions, parents, colors, None, options)
    projection = perspective(view.yfov, view.width / view.height, view.znear, view.zfar)
    poses = np.broadcast_to(view.poses, (len(positions), 4, 4)) if len(view.poses) == 1 else view.poses
    heights, inside = [], []
    for f in range(len(positions)):
        ndc = project(positions[f], poses[f], projection)
        heights.append((ndc[:, 1].max() - ndc[:, 1].min()) / 2.0)
        inside.append(np.abs(ndc[:, :2]).max() <= 1.0)
    return np.array(heights), np.array(inside)


@pytest.mark.parametrize("turn", [0.0, 120.0])
@pytest.mark.parametrize("azimuth", [0.0, 45.0, 90.0, 180.0])
def test_a_travelling_figure_stays_large_in_every_frame(azimuth, turn):
    positions, parents, colors = long_walk(turn_deg=turn)
    options = decide_follow(positions, RenderOptions(size=(320, 240), azimuth=azimuth))
    assert options.follow is True
    heights, inside = screen_heights(positions, parents, colors, options)
    assert inside.all()
    assert heights.min() >= 0.40, f"figure only {heights.min():.0%} of the picture's height"
    # What the issue saw with the fixed camera: the same walk, fitted once, shows the figure small.
    fixed, _ = screen_heights(positions, parents, colors, RenderOptions(size=(320, 240), azimuth=azimuth,
                                                                         follow=False))
    assert fixed.min() < 0.40


def test_the_decision_is_said_once_and_options_force_either_way():
    positions, _, _ = long_walk(frames=120)
    said = []
    options = decide_follow(positions, RenderOptions(), say=said.append)
    assert options.follow is True and len(said) == 1
    assert "camera follows" in said[0] and "--no-follow" in said[0]
    for forced in (True, False):
        said.clear()
        assert decide_follow(positions, RenderOptions(follow=forced), say=said.append).follow is forced
        assert said == []
    in_place = positions.copy()
    in_place[..., [0, 2]] -= positions[:, :1, [0, 2]]
    assert decide_follow(in_place, RenderOptions(), say=said.append).follow is False and said == []


def test_in_place_motions_get_the_fixed_fit():
    positions, parents, colors = walker(40, 21)
    in_place = positions.copy()
    in_place[..., [0, 2]] -= positions[:, :1, [0, 2]]
    auto = plan_view(in_place, parents, colors, None, RenderOptions())
    fixed = plan_view(in_place, parents, colors, None, RenderOptions(follow=False))
    assert auto.poses.shape == (1, 4, 4) and np.array_equal(auto.poses, fixed.poses)


def test_the_bundled_pounce_and_jump_are_followed_and_the_others_stay_put():
    """The pounce and the jump travel farther than the ground the figure covers in any one frame."""
    from pathlib import Path

    from preview.mot.read import read_mot
    from preview.posing.posed import pose_motion
    from preview.render.motion import drawn_figure
    from preview.skeletons.loader import load_skeleton

    assets = Path(__file__).resolve().parents[1] / "assets"
    for motion in sorted((assets / "motions").glob("*.mot")):
        skeleton = load_skeleton(assets / "skeletons" / f"{motion.stem.split('_')[0]}.json")
        drawn = drawn_figure(pose_motion(read_mot(motion), skeleton, warn=None), skeleton)[0]
        travelling = motion.stem in ("wolf_pounce", "humanoid_jump")
        assert decide_follow(drawn, RenderOptions()).follow is travelling, motion.name


def test_cli_options():
    from preview.cli.parser import build_parser

    parse = build_parser().parse_args
    assert parse(["render", "a.mot"]).follow is None
    assert parse(["render", "a.mot", "--follow"]).follow is True
    assert parse(["render", "a.mot", "--no-follow"]).follow is False
    assert parse(["render", "a.mot", "--no-antialias"]).no_antialias is True
    assert math.isclose(RenderOptions().yfov, 35.0)
