"""The default camera keeps a travelling figure large: which motions are followed, and how large
the figure then is in every frame, measured on its projected joints (:func:`support.projection.project`)."""

import numpy as np
import pytest

from preview.view.camera import should_follow, travel_and_extent
from preview.view.options import RenderOptions
from support.travelling import (
    TRAVELLING,
    picture_spans,
)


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
    from preview.mot.read import read_mot
    from preview.posing.posed import pose_motion
    from preview.render.motion import drawn_figure
    from preview.skeletons.loader import load_skeleton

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
