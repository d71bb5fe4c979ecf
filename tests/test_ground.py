"""The floor reaches the horizon from every camera angle: geometry, and rows of rendered pixels."""

import math

import numpy as np
import pytest

from preview.render.stick import FigureRenderer
from preview.view.ground import FAR_GROUND_COLOR, GROUND_COLORS, ground_grid, horizon_ring
from preview.view.options import RenderOptions
from support.synthetic import walker

SIZE = (96, 96)
BACKGROUND = np.round(np.asarray(RenderOptions().background) * 255)


def test_the_ring_fills_exactly_what_the_checker_leaves_out():
    positions, _, _ = walker(10, 21)
    ground = ground_grid(positions, -0.05)
    vertices, faces = horizon_ring(ground, 50.0)
    inner = ground.vertices["position"]
    ring = vertices["position"].astype(float)
    assert np.array_equal(ring[:4], inner)                              # the hole is the checker quad
    assert np.allclose(ring[:, 1], -0.05)
    a, b, c = (ring[faces[:, k]] for k in range(3))
    normals = np.cross(b - a, c - a)
    assert (normals[:, 1] > 0).all()                                     # all face up, like the checker
    lo, hi = inner[:, [0, 2]].min(axis=0), inner[:, [0, 2]].max(axis=0)
    centre = (lo + hi) / 2
    outer_area = (2 * 50.0) ** 2
    # Triangles wound one way and summing to outer minus inner area: no gap and no overlap.
    assert np.isclose(normals[:, 1].sum() / 2, outer_area - np.prod(hi - lo), rtol=1e-5)
    assert np.allclose(np.abs(ring[4:, [0, 2]] - centre), 50.0)
    assert np.allclose(vertices["color"][:, :3], FAR_GROUND_COLOR)
    assert np.allclose(FAR_GROUND_COLOR, np.mean(GROUND_COLORS, axis=0))


def horizon_row(elevation_deg: float, yfov_deg: float, height: int) -> float:
    """Picture row (from the top) of the horizon for a camera looking down by ``elevation_deg``."""
    focal = (height / 2) / math.tan(math.radians(yfov_deg) / 2)
    return height / 2 - focal * math.tan(math.radians(elevation_deg))


def blank_rows(img: np.ndarray, first_row: int) -> list[int]:
    """Rows at or below ``first_row`` where more than 5 % of the pixels show the bare background."""
    bare = (np.abs(img.astype(int) - BACKGROUND).max(axis=2) <= 3).mean(axis=1)
    return [int(r) for r in np.flatnonzero(bare > 0.05) if r >= first_row]


# Level (elevation 0) is test_no_blank_band_at_the_extremes_the_command_line_accepts_on_a_long_walk's,
# from the same four sides and followed, pixel by pixel rather than row by row.
@pytest.mark.parametrize("elevation", [5.0, 15.0, 45.0, 80.0])
def test_no_blank_band_below_the_horizon(elevation):
    positions, parents, colors = walker(24, 21)
    travelling = positions + np.arange(24)[:, None, None] * np.array([0.15, 0.0, 0.05])
    row = max(0, math.ceil(horizon_row(elevation, RenderOptions().yfov, SIZE[1]) + 2))
    for azimuth, follow in ((0.0, False), (45.0, False), (90.0, False), (180.0, False), (90.0, True)):
        options = RenderOptions(size=SIZE, azimuth=azimuth, elevation=elevation, follow=follow)
        with FigureRenderer(travelling, parents, colors, options=options) as r:
            for frame in (0, 23):
                img = r.render(frame)
                assert blank_rows(img, row) == [], (azimuth, elevation, follow, frame)
                if row > 2:                                       # and the sky is still there above it
                    assert blank_rows(img, 0)[0] < row - 2


def test_without_the_horizon_floor_the_band_is_there():
    """The assertion above can fail: the checker alone stops short of the horizon."""
    positions, parents, colors = walker(24, 21)
    options = RenderOptions(size=SIZE, azimuth=90.0, elevation=5.0, horizon=False)
    with FigureRenderer(positions, parents, colors, options=options) as r:
        img = r.render(0)
    row = math.ceil(horizon_row(5.0, options.yfov, SIZE[1]) + 2)
    assert blank_rows(img, row)


