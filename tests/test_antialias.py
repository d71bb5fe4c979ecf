"""Edge smoothing (preview.render.antialias) on pictures drawn by hand, and its box (preview.view.camera.screen_box)."""

import math

import numpy as np
import pytest

from preview.render.antialias import edge_pixels, luma, smooth_edges
from preview.view.camera import fit_camera, screen_box
from support.projection import perspective, project

WHITE, BLACK = (240, 240, 240), (20, 20, 20)


def half_plane(height=64, width=64, slope=0.2, offset=20.5, colors=(WHITE, BLACK)):
    """Aliased picture: ``colors[1]`` where the pixel centre lies below y = offset + slope·x, and the
    exact share of each pixel below that line (its coverage), from the line's integral."""
    x = np.arange(width)[None, :]
    y = np.arange(height)[:, None]
    inside = (y + 0.5) > offset + slope * (x + 0.5)
    img = np.where(inside[..., None], np.array(colors[1], np.uint8), np.array(colors[0], np.uint8))
    # Coverage of pixel row y: the part of [y, y+1] below the line, averaged over the pixel's width.
    xs = x + np.linspace(0.0, 1.0, 65)[:, None, None]           # 65 samples across each pixel
    line = offset + slope * xs
    coverage = np.clip((y + 1) - line, 0.0, 1.0).mean(axis=0)
    return img.astype(np.uint8), coverage


def coverage_error(img, coverage, colors=(WHITE, BLACK)):
    """Absolute error of the picture's apparent coverage (from its green level) against the exact one,
    summed down each column and averaged over the columns (away from the picture's border)."""
    g0, g1 = colors[0][1], colors[1][1]
    apparent = (img[..., 1].astype(float) - g0) / (g1 - g0)
    return np.abs(apparent - coverage)[4:-4, 4:-4].sum(axis=0).mean()


def test_a_flat_or_softly_shaded_picture_is_left_alone():
    flat = np.full((40, 50, 3), 200, np.uint8)
    assert np.array_equal(smooth_edges(flat), flat)
    # The floor's checker: 23 levels apart, blurred over a few pixels, below the edge threshold.
    ramp = np.repeat(np.linspace(196, 219, 50).astype(np.uint8)[None, :, None], 40, axis=0).repeat(3, axis=2)
    checker = np.where((np.arange(50) // 25 % 2)[None, :, None] == 1, 196, 219).astype(np.uint8)
    checker = np.broadcast_to(checker, (40, 50, 3)).copy()
    for img in (ramp, checker):
        assert edge_pixels(luma(img)).size == 0
        assert np.array_equal(smooth_edges(img), img)


@pytest.mark.parametrize("slope", [0.1, 0.2, 0.45, -0.3])
def test_a_staircase_edge_comes_closer_to_the_true_coverage(slope):
    img, coverage = half_plane(slope=slope, offset=30.5 if slope < 0 else 12.5)
    before = coverage_error(img, coverage)
    after = coverage_error(smooth_edges(img), coverage)
    assert before > 0.2                       # aliased: pixels are all or nothing
    assert after < 0.6 * before, (before, after)


def test_steep_edges_are_smoothed_as_well_as_flat_ones():
    img, coverage = half_plane(slope=0.2, offset=12.5)
    turned = np.ascontiguousarray(img.transpose(1, 0, 2))
    a = coverage_error(smooth_edges(img), coverage)
    b = coverage_error(smooth_edges(turned), coverage.T)
    assert abs(a - b) < 0.02


def test_blends_only_mix_colours_that_meet():
    red, blue = (213, 94, 0), (0, 114, 178)
    img, _ = half_plane(slope=0.3, offset=10.5, colors=(red, blue))
    out = smooth_edges(img).astype(float)
    a, b = np.array(red, float), np.array(blue, float)
    t = ((out - a) @ (b - a)) / ((b - a) @ (b - a))
    residual = np.linalg.norm(out - (a + t[..., None] * (b - a)), axis=-1)
    assert residual.max() < 1.5                       # every pixel on the segment red–blue: no new hues
    assert 5 < len(np.unique(out.reshape(-1, 3), axis=0)) < 40
    assert ((t > 0.05) & (t < 0.95)).sum() > 20        # and there are blends


def test_box_limits_the_work_and_matches_the_whole_picture_inside():
    img, _ = half_plane(slope=0.2, offset=12.5)
    whole = smooth_edges(img)
    inside = smooth_edges(img, (0, 0, 64, 40))        # holds the whole edge (rows 12..26)
    assert np.array_equal(inside, whole)
    cut = smooth_edges(img, (0, 0, 32, 64))
    assert np.array_equal(cut[:, 32:], img[:, 32:])   # outside the box: as drawn
    assert not np.array_equal(cut[:, :32], img[:, :32])
    assert np.array_equal(smooth_edges(img, (100, 100, 120, 120)), img)
    assert not np.shares_memory(smooth_edges(img), img)
    again = img.copy()
    assert smooth_edges(again, out=again) is again and np.array_equal(again, whole)   # in place, same result


def test_the_input_is_not_changed_and_shapes_are_checked():
    img, _ = half_plane()
    copy = img.copy()
    smooth_edges(img)
    assert np.array_equal(img, copy)
    with pytest.raises(ValueError):
        smooth_edges(img[..., 0])


def test_screen_box_holds_every_projected_point():
    rng = np.random.default_rng(4)
    points = rng.normal(size=(50, 3)) * (0.3, 0.8, 0.3) + (0, 1, 0)
    yfov, size = math.radians(35.0), (320, 240)
    pose = fit_camera(points, azimuth_deg=30, elevation_deg=20, yfov=yfov, aspect=size[0] / size[1])
    box = screen_box(points, pose, yfov=yfov, size=size, margin=0)
    ndc = project(points, pose, perspective(yfov, size[0] / size[1], 0.01, 100.0))
    px = (ndc[:, 0] + 1) / 2 * size[0]
    py = (1 - ndc[:, 1]) / 2 * size[1]
    left, top, right, bottom = box
    assert (px >= left).all() and (px <= right).all() and (py >= top).all() and (py <= bottom).all()
    assert px.min() - left < 1.5 and right - px.max() < 2.5          # tight, not the whole picture
    grown = screen_box(points, pose, yfov=yfov, size=size, pad=0.1, margin=3)
    assert grown[0] < left - 3 and grown[2] > right + 3
    behind = np.vstack([points, pose[:3, 3] + pose[:3, 2]])            # a point behind the camera
    assert screen_box(behind, pose, yfov=yfov, size=size) is None


def test_smoothing_in_a_second_thread_gives_the_same_frames_in_order():
    from preview.render.antialias import smooth_frames

    pictures = [half_plane(slope=s, offset=12.5)[0] for s in (0.1, 0.2, 0.3, 0.4, 0.5)]
    boxes = [None, (0, 0, 64, 40), None, (0, 0, 32, 64), None]
    expected = [smooth_edges(p, b) for p, b in zip(pictures, boxes)]
    got = list(smooth_frames(zip([p.copy() for p in pictures], boxes), ahead=2))     # smoothed in place
    assert len(got) == 5 and all(np.array_equal(a, b) for a, b in zip(got, expected))
    stream = smooth_frames(zip([p.copy() for p in pictures], boxes))
    assert np.array_equal(next(stream), expected[0])
    stream.close()                                     # stopping early leaves no thread behind
