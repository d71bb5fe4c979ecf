"""The floor reaches the horizon from every camera angle: geometry, and rows of rendered pixels."""

import math

import numpy as np
import pytest

from preview.figure import FAR_GROUND_COLOR, GROUND_COLORS, ground_grid, horizon_ring
from preview.render import FigureRenderer, RenderOptions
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


@pytest.mark.parametrize("elevation", [0.0, 5.0, 15.0, 45.0, 80.0])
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
