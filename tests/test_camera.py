"""Camera conventions and fitting, checked by projecting points with plain numpy."""

import math

import numpy as np
import pytest

from preview.view.camera import camera_axes, fit_camera, should_follow, travel_and_extent
from preview.view.follow import follow_camera, moving_average, moving_max
from support.projection import clip_planes, perspective, project
from support.synthetic import walker

YFOV = math.radians(35.0)


def ndc(points, pose, aspect=1.0, yfov=YFOV):
    near, far = clip_planes(pose, points)
    return project(points, pose, perspective(yfov, aspect, near, far))


def test_front_view_convention():
    pose = fit_camera(np.zeros((1, 1, 3)), elevation_deg=0.0, distance=5.0, yfov=YFOV, aspect=1.0)
    np.testing.assert_allclose(pose[:3, 3], [0, 0, 5], atol=1e-12)        # on the +Z side
    np.testing.assert_allclose(-pose[:3, 2], [0, 0, -1], atol=1e-12)      # looking towards -Z
    p = ndc(np.array([[0.0, 0, 0], [1.0, 0, 0], [0, 1.0, 0]]), pose)
    assert p[1, 0] > p[0, 0] + 0.1 and abs(p[1, 1] - p[0, 1]) < 1e-9     # +X is to the right
    assert p[2, 1] > p[0, 1] + 0.1 and abs(p[2, 0] - p[0, 0]) < 1e-9     # +Y is up


def test_positive_elevation_looks_from_above():
    pose = fit_camera(np.zeros((1, 1, 3)), elevation_deg=30.0, distance=4.0, yfov=YFOV, aspect=1.0)
    assert pose[1, 3] == pytest.approx(4.0 * math.sin(math.radians(30)))
    assert -pose[1, 2] < 0                                                   # view direction points down
    np.testing.assert_allclose(pose[:3, 1] @ [0, 1, 0], math.cos(math.radians(30)))


def test_positive_azimuth_turns_counter_clockwise_seen_from_above():
    pose = fit_camera(np.zeros((1, 1, 3)), azimuth_deg=90.0, elevation_deg=0.0, distance=3.0, yfov=YFOV,
                      aspect=1.0)
    np.testing.assert_allclose(pose[:3, 3], [3, 0, 0], atol=1e-12)        # now on the +X side
    p = ndc(np.array([[0.0, 0, 0], [0, 0, -1.0]]), pose)
    assert p[1, 0] > p[0, 0] + 0.1                                           # world -Z is to the right


def test_axes_are_orthonormal_and_right_handed():
    for az, el in [(0, 0), (37, 15), (-120, 60), (200, -30), (10, 90)]:
        r = camera_axes(az, el)
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0)
        assert abs(r[1, 0]) < 1e-12                                          # the picture's right stays level


@pytest.mark.parametrize("az,el,aspect", [(0, 15, 1.0), (-90, 10, 1.0), (45, 35, 16 / 9), (160, -10, 0.6),
                                          (90, 80, 1.0)])
def test_fit_keeps_every_joint_of_every_frame_in_the_picture(az, el, aspect):
    positions, _, _ = walker(90, 21)
    pose = fit_camera(positions, azimuth_deg=az, elevation_deg=el, yfov=YFOV, aspect=aspect, margin=0.05)
    p = ndc(positions.reshape(-1, 3), pose, aspect)
    assert np.all(np.abs(p[:, :2]) <= 0.95 + 1e-9)
    assert np.all(np.abs(p[:, 2]) < 1.0)                                     # between the clip planes
    # and it is a tight fit: the extreme joint touches the margin on one axis
    assert np.abs(p[:, :2]).max() == pytest.approx(0.95, abs=1e-6)


def test_fit_centres_the_motion():
    positions, _, _ = walker(60, 21)
    pose = fit_camera(positions + [3.0, 0.5, -2.0], azimuth_deg=-90, yfov=YFOV, aspect=1.0)
    p = ndc(positions.reshape(-1, 3) + [3.0, 0.5, -2.0], pose)
    lo, hi = p[:, :2].min(axis=0), p[:, :2].max(axis=0)
    # centred on the binding axis exactly, on the other up to perspective
    assert min(abs(lo[0] + hi[0]), abs(lo[1] + hi[1])) < 1e-9
    assert np.all(np.abs(lo + hi) < 0.1)


def test_distance_and_zoom():
    positions, _, _ = walker(30, 21)
    target = (positions.reshape(-1, 3).min(0) + positions.reshape(-1, 3).max(0)) / 2
    fitted = fit_camera(positions, elevation_deg=0, yfov=YFOV, aspect=1.0)
    zoomed = fit_camera(positions, elevation_deg=0, zoom=2.0, yfov=YFOV, aspect=1.0)
    assert (zoomed[2, 3] - target[2]) == pytest.approx((fitted[2, 3] - target[2]) / 2)
    fixed = fit_camera(positions, elevation_deg=0, distance=10.0, yfov=YFOV, aspect=1.0)
    assert fixed[2, 3] - target[2] == pytest.approx(10.0)


