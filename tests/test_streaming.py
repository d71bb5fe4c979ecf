"""Streamed posing: the view planned from per-frame reductions of chunks equals the all-at-once computation.

The reference below is the planning as it was done on the whole (F, B, 3) array
(camera fit and follow over every joint, clip planes from every joint's depth,
floor under the lowest sphere, radii from median bone lengths), kept here as an
independent computation; the library now reads the joints only through
``preview.view.summary`` and ``preview.view.camera.Reach``.
"""

import math
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from preview.mot.motion import Curve, Motion
from preview.mot.read import read_mot
from preview.posing.posed import PosedMotion, checked_poses, pose_motion
from preview.render.motion import _drawn_bones, drawn_figure
from preview.skeletons.loader import load_skeleton
from preview.view import camera as cam
from preview.view import follow as fc
from preview.view.figure import Figure, JointFrames, figure_size
from preview.view.ground import ground_grid, horizon_ring
from preview.view.options import RenderOptions
from preview.view.plan import HORIZON_CHECKER_MARGIN, horizon_reach, plan_view, view_summary
from preview.view.summary import summarise
from support.chains import chain as chain_file
from support.projection import clip_planes
from support.synthetic import walker

ASSETS = Path(__file__).resolve().parent.parent / "assets"

# --------------------------------------------------------------------------- the reference, on whole arrays


def old_fit(points, axes, *, tx, ty, distance, zoom, pad):
    local = points.reshape(-1, 3) @ axes
    u, v, w = local[:, 0], local[:, 1], local[:, 2]
    ax, bx = (w + u / tx).max(), (w - u / tx).max()
    ay, by = (w + v / ty).max(), (w - v / ty).max()
    cu, cv = tx * (ax - bx) / 2.0, ty * (ay - by) / 2.0
    cw = max((ax + bx) / 2.0 + pad * (1.0 + 1.0 / tx), (ay + by) / 2.0 + pad * (1.0 + 1.0 / ty))
    target_w = (w.min() + w.max()) / 2.0
    reach = max(cw - target_w, cam.MIN_DISTANCE) if distance is None else float(distance)
    pose = np.eye(4)
    pose[:3, :3] = axes
    pose[:3, 3] = axes @ np.array([cu, cv, target_w + reach / zoom])
    return pose


def old_follow(points, axes, *, root, tx, ty, distance, zoom, pad, window=fc.FOLLOW_WINDOW):
    """The per-frame arrays the follow camera smooths, from every joint of every frame at once; the
    smoothing itself (follow_camera.smooth_follow, tested in test_follow) is shared."""
    anchor = np.zeros((points.shape[0], 1, 3))
    anchor[:, 0, [0, 2]] = fc.moving_average(points[:, root, [0, 2]], window)
    local = (points - anchor) @ axes
    u, v, w = local[..., 0], local[..., 1], local[..., 2]
    extremes = np.stack([(w + u / tx).max(axis=1), (w - u / tx).max(axis=1), (w + v / ty).max(axis=1),
                         (w - v / ty).max(axis=1), w.min(axis=1), w.max(axis=1)], axis=1)
    whole = 1.0 - cam.DEFAULT_MARGIN
    span = np.maximum(np.ptp(u, axis=1) * whole / tx, np.ptp(v, axis=1) * whole / ty)
    centre = fc.smooth_follow(extremes, span, tx=tx, ty=ty, distance=distance, zoom=zoom, pad=pad, window=window)
    poses = np.broadcast_to(np.eye(4), (len(points), 4, 4)).copy()
    poses[:, :3, :3] = axes
    poses[:, :3, 3] = anchor[:, 0] + centre @ axes.T
    return poses