def test_the_ring_fades_to_its_haze_colour_and_still_fills_exactly_the_checkers_surround():
    from preview.view.ground import HAZE_DISTANCE_OF_CHECKER, HAZE_OF_BACKGROUND, haze_color

    positions, _, _ = walker(10, 21)
    ground = ground_grid(positions, -0.05)
    inner = ground.vertices["position"][:, [0, 2]].astype(float)
    centre, half = inner.mean(axis=0), np.abs(inner - inner.mean(axis=0)).max()
    haze = haze_color((1.0, 1.0, 1.0))
    assert np.allclose(haze, np.asarray(FAR_GROUND_COLOR) + HAZE_OF_BACKGROUND * (1 - np.asarray(FAR_GROUND_COLOR)))
    vertices, faces = horizon_ring(ground, 500.0, haze=haze)
    ring = vertices["position"].astype(float)
    assert len(vertices) == 12 and len(faces) == 16
    assert np.array_equal(vertices["position"][:4], ground.vertices["position"])
    assert np.allclose(np.abs(ring[4:8, [0, 2]] - centre), HAZE_DISTANCE_OF_CHECKER * half)
    assert np.allclose(np.abs(ring[8:, [0, 2]] - centre), 500.0)
    assert np.allclose(vertices["color"][:4, :3], FAR_GROUND_COLOR) and np.allclose(vertices["color"][4:, :3], haze)
    a, b, c = (ring[faces[:, k]] for k in range(3))
    up = np.cross(b - a, c - a)[:, 1]
    lo, hi = inner.min(axis=0), inner.max(axis=0)
    assert (up > 0).all() and np.isclose(up.sum() / 2, 1000.0 ** 2 - np.prod(hi - lo), rtol=1e-5)
    # The default background gives a haze 16 levels at most from the plain floor: old golden sets still match.
    step = np.abs(np.asarray(haze_color(RenderOptions().background)) - FAR_GROUND_COLOR).max() * 255
    assert 10 < step <= 16


def floor_pixels(view, frame: int) -> tuple[np.ndarray, np.ndarray]:
    """(H, W) masks of the pixels whose rays meet the floor from above more than 2 pixels below
    the horizon, and of those that point up more than 2 pixels above it: worked out from the camera
    pose and the field of view alone, not from anything the renderer draws."""
    pose = view.poses[frame if len(view.poses) > 1 else 0]
    focal = (view.height / 2) / math.tan(view.yfov / 2)
    x = (np.arange(view.width) + 0.5 - view.width / 2) / focal
    y = -(np.arange(view.height) + 0.5 - view.height / 2) / focal
    rays = np.stack(np.broadcast_arrays(x[None, :], y[:, None], -1.0), axis=-1) @ pose[:3, :3].T   # (H, W, 3)
    slope = rays[..., 1] / np.linalg.norm(rays, axis=-1)
    above = pose[1, 3] > view.ground_y
    return (slope < -2 / focal) & above, slope > 2 / focal


@pytest.mark.slow
def test_no_blank_band_at_the_extremes_the_command_line_accepts_on_a_long_walk():
    """A 10 s walk (12 m), followed and not, from the four sides, looking slightly up, level,
    straight down and past the vertical (the picture upside down): every pixel whose ray meets
    the floor shows floor (or figure), never the bare background."""
    positions, parents, colors = walker(300, 21)
    misses = []
    for azimuth in (0.0, 45.0, 90.0, 180.0):
        for elevation in (-5.0, 0.0, 90.0) + ((135.0,) if azimuth == 0.0 else ()):
            for follow in (False, True):
                options = RenderOptions(size=(64, 64), azimuth=azimuth, elevation=elevation, follow=follow)
                with FigureRenderer(positions, parents, colors, options=options) as r:
                    for frame in (0, 299):
                        floor, sky = floor_pixels(r.view, frame)
                        bare = np.abs(r.render(frame).astype(int) - BACKGROUND).max(axis=2) <= 3
                        if (bare & floor).any():
                            misses.append((azimuth, elevation, follow, frame, int((bare & floor).sum())))
                        if sky.sum() > 200:
                            assert bare[sky].mean() > 0.5, (azimuth, elevation, follow, frame)   # the sky stays
    assert misses == []


def test_a_camera_angle_that_is_not_a_number_is_refused_in_words():
    from preview.errors import RenderError

    positions, parents, colors = walker(4, 21)
    for angle in (dict(elevation=float("nan")), dict(azimuth=float("inf"))):
        with pytest.raises(RenderError, match="finite"):
            FigureRenderer(positions, parents, colors, options=RenderOptions(size=SIZE, **angle))
