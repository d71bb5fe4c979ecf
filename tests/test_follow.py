"""The default camera follows a travelling figure and keeps it large; in-place motions keep the fixed fit."""

import math

import numpy as np
import pytest

from preview.view.camera import DEFAULT_MARGIN, _tangents, camera_axes
from preview.view.follow import (
    CATCH_UP_WINDOW,
    FOLLOW_WINDOW,
    _lower_to,
    _raise_to,
    decide_follow,
    follow_camera,
    frames_at,
    moving_average,
    moving_max,
)
from preview.view.options import RenderOptions
from preview.view.plan import plan_view
from support.projection import perspective, project
from support.synthetic import walker
from support.travelling import TRAVELLING, forward_jump, lunge, straight_walk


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


# ----------------------------------------------------------------------------
# The follow camera smooths over time, not over a count of frames: the same walk at 30 and at 60
# output frames a second gets the same camera path.


def test_windows_keep_their_length_in_time():
    assert frames_at(FOLLOW_WINDOW, 30) == FOLLOW_WINDOW == 31
    assert frames_at(FOLLOW_WINDOW, 60) == 61 and frames_at(FOLLOW_WINDOW, 15) == 17
    assert frames_at(CATCH_UP_WINDOW, 60) == 21 and frames_at(CATCH_UP_WINDOW, 1) == 1


@pytest.mark.parametrize("azimuth", [0.0, 90.0])
def test_the_same_walk_at_twice_the_rate_gets_the_same_camera(azimuth):
    slow, parents, colors = walker(150, 21, fps=30.0)      # 5 s
    fast, _, _ = walker(300, 21, fps=60.0)                  # the same 5 s, twice as many frames
    assert np.allclose(fast[::2], slow, atol=1e-9)
    common = dict(azimuth=azimuth, follow=True, size=(160, 160))
    at30 = plan_view(slow, parents, colors, None, RenderOptions(frame_rate=30, **common)).poses
    at60 = plan_view(fast, parents, colors, None, RenderOptions(frame_rate=60, **common)).poses
    counted = plan_view(fast, parents, colors, None, RenderOptions(frame_rate=30, **common)).poses
    # Away from the ends (where a window is cut short), within a few millimetres; smoothing over
    # half the time (the window counted in frames) moves the camera several times as much.
    inner = slice(20, 130)
    same = np.abs(at60[::2, :3, 3] - at30[:, :3, 3])[inner].max()
    half = np.abs(counted[::2, :3, 3] - at30[:, :3, 3])[inner].max()
    assert same < 0.005 and half > 3 * same


# ----------------------------------------------------------------------------
# The follow camera's smoothing (:func:`preview.view.follow.smooth_follow`): long averages where they
# keep the figure large, a smooth catch-up where they would not, every joint in the picture.


YFOV = math.radians(35.0)


def long_averages_only(positions, azimuth, elevation, pad=0.0, distance=None):
    """The follow camera as it was before the catch-up, written out here as the reference: centre
    and depth averaged over FOLLOW_WINDOW frames, distance a moving maximum then a moving average
    of what each frame needs."""
    tx, ty = _tangents(yfov=YFOV, aspect=1.0, zoom=1.0, margin=DEFAULT_MARGIN, distance=None)
    anchor = np.zeros((len(positions), 1, 3))
    anchor[:, 0, [0, 2]] = moving_average(positions[:, 0, [0, 2]], FOLLOW_WINDOW)
    axes = camera_axes(azimuth, elevation)
    local = (positions - anchor) @ axes
    u, v, w = local[..., 0], local[..., 1], local[..., 2]
    cu = moving_average(tx * ((w + u / tx).max(axis=1) - (w - u / tx).max(axis=1)) / 2.0, FOLLOW_WINDOW)
    cv = moving_average(ty * ((w + v / ty).max(axis=1) - (w - v / ty).max(axis=1)) / 2.0, FOLLOW_WINDOW)
    target = moving_average((w.min(axis=1) + w.max(axis=1)) / 2.0, FOLLOW_WINDOW)
    need = np.maximum(w + np.abs(u - cu[:, None]) / tx + pad * (1 + 1 / tx),
                      w + np.abs(v - cv[:, None]) / ty + pad * (1 + 1 / ty)).max(axis=1)
    reach = moving_average(moving_max(need - target, FOLLOW_WINDOW), FOLLOW_WINDOW) if distance is None else distance
    return anchor[:, 0] + np.column_stack([cu, cv, target + reach]) @ axes.T