def old_radii(positions, parents):
    has = parents >= 0
    child, parent = np.flatnonzero(has), parents[has]
    lengths = np.zeros(len(parents))
    lengths[has] = np.median(np.linalg.norm(positions[:, child] - positions[:, parent], axis=-1), axis=0)
    local = lengths.copy()
    np.maximum.at(local, parents[has], lengths[has])
    alone = ~has
    alone[parents[has]] = False
    local[alone] = np.inf
    extent = positions.max(axis=1) - positions.min(axis=1)
    size = float(np.linalg.norm(extent, axis=1).max()) or 1.0
    return np.minimum(0.018 * size, 0.35 * local)


def old_plan(positions, parents, options):
    """Cameras, clip planes, floor height and radii, as planned from every joint at once."""
    width, height = options.size
    radii = old_radii(positions, parents)
    pad = float(radii.max())
    yfov = math.radians(options.yfov)
    ty = math.tan(yfov / 2.0) * (1.0 - cam.DEFAULT_MARGIN)
    tx = ty * width / height
    axes = cam.camera_axes(options.azimuth, options.elevation)
    fit = dict(tx=tx, ty=ty, distance=options.distance, zoom=options.zoom, pad=pad)
    follow = cam.should_follow(positions, options.root) if options.follow is None else options.follow
    if follow:
        poses = old_follow(positions, axes, root=options.root, **fit)
        seen = positions
    else:
        poses = old_fit(positions, axes, **fit)[None]
        seen = positions.reshape(-1, 3)
    gy = float((positions[..., 1] - radii[None, :]).min())
    ground = ground_grid(positions, gy, margin=HORIZON_CHECKER_MARGIN * figure_size(positions))
    depth = np.concatenate([cam.depths(poses, seen).ravel(), cam.depths(poses, ground.vertices["position"]).ravel()])
    far = float(depth.max()) + pad
    ahead = depth[depth > 0]
    near = max((float(ahead.min()) - pad) * 0.9, far * 1e-3)
    znear, zfar = near, max(far * 1.05, near * 2.0)
    ring = horizon_ring(ground, horizon_reach(poses, ground, yfov, height))
    floor = cam.nearest_floor_depth(poses, ground.height, yfov=yfov, aspect=width / height)
    znear = max(min(znear, 0.9 * floor), zfar * 1e-3)
    zfar = max(zfar, 1.05 * float(cam.depths(poses, ring[0]["position"]).max()))
    return dict(poses=poses, znear=znear, zfar=zfar, ground_y=gy, radii=radii,
                ground=ground.vertices["position"].astype(np.float64))


# --------------------------------------------------------------------------- motions


def travelling(frames=300):
    positions, parents, colors = walker(frames, 21)
    return positions, parents, colors


def asset(motion, skeleton):
    skeleton = load_skeleton(str(ASSETS / "skeletons" / skeleton))
    motion = read_mot(str(ASSETS / "motions" / motion))
    return motion, skeleton


def streamed(motion, skeleton, chunk_frames):
    posed = PosedMotion(motion, skeleton)
    posed.chunk_frames = chunk_frames
    keep, parents, colors, radii = _drawn_bones(skeleton)
    shown = posed.drawn(keep)
    shown.chunk_frames = chunk_frames
    return Figure(shown, parents, colors, None)


def close(a, b, tol=1e-9):
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    scale = max(1.0, float(np.abs(b).max(initial=0.0)))
    np.testing.assert_allclose(a, b, rtol=0, atol=tol * scale)


OPTIONS = [RenderOptions(size=(320, 240)), RenderOptions(size=(200, 300), azimuth=60, elevation=35, follow=True),
           RenderOptions(size=(64, 64), azimuth=180, elevation=-10, zoom=1.7),
           RenderOptions(size=(128, 96), azimuth=90, follow=True, distance=4.0)]


