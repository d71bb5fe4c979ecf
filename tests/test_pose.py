"""Posing and forward kinematics, against matrices and positions worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from preview.posing.pose import (
    Pose,
    euler_xyz_matrices,
    joint_positions,
    local_matrices,
    pose_channels,
    world_matrices,
)
from preview.render.motion import drawn_figure
from preview.skeletons.schema import parse_skeleton
from preview.view.figure import Figure, as_figure

Q = math.pi / 2  # a quarter turn


def row(t=(0, 0, 0), r=(0, 0, 0), s=(1, 1, 1)) -> list[float]:
    """One bone's nine channels."""
    return [*t, *r, *s]


def chain_positions(*rows) -> np.ndarray:
    """(B, 3) joint positions of a single-frame chain, each bone the child of the one before."""
    pose = np.array([rows], dtype=np.float64)
    parents = np.arange(len(rows)) - 1
    return joint_positions(world_matrices(local_matrices(pose), parents))[0]


def rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


# --------------------------------------------------------------------------
# local_matrices


def test_euler_order_is_x_then_y_then_z_about_fixed_axes():
    a, b, c = 0.3, -0.7, 1.1
    m = local_matrices(np.array([[row(r=(a, b, c))]]))
    assert m.shape == (1, 1, 4, 4)
    np.testing.assert_allclose(m[0, 0, :3, :3], rz(c) @ ry(b) @ rx(a), atol=1e-15)
    # and not the other way round, which a wrong order string would give
    assert not np.allclose(m[0, 0, :3, :3], rx(a) @ ry(b) @ rz(c))


