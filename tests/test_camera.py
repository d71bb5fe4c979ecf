"""Camera conventions and fitting, checked by projecting points with plain numpy."""

import math

import numpy as np
import pytest

from preview.camera import camera_axes, clip_planes, fit_camera, follow_camera, perspective, project
from preview.synthetic import walker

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
    np.testing.assert_allclose(offset[:, [0, 2]], np.broadcast_to(offset[0, [0, 2]], (60, 2)), atol=1e-12)
    np.testing.assert_allclose(poses[:, 1, 3], poses[0, 1, 3])             # height does not follow
    for f in (0, 30, 59):
        p = ndc(positions[f], poses[f])
        assert np.all(np.abs(p[:, :2]) <= 1.0)
    # closer than a fixed camera that has to see the whole walk
    fixed = fit_camera(positions, azimuth_deg=-90, yfov=YFOV, aspect=1.0)
    assert np.linalg.norm(poses[0, :3, 3] - positions[0, 0]) < np.linalg.norm(fixed[:3, 3] - positions[0, 0])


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