def test_follow_translates_with_the_root_only():
    positions, _, _ = walker(60, 21, speed=2.0)
    poses = follow_camera(positions, azimuth_deg=-90, yfov=YFOV, aspect=1.0)
    assert poses.shape == (60, 4, 4)
    np.testing.assert_allclose(poses[:, :3, :3], np.broadcast_to(poses[0, :3, :3], (60, 3, 3)))
    offset = poses[:, :3, 3] - positions[:, 0]
    # The camera keeps to the hips' average path, and its speed changes by less than 5 % a frame.
    path = poses[:, :3, 3]
    assert np.ptp(offset[:, [0, 2]], axis=0).max() < 0.2
    assert np.abs(np.diff(path, 2, axis=0)).max() < 0.05 * np.linalg.norm(np.diff(path, axis=0), axis=1).min()
    for f in range(60):
        p = ndc(positions[f], poses[f])
        assert np.all(np.abs(p[:, :2]) <= 1.0)
    # closer than a fixed camera that has to see the whole walk
    fixed = fit_camera(positions, azimuth_deg=-90, yfov=YFOV, aspect=1.0)
    assert np.linalg.norm(poses[0, :3, 3] - positions[0, 0]) < np.linalg.norm(fixed[:3, 3] - positions[0, 0])


def test_a_steady_path_is_followed_exactly_and_a_shaky_one_smoothly():
    frames = 90
    t = np.arange(frames, dtype=float)
    steady = np.column_stack([0.04 * t, -0.02 * t])
    np.testing.assert_allclose(moving_average(steady, 31), steady, atol=1e-12)   # no lag, even at the ends
    shaky = steady + 0.05 * np.sin(t * 2 * np.pi / 30)[:, None]                   # a gait's sway, 1 s period
    smooth = moving_average(shaky, 31)
    assert np.abs(np.diff(smooth, 2, axis=0)).max() < 0.1 * np.abs(np.diff(shaky, 2, axis=0)).max()
    values = np.random.default_rng(1).normal(size=50)
    peak = moving_max(values, 9)
    assert all(peak[f] == values[max(0, f - 4):f + 5].max() for f in range(50))
    assert np.array_equal(moving_average(values[:1], 31), values[:1])


def test_follow_distance_is_fitted_per_frame_smoothly_and_never_too_close():
    positions, _, _ = walker(120, 21, speed=1.5)
    crouch = np.clip(np.sin(np.arange(120) / 120 * np.pi) * 1.5, 0, 1)            # half the height mid-walk
    positions[..., 1] *= 1 - 0.5 * crouch[:, None]
    poses = follow_camera(positions, azimuth_deg=90, yfov=YFOV, aspect=1.0)
    reach = np.linalg.norm(poses[:, :3, 3] - positions[:, 0], axis=1)
    assert reach[60] < 0.8 * reach[0]                                            # closer while crouching
    assert np.abs(np.diff(reach, 2)).max() < 0.01 * reach.max()                  # and no jitter
    for f in range(120):
        assert np.all(np.abs(ndc(positions[f], poses[f])[:, :2]) <= 1.0)
    fixed_distance = follow_camera(positions, azimuth_deg=90, distance=4.0, yfov=YFOV, aspect=1.0)
    depth = -np.einsum("fk,fk->f", positions[:, 0] - fixed_distance[:, :3, 3], fixed_distance[:, :3, 2])
    assert np.ptp(depth) < 0.3


def test_travelling_motions_are_followed_and_in_place_ones_not():
    walk, _, _ = walker(90, 21)                     # 3.6 m in 3 s, the figure is about 1.9 m
    travel, extent = travel_and_extent(walk)
    assert travel > extent and should_follow(walk)
    in_place = walk.copy()
    in_place[..., [0, 2]] -= walk[:, :1, [0, 2]]
    assert not should_follow(in_place)
    short, _, _ = walker(20, 21)                    # 0.76 m: less than the ground a stride covers
    assert not should_follow(short)


def test_clip_planes_enclose_points_and_ignore_those_behind():
    pose = fit_camera(np.zeros((1, 1, 3)), elevation_deg=0, distance=5.0, yfov=YFOV, aspect=1.0)
    near, far = clip_planes(pose, np.array([[0, 0, 1.0], [0, 0, -3.0], [0, 0, 9.0]]))
    assert 0 < near < 4.0 and far > 8.0


def test_clip_planes_with_points_per_pose():
    positions, _, _ = walker(40, 21, speed=3.0)
    poses = follow_camera(positions, yfov=YFOV, aspect=1.0)        # walking towards the camera
    near, far = clip_planes(poses, positions)
    proj = perspective(YFOV, 1.0, near, far)
    for f in (0, 39):
        z = project(positions[f], poses[f], proj)[:, 2]
        assert np.all(np.abs(z) < 1.0)
    # per-pose sets are tighter than letting every camera see every frame's joints
    loose_near, loose_far = clip_planes(poses, positions.reshape(-1, 3))
    assert near > loose_near and far < loose_far
    with pytest.raises(ValueError):
        clip_planes(poses, positions[:3])


def test_a_single_point_still_gets_a_camera():
    pose = fit_camera(np.ones((3, 1, 3)), yfov=YFOV, aspect=1.0)
    assert np.isfinite(pose).all() and np.linalg.norm(pose[:3, 3] - 1.0) > 0


def test_bad_arguments():
    with pytest.raises(ValueError):
        fit_camera(np.zeros((1, 1, 3)), yfov=0.0, aspect=1.0)
    with pytest.raises(ValueError):
        fit_camera(np.zeros((1, 1, 3)), yfov=YFOV, aspect=1.0, zoom=0)
    with pytest.raises(ValueError):
        fit_camera(np.zeros((1, 1, 3)), yfov=YFOV, aspect=1.0, distance=-1.0)
