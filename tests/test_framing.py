"""The default camera keeps a travelling figure large: which motions are followed, and how large
the figure then is in every frame, measured on its projected joints (:func:`preview.camera.project`)."""

import numpy as np
import pytest

from preview.camera import perspective, project, should_follow, travel_and_extent
from preview.render import RenderOptions, _plan
from preview.synthetic import walker

FPS = 30.0


def _smoothstep(frames: int, start: int, end: int) -> np.ndarray:
    """(frames,) 0 before ``start``, 1 after ``end``, a smooth ramp between."""
    x = np.clip((np.arange(frames) - start) / (end - start), 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _in_place(frames: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The synthetic walker with its root held over the origin: the gait without the travel."""
    positions, parents, colors = walker(frames, 21)
    positions[..., [0, 2]] -= positions[:, :1, [0, 2]]
    return positions, parents, colors


def _turn(points: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """``points`` (F, B, 3) turned about +Y through each frame's ``heading`` (F,) radians
    (0 faces +Z, as the walker does; positive turns towards +X)."""
    c, s = np.cos(heading)[:, None], np.sin(heading)[:, None]
    out = points.copy()
    out[..., 0] = c * points[..., 0] + s * points[..., 2]
    out[..., 2] = -s * points[..., 0] + c * points[..., 2]
    return out


def straight_walk(frames: int = 150):
    """5 s at 1.2 m/s along +Z."""
    return walker(frames, 21)


def lunge(frames: int = 60):
    """A pounce-like lunge: stand, then throw the body 1.6 m forward in a third of a second,
    pitched forward 30° about the hips at the end of it, and hold."""
    positions, parents, colors = _in_place(frames)
    ramp = _smoothstep(frames, 20, 30)
    pitch = np.radians(30.0) * ramp
    hips = positions[:, :1].copy()
    local = positions - hips
    y, z = local[..., 1].copy(), local[..., 2].copy()       # forward pitch: head towards +Z
    c, s = np.cos(pitch)[:, None], np.sin(pitch)[:, None]
    local[..., 1], local[..., 2] = c * y - s * z, s * y + c * z
    hips[:, 0, 2] += 1.6 * ramp
    hips[:, 0, 1] -= 0.35 * ramp
    return local + hips, parents, colors


def forward_jump(frames: int = 75):
    """Crouch, jump 1.5 m forward and 0.6 m up, land, crouch, stand."""
    positions, parents, colors = _in_place(frames)
    hips = positions[:, :1].copy()
    local = positions - hips
    t = np.arange(frames)
    flight = np.clip((t - 25) / 20.0, 0.0, 1.0)
    crouch = np.exp(-((t - 22) / 5.0) ** 2) + np.exp(-((t - 48) / 5.0) ** 2)
    local[..., 1] *= 1.0 - 0.35 * crouch[:, None]
    hips[:, 0, 1] *= 1.0 - 0.35 * crouch
    hips[:, 0, 2] += 1.5 * flight
    hips[:, 0, 1] += 0.6 * 4.0 * flight * (1.0 - flight)
    return local + hips, parents, colors


def figure_eight(frames: int = 270, size: float = 2.0):
    """A 9 s walk along a figure of eight (a lemniscate of Gerono, ``size`` metres per lobe),
    facing the way it goes."""
    positions, parents, colors = _in_place(frames)
    s = 2.0 * np.pi * np.arange(frames) / frames
    path = np.column_stack([size * np.sin(s), size * np.sin(s) * np.cos(s)])          # x, z
    tangent = np.gradient(path, axis=0)
    heading = np.unwrap(np.arctan2(tangent[:, 0], tangent[:, 1]))
    out = _turn(positions, heading)
    out[..., 0] += path[:, 0, None]
    out[..., 2] += path[:, 1, None]
    return out, parents, colors


TRAVELLING = {"walk": straight_walk, "lunge": lunge, "jump": forward_jump, "figure-eight": figure_eight}


def picture_spans(positions, parents, colors, options) -> np.ndarray:
    """(F, 2): the figure's width and height in each frame as shares of the picture's,
    from its projected joints, with the cameras the renderer would use."""
    view = _plan(positions, parents, colors, None, options)
    projection = perspective(view.yfov, view.width / view.height, view.znear, view.zfar)
    poses = np.broadcast_to(view.poses, (len(positions), 4, 4))
    ndc = np.stack([project(positions[f], poses[f], projection) for f in range(len(positions))])
    assert np.abs(ndc[..., :2]).max() <= 1.0, "a joint leaves the picture"
    return np.ptp(ndc[..., :2], axis=1) / 2.0


def test_travel_is_the_root_path_and_extent_the_largest_footprint_of_one_frame():
    # Two joints, three frames, numbers chosen by hand: the root goes 3 m along X and 4 m along Z
    # (a 5 m box diagonal); the second joint is 0.6 m to the side and 0.8 m ahead of it (a 1 m
    # footprint) in one frame and on top of it, 1.7 m up, in the others.
    positions = np.zeros((3, 2, 3))
    positions[:, 0] = [[0.0, 0.9, 0.0], [1.0, 0.9, 2.0], [3.0, 0.9, 4.0]]
    positions[:, 1] = positions[:, 0] + [[0.0, 1.7, 0.0], [0.6, 0.0, 0.8], [0.0, 1.7, 0.0]]
    travel, extent = travel_and_extent(positions)
    assert np.isclose(travel, 5.0) and np.isclose(extent, 1.0)
    # Over all frames relative to the root the box would be 0.6 × 1.7 × 0.8 (2.0 m): a jump's
    # height and a stride's reach in different frames are not one frame's size.
    assert should_follow(positions)
    # A thin upright figure (a pole) is taken as at least a quarter of its height across.
    pole = np.zeros((2, 2, 3))
    pole[:, 1, 1] = 2.0
    pole[1, :, 0] = 0.3
    assert np.isclose(travel_and_extent(pole)[1], 0.5) and not should_follow(pole)


@pytest.mark.parametrize("name", TRAVELLING)
def test_travelling_motions_are_followed_and_the_same_motions_in_place_are_not(name):
    positions, _, _ = TRAVELLING[name]()
    assert should_follow(positions)
    in_place = positions.copy()
    in_place[..., [0, 2]] -= positions[:, :1, [0, 2]]
    assert not should_follow(in_place)


CASES = [(name, az, el) for name in TRAVELLING for az in (0.0, 45.0, 90.0, 180.0) for el in (0.0, 15.0, 30.0)]


@pytest.mark.parametrize(("name", "azimuth", "elevation"), CASES)
def test_a_travelling_figure_is_at_least_40_percent_of_the_picture_height_in_every_frame(name, azimuth, elevation):
    positions, parents, colors = TRAVELLING[name]()
    options = RenderOptions(size=(240, 240), azimuth=azimuth, elevation=elevation)
    height = picture_spans(positions, parents, colors, options)[:, 1]
    assert height.min() >= 0.40, f"the figure is {height.min():.0%} of the picture's height in frame {height.argmin()}"


def _bundled(name: str):
    from conftest import ROOT
    from preview.mot import read_mot
    from preview.pipeline import drawn_figure, pose_motion
    from preview.skeleton import load_skeleton

    skeleton = load_skeleton(ROOT / "assets" / "skeletons" / f"{name.split('_')[0]}.json")
    return drawn_figure(pose_motion(read_mot(ROOT / "assets" / "motions" / f"{name}.mot"), skeleton, warn=None),
                        skeleton)[:3]


@pytest.mark.parametrize("azimuth", [0.0, 45.0, 90.0, 180.0, 270.0])
def test_the_bundled_jump_is_large_from_every_side(azimuth):
    positions, parents, colors = _bundled("humanoid_jump")
    height = picture_spans(positions, parents, colors, RenderOptions(size=(240, 240), azimuth=azimuth))[:, 1]
    assert height.min() >= 0.40, f"{height.min():.0%} in frame {height.argmin()}"


@pytest.mark.parametrize("azimuth", [0.0, 90.0, 180.0])
def test_the_bundled_pounce_is_large(azimuth):
    """The wolf is longer than it is tall: from the side (0, 180) the picture's width is what
    limits it, so its larger span is what is measured."""
    positions, parents, colors = _bundled("wolf_pounce")
    spans = picture_spans(positions, parents, colors, RenderOptions(size=(240, 240), azimuth=azimuth))
    assert spans.max(axis=1).min() >= 0.40, f"{spans.max(axis=1).min():.0%}"
