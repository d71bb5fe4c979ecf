"""The floor under a figure: a checkerboard quad at the lowest joint, and the plain floor out to the horizon.

    world positions (F, B, 3) + radii ──ground_y──▶ height ──ground_grid──▶ Ground (quad, checker texture)
    corners, tile, height ──ground_quad──▶ the same Ground again (a floor placed before)
    Ground + reach ──horizon_ring (haze_color)──▶ vertices (V,) VERTEX, faces (T, 3)

Pure numpy, no GL; meshes are :data:`preview.view.figure.VERTEX` records like the
figure's. Units are metres, Y up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from preview.view.figure import VERTEX, figure_size


def nice_step(x: float) -> float:
    """The largest of 1, 2, 2.5, 5 × 10^k not above ``x`` (grid spacings people can read)."""
    if not x > 0:
        return 1.0
    k = math.floor(math.log10(x))
    for m in (5.0, 2.5, 2.0, 1.0):
        if m * 10.0 ** k <= x:
            return m * 10.0 ** k
    return 10.0 ** k


#: Ground tiles: about a quarter of the figure's size, at most this many per side.
MAX_TILES_PER_SIDE = 200
GROUND_COLORS = ((0.86, 0.86, 0.86), (0.77, 0.78, 0.79))
#: Texels per tile of the checkerboard texture: with bilinear filtering a tile's
#: edge is blurred over 1/16 of the tile, a few pixels on the nearest tiles.
TEXELS_PER_TILE = 16


def ground_y(positions: np.ndarray, radii: np.ndarray) -> float:
    """Height of the ground: the lowest point of any joint sphere over the whole motion."""
    return float((positions[..., 1] - radii[None, :]).min())


@dataclass(frozen=True)
class Ground:
    """A checkerboard floor: one quad and a texture that repeats every two tiles.

    One textured quad instead of two triangles per tile: llvmpipe pays per
    triangle for triangles that cover much of the picture (about 2 ms a
    frame for a few hundred tiles at 480 × 480), and the filtered texture
    softens the tiles' edges for free.
    """

    vertices: np.ndarray   # (4,) VERTEX, corners at y = height, normals +Y, colours white
    uv: np.ndarray         # (4, 2) texture coordinates: world x, z in units of two tiles
    faces: np.ndarray      # (2, 3) uint32, counter-clockwise seen from above
    texture: np.ndarray    # (2·TEXELS_PER_TILE, 2·TEXELS_PER_TILE, 3) uint8: 2 × 2 tiles
    tile: float            # metres
    height: float          # metres


def ground_grid(positions: np.ndarray, height: float, *, tile: float | None = None,
                margin: float | None = None, colors=GROUND_COLORS) -> Ground:
    """A checkerboard floor at ``y = height`` under a whole motion (:class:`Ground`).

    It covers the horizontal (X, Z) extent of every joint over all frames plus
    ``margin`` (default: one figure size) on each side. Tiles are ``tile``
    metres (default: a round number near a quarter of the figure's size) and
    sit on multiples of ``tile`` in world space, so a travelling figure can be
    seen to move against them. ``colors``: the two tiles' display RGB in 0..1.
    """
    size = figure_size(positions)
    if tile is None:
        tile = nice_step(size / 4.0)
    if margin is None:
        margin = size
    xz = positions[..., [0, 2]].reshape(-1, 2)
    lo, hi = xz.min(axis=0) - margin, xz.max(axis=0) + margin
    while np.any((hi - lo) / tile > MAX_TILES_PER_SIDE):
        tile *= 2.0
    lo, hi = np.floor(lo / tile) * tile, np.ceil(hi / tile) * tile
    return ground_quad(lo, hi, tile, height, colors)


def ground_quad(lo, hi, tile: float, height: float, colors=GROUND_COLORS) -> Ground:
    """The checkerboard floor from (x, z) corner ``lo`` to ``hi`` (metres) at ``y = height``, tiles of
    ``tile`` metres: what :func:`ground_grid` places, or a floor placed before (a golden set's)."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    corners = np.array([[lo[0], lo[1]], [lo[0], hi[1]], [hi[0], hi[1]], [hi[0], lo[1]]])  # ccw from +Y
    vertices = np.zeros(4, dtype=VERTEX)
    vertices["position"] = np.column_stack([corners[:, 0], np.full(4, height), corners[:, 1]])
    vertices["normal"] = (0.0, 1.0, 0.0)
    vertices["color"] = 1.0
    i = np.arange(2 * TEXELS_PER_TILE) // TEXELS_PER_TILE
    parity = (i[:, None] + i[None, :]) % 2
    texture = np.round(np.asarray(colors, dtype=np.float64)[parity] * 255.0).astype(np.uint8)
    faces = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)
    return Ground(vertices, corners / (2.0 * tile), faces, texture, float(tile), float(height))


#: Display colour of the floor beyond the checker: the mean of the two tiles, which is
#: what the checker itself blurs to far away.
FAR_GROUND_COLOR = tuple(float(c) for c in np.mean(GROUND_COLORS, axis=0))


#: Where the plain floor has faded to its haze colour, in half-widths of the checker from its
#: centre: from the checker's edge the colour changes linearly with distance on the floor, so in
#: the picture most of the change lies just below the horizon, as haze does.
HAZE_DISTANCE_OF_CHECKER = 8.0
#: How far the haze goes from the floor's colour towards the background's: part of the way, so
#: the horizon stays a visible line (the picture's elevation reads from it) and the far floor
#: changes by 16 levels at most from the plain floor it was.
HAZE_OF_BACKGROUND = 0.4


def haze_color(background, color=FAR_GROUND_COLOR) -> tuple[float, float, float]:
    """The floor's colour at the horizon (display RGB, 0..1): ``color`` moved
    :data:`HAZE_OF_BACKGROUND` of the way towards ``background``."""
    near, far = np.asarray(color, dtype=np.float64), np.asarray(background, dtype=np.float64)
    return tuple(float(c) for c in near + HAZE_OF_BACKGROUND * (far - near))


def horizon_ring(ground: Ground, reach: float, color=FAR_GROUND_COLOR, *,
                 haze=None) -> tuple[np.ndarray, np.ndarray]:
    """The floor from the checker's edge to the horizon: ``(vertices (V,) VERTEX, faces (T, 3) uint32)``.

    A square ring in the checker's plane whose hole is exactly the checker
    quad (shared edges: no gap, no overlap to fight over depth) and whose
    outside reaches ``reach`` metres from the checker's centre on each axis.
    Plain ``color`` (display RGB, 0..1): 8 vertices, 8 triangles. With
    ``haze`` (display RGB), a second square at :data:`HAZE_DISTANCE_OF_CHECKER`
    half-widths (no farther than ``reach``) splits it: the colour goes from
    ``color`` at the checker's edge to ``haze`` there, and stays ``haze`` out
    to ``reach`` (12 vertices, 16 triangles). Normals +Y, triangles
    counter-clockwise seen from above, like the checker's.
    """
    corners = ground.vertices["position"][:, [0, 2]].astype(np.float64)   # (4, 2) x, z; ccw from +Y
    centre = corners.mean(axis=0)
    half = np.abs(corners - centre).max(axis=0)
    reach = max(float(reach), float(half.max()) * 2.0)
    squares = [corners]
    colors = [color]
    if haze is not None:
        fade = min(HAZE_DISTANCE_OF_CHECKER * float(half.max()), reach)
        squares.append(centre + np.sign(corners - centre) * fade)
        colors.append(haze)
    squares.append(centre + np.sign(corners - centre) * reach)
    colors.append(color if haze is None else haze)
    xz = np.concatenate(squares)
    vertices = np.zeros(len(xz), dtype=VERTEX)
    vertices["position"] = np.column_stack([xz[:, 0], np.full(len(xz), ground.height), xz[:, 1]])
    vertices["normal"] = (0.0, 1.0, 0.0)
    vertices["color"][:, :3] = np.repeat(np.asarray(colors, dtype=np.float64), 4, axis=0)
    vertices["color"][:, 3] = 1.0
    # Side i of a square runs from its corner i to corner i+1; between square k (inside, corners
    # 4k..4k+3) and k+1 each side is a quad of two triangles, wound like the checker's (0, 1, 2):
    # outer, inner, ... so they face +Y too.
    faces = []
    for k in range(len(squares) - 1):
        inner, outer = 4 * k, 4 * (k + 1)
        for i in range(4):
            j = (i + 1) % 4
            faces += [[outer + i, outer + j, inner + j], [outer + i, inner + j, inner + i]]
    return vertices, np.array(faces, dtype=np.uint32)
