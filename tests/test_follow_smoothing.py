"""The follow camera's smoothing (:func:`preview.view.follow.smooth_follow`): long averages where they
keep the figure large, a smooth catch-up where they would not, every joint in the picture."""

import math

import numpy as np
import pytest

from preview.view.camera import DEFAULT_MARGIN, _tangents, camera_axes
from preview.view.follow import FOLLOW_WINDOW, _lower_to, _raise_to, follow_camera, moving_average, moving_max
from support.projection import perspective, project
from support.travelling import TRAVELLING, forward_jump, lunge, straight_walk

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