@pytest.mark.parametrize("options", OPTIONS, ids=lambda o: f"az{o.azimuth}-follow{o.follow}")
@pytest.mark.parametrize("case", ["wolf_trot", "humanoid_jump", "walker"])
def test_streamed_views_equal_the_all_at_once_computation(case, options):
    if case == "walker":
        positions, parents, colors = travelling()
        figure = Figure(positions, parents, colors, None)
    else:
        motion, skeleton = asset(f"{case}.mot", "wolf.json" if case.startswith("wolf") else "humanoid.json")
        positions = drawn_figure(pose_motion(motion, skeleton, warn=None), skeleton).positions
        parents = _drawn_bones(skeleton)[1]
        figure = streamed(motion, skeleton, chunk_frames=7)      # chunk edges inside every window
    reference = old_plan(np.asarray(positions), parents, options)
    view = plan_view(figure, options=options)
    assert view.poses.shape == reference["poses"].shape
    close(view.poses, reference["poses"])
    close([view.znear, view.zfar, view.ground_y], [reference["znear"], reference["zfar"], reference["ground_y"]])
    close(view.radii, reference["radii"], tol=1e-12)
    close(view.ground.vertices["position"], reference["ground"])


def test_fit_and_follow_camera_keep_their_array_signatures():
    positions, _, _ = travelling(120)
    axes = cam.camera_axes(30, 20)
    ty = math.tan(0.3) * (1 - cam.DEFAULT_MARGIN)
    fit = dict(tx=ty * 1.5, ty=ty, distance=None, zoom=1.0, pad=0.05)
    close(cam.fit_camera(positions, azimuth_deg=30, elevation_deg=20, yfov=0.6, aspect=1.5, pad=0.05),
          old_fit(positions, axes, **fit))
    close(fc.follow_camera(positions, azimuth_deg=30, elevation_deg=20, yfov=0.6, aspect=1.5, pad=0.05),
          old_follow(positions, axes, root=0, **fit))


def test_a_camera_among_the_joints_gets_its_near_plane_from_the_joints_themselves():
    """With --distance inside the figure some joints are behind the camera: the extremes alone cannot
    give the nearest joint ahead, so the planner reads the chunks again; still the old planes."""
    positions, parents, colors = travelling(60)
    options = RenderOptions(size=(100, 100), distance=0.05, follow=False, ground=False)
    view = plan_view(positions, parents, colors, None, options)
    radii = old_radii(positions, parents)
    pose = view.poses
    depth = cam.depths(pose, positions.reshape(-1, 3)).ravel()
    assert (depth < 0).any() and (depth > 0).any()
    near, far = clip_planes(pose, positions.reshape(-1, 3), pad=float(radii.max()))
    close([view.znear, view.zfar], [near, far])


def test_median_bone_lengths_survive_chunking_when_lengths_change():
    """A bone whose length changes keeps its per-frame lengths: the median is np.median's, exactly."""
    rng = np.random.default_rng(3)
    frames, joints = 50, 6
    parents = np.array([-1, 0, 1, 2, 0, 4])
    positions = rng.normal(size=(frames, joints, 3))
    positions[:, 4] = positions[:, 0] + (0.0, 1.0, 0.0)      # a bone of constant length 1
    # A bone that takes three lengths (tallied as counts), one of them only after the first chunks.
    positions[:, 5] = positions[:, 4] + np.where(np.arange(frames) < 20, 0.5,
                                                 rng.choice([0.25, 0.5, 0.75], frames))[:, None] * (1, 0, 0)
    for step in (1, 7, 50):
        chunks = ((f, positions[f:f + step]) for f in range(0, frames, step))
        lengths = summarise(chunks, parents).lengths
        expected = np.zeros(joints)
        child = np.flatnonzero(parents >= 0)
        expected[child] = np.median(np.linalg.norm(positions[:, child] - positions[:, parents[child]], axis=-1),
                                    axis=0)
        np.testing.assert_array_equal(lengths, expected)