def heights(positions, poses):
    """(F,) the figure's projected height as a share of the picture's, each frame from its own camera."""
    projection = perspective(YFOV, 1.0, 0.1, 100.0)
    ndc = np.stack([project(positions[f], poses[f], projection) for f in range(len(positions))])
    assert np.abs(ndc[..., :2]).max() <= 1.0, "a joint leaves the picture"
    return np.ptp(ndc[..., 1], axis=1) / 2.0


def test_a_correction_covers_each_shortfall_without_corners_and_is_zero_where_there_is_none():
    values = np.zeros(40)
    floor = np.full(40, -1.0)
    floor[20] = 0.5                                     # one frame falls 0.5 short
    raised = _raise_to(values, floor, 11)
    assert (raised >= floor).all() and raised[20] == pytest.approx(0.5)
    assert (raised[:10] == 0).all() and (raised[31:] == 0).all()   # nothing beyond a window's reach
    # The ramp up and down is spread over the window: no step larger than the shortfall over half of it.
    assert np.abs(np.diff(raised)).max() <= 0.5 / 5 + 1e-12
    # A shortfall at the very first frame is met too (the average's padded end does not dip below it).
    floor = np.linspace(1.0, -1.0, 40)
    assert (_raise_to(values, floor, 11) >= floor - 1e-12).all()
    lowered = _lower_to(values, -floor, 11)
    assert (lowered <= -floor + 1e-12).all() and lowered[-1] == 0
    # Two averages over 7 frames reach as far as one over 13, with a gentler change of slope.
    floor = np.full(40, -1.0)
    floor[20] = 0.5
    once, twice = _raise_to(values, floor, 13), _raise_to(values, floor, 7, averages=2)
    assert twice[20] == pytest.approx(0.5) and (np.flatnonzero(twice) == np.flatnonzero(once)).all()
    assert np.abs(np.diff(twice, 2)).max() < 0.5 * np.abs(np.diff(once, 2)).max()


@pytest.mark.parametrize(("azimuth", "elevation"), [(0.0, 15.0), (90.0, 0.0), (45.0, 30.0)])
def test_a_steady_walk_is_framed_by_the_long_averages_alone(azimuth, elevation):
    positions, _, _ = straight_walk()
    poses = follow_camera(positions, azimuth_deg=azimuth, elevation_deg=elevation, yfov=YFOV, aspect=1.0, pad=0.03)
    reference = long_averages_only(positions, azimuth, elevation, pad=0.03)
    np.testing.assert_allclose(poses[:, :3, 3], reference, atol=1e-9)


@pytest.mark.parametrize("motion", [forward_jump, lunge])
def test_a_leap_is_caught_up_with_where_the_long_averages_leave_it_small(motion):
    positions, _, _ = motion()
    poses = follow_camera(positions, azimuth_deg=0.0, elevation_deg=30.0, yfov=YFOV, aspect=1.0)
    before = np.broadcast_to(poses, poses.shape).copy()
    before[:, :3, 3] = long_averages_only(positions, 0.0, 30.0)
    assert heights(positions, before).min() < 0.40                 # what the long averages gave
    assert heights(positions, poses).min() >= 0.40


def test_a_given_distance_is_kept_and_the_centre_is_the_long_averages():
    positions, _, _ = forward_jump()
    poses = follow_camera(positions, azimuth_deg=90.0, elevation_deg=30.0, distance=4.0, yfov=YFOV, aspect=1.0)
    np.testing.assert_allclose(poses[:, :3, 3], long_averages_only(positions, 90.0, 30.0, distance=4.0), atol=1e-9)


@pytest.mark.parametrize("name", TRAVELLING)
def test_the_camera_moves_smoothly(name):
    """Its acceleration stays under 50 mm per frame² from every side (the lunge's hips reach 96)."""
    positions, _, _ = TRAVELLING[name]()
    for azimuth in (0.0, 45.0, 90.0, 180.0):
        for elevation in (0.0, 30.0):
            path = follow_camera(positions, azimuth_deg=azimuth, elevation_deg=elevation, yfov=YFOV,
                                 aspect=1.0)[:, :3, 3]
            acceleration = np.linalg.norm(np.diff(path, 2, axis=0), axis=1).max()
            assert acceleration < 0.050, f"{acceleration * 1000:.1f} mm/frame² from {azimuth}, {elevation}"