def test_euler_matrices_are_scipys_from_euler_xyz():
    """Written out for speed; scipy's Rotation is the independent reference, over many turns, at
    gimbal lock and far from zero."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(7)
    angles = np.concatenate([rng.uniform(-4 * math.pi, 4 * math.pi, (2000, 3)),
                             [[0, Q, 0], [1, -Q, 2], [1e6, -1e6, 3e5], [0, 0, 0]]])
    np.testing.assert_allclose(euler_xyz_matrices(angles), Rotation.from_euler("xyz", angles).as_matrix(),
                               rtol=0, atol=1e-12)
    into = np.full((len(angles), 3, 3), np.nan)
    assert euler_xyz_matrices(angles, out=into) is into and np.isfinite(into).all()
    assert euler_xyz_matrices(np.zeros((0, 3))).shape == (0, 3, 3)


def test_quarter_turns_move_axes_as_expected():
    m = local_matrices(np.array([[row(r=(Q, 0, 0)), row(r=(0, Q, 0)), row(r=(0, 0, Q))]]))[0]
    np.testing.assert_allclose(m[0, :3, :3] @ [0, 1, 0], [0, 0, 1], atol=1e-15)  # X turns y into z
    np.testing.assert_allclose(m[1, :3, :3] @ [0, 0, 1], [1, 0, 0], atol=1e-15)  # Y turns z into x
    np.testing.assert_allclose(m[2, :3, :3] @ [1, 0, 0], [0, 1, 0], atol=1e-15)  # Z turns x into y


def test_local_matrix_is_translate_rotate_scale():
    # Scale (2, 3, 4) first, then a quarter turn about Z (x -> y, y -> -x),
    # then the offset (1, 2, 3).
    m = local_matrices(np.array([[row(t=(1, 2, 3), r=(0, 0, Q), s=(2, 3, 4))]]))[0, 0]
    expected = np.array([[0, -3, 0, 1],
                         [2, 0, 0, 2],
                         [0, 0, 4, 3],
                         [0, 0, 0, 1]])
    np.testing.assert_allclose(m, expected, atol=1e-15)
    # The point (1, 0, 0): scaled to (2, 0, 0), turned to (0, 2, 0), moved to (1, 4, 3).
    np.testing.assert_allclose(m @ [1, 0, 0, 1], [1, 4, 3, 1], atol=1e-15)


def test_local_matrices_keep_leading_shape_and_accept_no_frames():
    pose = np.tile(row(), (2, 3, 1))
    assert local_matrices(pose).shape == (2, 3, 4, 4)
    np.testing.assert_array_equal(local_matrices(pose), np.broadcast_to(np.eye(4), (2, 3, 4, 4)))
    assert local_matrices(np.zeros((0, 3, 9))).shape == (0, 3, 4, 4)
    with pytest.raises(ValueError, match="9 channels"):
        local_matrices(np.zeros((1, 3, 8)))


# --------------------------------------------------------------------------
# world_matrices and joint_positions


def test_two_bone_chain_with_a_turned_root():
    # The root turns a quarter about Z, so the child's offset (1, 0, 0) points
    # along +Y. The child's own rotation does not move the child itself.
    joints = chain_positions(row(t=(0, 0, 0), r=(0, 0, Q)), row(t=(1, 0, 0), r=(0.4, 0.5, 0.6)))
    np.testing.assert_allclose(joints, [[0, 0, 0], [0, 1, 0]], atol=1e-15)


def test_three_bone_chain_quarter_turn_about_z_then_about_x():
    # Bone 1 at Rz(90)·(1, 0, 0) = (0, 1, 0).
    # Bone 2 at Rz(90)·((1, 0, 0) + Rx(90)·(0, 1, 0)) = Rz(90)·(1, 0, 1) = (0, 1, 1).
    joints = chain_positions(row(r=(0, 0, Q)), row(t=(1, 0, 0), r=(Q, 0, 0)), row(t=(0, 1, 0)))
    np.testing.assert_allclose(joints, [[0, 0, 0], [0, 1, 0], [0, 1, 1]], atol=1e-15)


def test_root_translation_moves_everything():
    joints = chain_positions(row(t=(5, 0, -2)), row(t=(0, 1, 0)), row(t=(0, 1, 0)))
    np.testing.assert_allclose(joints, [[5, 0, -2], [5, 1, -2], [5, 2, -2]])


def test_parent_scale_scales_the_child_offset_in_the_parent_frame():
    # Uniform: offset (1, 0, 0) under scale 2 lands at (2, 0, 0).
    np.testing.assert_allclose(chain_positions(row(s=(2, 2, 2)), row(t=(1, 0, 0)))[1], [2, 0, 0])
    # Scale (2, 1, 1) acts before the root's quarter turn: (1, 0, 0) -> (2, 0, 0) -> (0, 2, 0).
    # (Scaling after rotating would give (0, 1, 0).)
    # The child's scale (1, 3, 1) stretches the grandchild offset (0, 1, 0) to (0, 3, 0):
    # Rz(90)·S(2, 1, 1)·((1, 0, 0) + (0, 3, 0)) = Rz(90)·(2, 3, 0) = (-3, 2, 0).
    joints = chain_positions(row(r=(0, 0, Q), s=(2, 1, 1)), row(t=(1, 0, 0), s=(1, 3, 1)), row(t=(0, 1, 0)))
    np.testing.assert_allclose(joints, [[0, 0, 0], [0, 2, 0], [-3, 2, 0]], atol=1e-15)


def test_zero_and_negative_scale_are_kept_without_failing():
    joints = chain_positions(row(s=(0, 0, 0)), row(t=(1, 1, 1)), row(t=(1, 1, 1)))
    np.testing.assert_array_equal(joints, np.zeros((3, 3)))
    joints = chain_positions(row(s=(-1, 1, 1)), row(t=(1, 2, 0)))
    np.testing.assert_allclose(joints[1], [-1, 2, 0])  # mirrored in x


def test_frames_are_posed_independently_in_one_call():
    pose = np.array([[row(r=(0, 0, a)), row(t=(1, 0, 0))] for a in (0, Q, 2 * Q)])
    world = world_matrices(local_matrices(pose), np.array([-1, 0]))
    assert world.shape == (3, 2, 4, 4)
    np.testing.assert_allclose(joint_positions(world)[:, 1], [[1, 0, 0], [0, 1, 0], [-1, 0, 0]], atol=1e-15)


def test_siblings_and_several_roots():
    # Two roots side by side; the second has two children.
    pose = np.array([[row(t=(0, 1, 0)), row(t=(10, 0, 0), r=(0, 0, Q)), row(t=(1, 0, 0)), row(t=(0, 1, 0))]])
    joints = joint_positions(world_matrices(local_matrices(pose), np.array([-1, -1, 1, 1])))[0]
    np.testing.assert_allclose(joints, [[0, 1, 0], [10, 0, 0], [10, 1, 0], [9, 0, 0]], atol=1e-15)


def test_world_matrices_need_parents_first():
    local = local_matrices(np.tile(row(), (1, 3, 1)))
    with pytest.raises(ValueError, match="parents must come first"):
        world_matrices(local, np.array([-1, 2, 0]))
    with pytest.raises(ValueError, match="parents must come first"):
        world_matrices(local, np.array([-1, 1, 0]))  # its own parent
    with pytest.raises(ValueError, match=r"\(frames, 2, 4, 4\)"):
        world_matrices(local, np.array([-1, 0]))


def test_joint_positions_are_the_translation_column():
    world = np.arange(2 * 3 * 16, dtype=np.float64).reshape(2, 3, 4, 4)
    joints = joint_positions(world)
    assert joints.shape == (2, 3, 3) and joints.flags.c_contiguous
    np.testing.assert_array_equal(joints, world[:, :, :3, 3])


def test_ten_thousand_bone_chain():
    n = 10_000
    pose = np.tile(row(t=(0, 1, 0)), (1, n, 1))
    joints = joint_positions(world_matrices(local_matrices(pose), np.arange(n) - 1))
    np.testing.assert_array_equal(joints[0, -1], [0, n, 0])


# --------------------------------------------------------------------------
# pose_channels


@pytest.fixture
def skeleton():
    return parse_skeleton({"name": "t", "bones": [
        {"name": "root", "index": -1, "parent": None, "translation": [0, 1, 0]},
        {"name": "spine", "index": 0, "parent": "root", "translation": [0, 0.5, 0], "rotation": [0.1, 0.2, 0.3]},
        {"name": "tip", "parent": "spine", "translation": [0, 0.25, 0], "scale": [2, 2, 2]},
    ]})


def test_pose_channels_replaces_exactly_the_sampled_channels(skeleton):
    values = np.array([[0.5, 7.0, 9.0], [0.6, 8.0, 9.0]])
    keys = [(0, 4), (-1, 0), (12, 3)]  # spine rotation.y, root position.x, a bone the skeleton lacks
    pose, missing = pose_channels(skeleton, keys, values)
    assert pose.shape == (2, 3, 9) and pose.dtype == np.float64
    expected = np.repeat(skeleton.rest[None], 2, axis=0)
    expected[:, 1, 4] = [0.5, 0.6]
    expected[:, 0, 0] = [7.0, 8.0]
    np.testing.assert_array_equal(pose, expected)
    assert missing == [12]
    assert pose.flags.writeable


def test_pose_channels_reports_each_missing_bone_once_sorted(skeleton):
    keys = [(9, 0), (3, 1), (9, 4), (0, 0), (3, 8)]
    pose, missing = pose_channels(skeleton, keys, np.ones((1, 5)))
    assert missing == [3, 9]
    assert pose[0, 1, 0] == 1.0


def test_pose_channels_without_curves_is_the_rest_pose(skeleton):
    pose, missing = pose_channels(skeleton, [], np.zeros((4, 0)))
    assert missing == []
    np.testing.assert_array_equal(pose, np.broadcast_to(skeleton.rest, (4, 3, 9)))


def test_non_finite_samples_fall_back_to_the_rest_value(skeleton):
    values = np.array([[0.5, 2.0], [math.nan, math.inf], [-math.inf, 3.0]])
    pose, _ = pose_channels(skeleton, [(0, 5), (-1, 7)], values)
    np.testing.assert_array_equal(pose[:, 1, 5], [0.5, 0.3, 0.3])  # spine rest rotation.z is 0.3
    np.testing.assert_array_equal(pose[:, 0, 7], [2.0, 1.0, 3.0])  # root rest scale.y is 1
    assert np.isfinite(pose).all()


def test_the_later_of_two_columns_for_one_channel_wins(skeleton):
    values = np.array([[1.0, 2.0, 3.0]])
    pose, _ = pose_channels(skeleton, [(0, 1), (0, 1), (-1, 1)], values)
    assert pose[0, 1, 1] == 2.0 and pose[0, 0, 1] == 3.0


def test_pose_channels_rejects_bad_keys_and_shapes(skeleton):
    with pytest.raises(ValueError, match="channels must be 0..8"):
        pose_channels(skeleton, [(0, 9)], np.zeros((1, 1)))
    with pytest.raises(ValueError, match=r"\(frames, 2\)"):
        pose_channels(skeleton, [(0, 0), (0, 1)], np.zeros((1, 3)))


def test_posed_skeleton_end_to_end(skeleton):
    # Turn the root a quarter about Z and zero the spine's rest rotation: the
    # spine's offset (0, 0.5, 0) then points along -X, and the tip's
    # (0, 0.25, 0) follows it. Tip scale does not move the tip itself.
    keys = [(-1, 5), (0, 3), (0, 4), (0, 5)]
    pose, missing = pose_channels(skeleton, keys, np.array([[Q, 0, 0, 0]]))
    joints = joint_positions(world_matrices(local_matrices(pose), skeleton.parents))
    np.testing.assert_allclose(joints[0], [[0, 1, 0], [-0.5, 1, 0], [-0.75, 1, 0]], atol=1e-15)
    assert missing == []


# ----------------------------------------------------------------------------
# Pose and Figure: one value for N frames, checked against poses worked out by hand.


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


def placed_skeleton():
    return parse_skeleton({"name": "s", "placement": [[2, 0, 0, 0], [0, 2, 0, 0], [0, 0, 2, 0], [0, 0, 0, 1]],
                           "bones": [{"name": "root", "index": -1, "parent": None, "translation": [0, 0, 0],
                                      "draw": False},
                                     {"name": "hip", "index": 0, "parent": "root", "translation": [0, 1, 0]},
                                     {"name": "knee", "index": 1, "parent": "hip", "translation": [0, -0.5, 0]}]})


def test_rest_pose_is_placed_unless_asked_not_to_be():
    s = placed_skeleton()
    np.testing.assert_allclose(Pose.rest(s).joints()[0], [[0, 0, 0], [0, 2, 0], [0, 1, 0]])
    np.testing.assert_allclose(Pose.rest(s, placed=False).joints()[0], [[0, 0, 0], [0, 1, 0], [0, 0.5, 0]])


def test_drawn_figure_is_a_figure_that_unpacks_as_four():
    s = placed_skeleton()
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