def test_median_bone_lengths_of_a_motion_beyond_the_budget_come_from_a_sample(monkeypatch):
    """Past the budget every other kept frame goes: a rigid bone keeps its length to rounding, a
    stretching one gets the median of evenly spaced frames."""
    monkeypatch.setattr("preview.view.summary.LENGTHS_BUDGET", 100)
    frames = 1000
    t = np.arange(frames)
    positions = np.zeros((frames, 3, 3))
    positions[:, 1] = np.column_stack([np.cos(t), np.sin(t), np.zeros(frames)]) * 0.3      # turning, length 0.3
    positions[:, 2] = positions[:, 1] + (1.0 + t / frames)[:, None] * (0, 1, 0)            # stretching 1 -> 2
    lengths = summarise(((f, positions[f:f + 64]) for f in range(0, frames, 64)), np.array([-1, 0, 1])).lengths
    assert lengths[1] == pytest.approx(0.3, rel=1e-12)
    assert lengths[2] == pytest.approx(1.5, abs=0.01)


def test_joint_frames_serve_any_frame_a_chunk_at_a_time():
    motion, skeleton = asset("wolf_trot.mot", "wolf.json")
    whole = pose_motion(motion, skeleton, warn=None)
    posed = PosedMotion(motion, skeleton)
    posed.chunk_frames = 4
    frames = JointFrames(posed)
    assert frames.shape == whole.shape
    for f in [0, 3, 4, 17, 2, len(whole) - 1, -1]:
        np.testing.assert_array_equal(frames[f], whole[f])
    with pytest.raises(IndexError):
        frames[len(whole)]


def chain(bones):
    from preview.skeletons.schema import parse_skeleton

    return parse_skeleton(chain_file(bones))


def planning_peak(frames: int, bones: int, chunk: int) -> int:
    """Peak traced bytes of the first pass (checks, reductions) and the plan of a rotating chain."""
    skeleton = chain(bones)
    motion = Motion(frames, True, [Curve.make(b, "full", "rotation.z", [0, frames - 1], [0.0, 0.5])
                                   for b in range(bones - 1)])
    options = RenderOptions(size=(16, 16))
    keep, parents, colors, radii = _drawn_bones(skeleton)
    posed = PosedMotion(motion, skeleton)
    shown = posed.drawn(keep)
    posed.chunk_frames = shown.chunk_frames = chunk
    figure = Figure(shown, parents, colors, radii)
    tracemalloc.start()
    try:
        chunks = ((first, joints[:, keep]) for first, _, joints in checked_poses(posed, warn=None))
        view = plan_view(figure, options=options, summary=view_summary(figure, options, chunks))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert view.poses.shape == (1, 4, 4)
    return peak


@pytest.mark.slow
def test_planning_memory_is_flat_in_the_frame_count(monkeypatch):
    """400 and then 1 600 frames of a 129-bone chain, posed 100 frames at a time: the 1 200 frames more
    would be 3.5 MiB of joints (3 096 bytes a frame); the peak grows only by the O(F) reductions
    (about 150 bytes a frame)."""
    monkeypatch.setattr("preview.view.summary.LENGTHS_BUDGET", 2**14)     # as a long motion meets the real one
    bones = 129
    small, large = planning_peak(400, bones, 100), planning_peak(1600, bones, 100)
    assert large - small < 0.25 * 1200 * bones * 24, f"{(large - small) / 2**20:.1f} MiB more"


def test_a_renderer_fed_chunk_by_chunk_draws_the_pictures_of_the_whole_array():
    """The stick-figure renderer reading a PosedMotion 5 frames at a time (palette-style jumps included)
    draws exactly what it draws from the joints held whole."""
    from preview.render.motion import figure_renderer

    motion, skeleton = asset("wolf_trot.mot", "wolf.json")
    times = np.arange(0, 24, 1.5)
    options = RenderOptions(size=(48, 40), azimuth=30)
    whole = pose_motion(motion, skeleton, times, warn=None)
    posed = PosedMotion(motion, skeleton, times)
    posed.chunk_frames = 5
    with figure_renderer(whole, skeleton, options, warn=None) as held, \
            figure_renderer(posed, skeleton, options, warn=None) as streamed_renderer:
        assert streamed_renderer.positions.source.chunk_frames == 5
        order = [7, 2, 15, *range(len(times))]
        for a, b in zip(held.frames(order), streamed_renderer.frames(order)):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(held.view.poses, streamed_renderer.view.poses)
