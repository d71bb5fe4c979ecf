"""Pose and Figure: one value for N frames, checked against poses worked out by hand."""

import math

import numpy as np
import pytest

from preview.posing.pose import Pose
from preview.render.motion import drawn_figure
from preview.skeletons.schema import parse_skeleton
from preview.view.figure import Figure, as_figure


def arm(frames=3):
    """A two-bone arm: shoulder at x = 1 (placement), upper arm 2 along +X turning about Z by 90° per frame."""
    values = np.zeros((frames, 3, 9))
    values[..., 6:9] = 1.0
    values[:, 1, 0] = 2.0                                   # elbow: 2 along the shoulder's X
    values[:, 2, 0] = 1.0                                   # wrist: 1 along the elbow's X
    values[:, 0, 5] = np.arange(frames) * math.pi / 2       # the shoulder turns about Z
    placement = np.eye(4)
    placement[0, 3] = 1.0
    return Pose(values, [-1, 0, 1], placement)


def test_joints_are_the_chain_of_offsets_worked_out_by_hand():
    joints = arm().joints()
    # Frame 0: along +X from x = 1; frame 1: turned to +Y; frame 2: to -X.
    expected = np.array([[[1, 0, 0], [3, 0, 0], [4, 0, 0]],
                         [[1, 0, 0], [1, 2, 0], [1, 3, 0]],
                         [[1, 0, 0], [-1, 0, 0], [-2, 0, 0]]], dtype=np.float64)
    np.testing.assert_allclose(joints, expected, atol=1e-12)
    assert joints.shape == (3, 3, 3)


def test_local_world_and_joints_agree():
    pose = arm()
    local, world = pose.local(), pose.world()
    assert local.shape == world.shape == (3, 3, 4, 4)
    np.testing.assert_allclose(world[:, 2], world[:, 1] @ local[:, 2])
    np.testing.assert_allclose(world[:, 0], pose.placement @ local[:, 0])
    np.testing.assert_array_equal(pose.joints(), world[..., :3, 3])


def test_frames_slice_and_chunk_like_the_whole():
    pose = arm(10)
    whole = pose.joints()
    np.testing.assert_array_equal(pose[3:7].joints(), whole[3:7])
    np.testing.assert_array_equal(pose[4].joints(), whole[4:5])
    np.testing.assert_array_equal(pose[-1].joints(), whole[-1:])
    assert len(pose[2:5]) == 3 and pose.bone_count == 3
    parts = list(pose.chunks(joints=9))                     # 3 frames of 3 bones each
    assert [first for first, _ in parts] == [0, 3, 6, 9]
    np.testing.assert_array_equal(np.concatenate([p.joints() for _, p in parts]), whole)


def test_pose_refuses_values_of_the_wrong_shape():
    with pytest.raises(ValueError, match=r"\(frames, 2, 9\)"):
        Pose(np.zeros((4, 3, 9)), [-1, 0])


def skeleton():
    return parse_skeleton({"name": "s", "placement": [[2, 0, 0, 0], [0, 2, 0, 0], [0, 0, 2, 0], [0, 0, 0, 1]],
                           "bones": [{"name": "root", "index": -1, "parent": None, "translation": [0, 0, 0],
                                      "draw": False},
                                     {"name": "hip", "index": 0, "parent": "root", "translation": [0, 1, 0]},
                                     {"name": "knee", "index": 1, "parent": "hip", "translation": [0, -0.5, 0]}]})


def test_rest_pose_is_placed_unless_asked_not_to_be():
    s = skeleton()
    np.testing.assert_allclose(Pose.rest(s).joints()[0], [[0, 0, 0], [0, 2, 0], [0, 1, 0]])
    np.testing.assert_allclose(Pose.rest(s, placed=False).joints()[0], [[0, 0, 0], [0, 1, 0], [0, 0.5, 0]])


def test_drawn_figure_is_a_figure_that_unpacks_as_four():
    s = skeleton()
    positions = Pose.rest(s).joints()
    figure = drawn_figure(positions, s)
    assert isinstance(figure, Figure)
    shown, parents, colors, radii = figure
    np.testing.assert_array_equal(shown, positions[:, 1:])          # the root is not drawn
    np.testing.assert_array_equal(parents, [-1, 0])                  # the hip starts a chain
    assert figure.frame_count == 1 and figure.joint_count == 2 and colors.shape == (2, 3)
    assert as_figure(figure) is figure
    again = as_figure(shown, parents, colors, radii)
    assert again.frame_count == 1 and np.array_equal(again.positions, shown)
    assert [first for first, _ in figure.chunks(frames=1)] == [0]
