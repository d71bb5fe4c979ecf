"""Smooth a rendered frame's edges: fast approximate antialiasing (FXAA-style) in numpy.

    pixels (H, W, 3) uint8 ──smooth_edges──▶ pixels (H, W, 3) uint8

Pure numpy, no GL: the renderer reads a single-sampled frame back and this
blends the pixels along its edges. Why not in GL: llvmpipe offers 4× multisampling
only, which makes a 480 × 480 frame about 2.3× as expensive, and a full-screen
FXAA shader costs llvmpipe every texture fetch at every pixel (its SIMD lanes
run the whole shader even where nothing is an edge), 3–10× a frame. Here the
whole picture is touched only to find edges (a few integer operations per
pixel); the filter itself runs on the few thousand edge pixels.

The filter follows the steps described for FXAA (Timothy Lottes, NVIDIA,
2009–2011) [doc], with integer pixel offsets:

1. luma per pixel; a pixel is on an edge when its four neighbours' luma
   range exceeds :data:`EDGE_THRESHOLD` of the brightest of them, and at least
   :data:`EDGE_THRESHOLD_MIN` (flat areas and the ground's soft checker stay
   as they are);
2. the edge's orientation from second differences over the 3 × 3
   neighbourhood, and the side across it with the steeper gradient;
3. a walk along the edge, on the line half a pixel towards that side, in
   both directions until the luma leaves the edge's mean (up to
   :data:`SEARCH_STEPS`), gives the distance to each end of the staircase
   step: a pixel near the end of a step blends more with the other side than
   one in its middle;
4. a sub-pixel term from the 3 × 3 average catches lines thinner than a
   pixel (a distant bone, the horizon);
5. the larger of the two weights blends the pixel with its neighbour across
   the edge.

Every output colour is a mix of two neighbouring colours of the input (a
joint's with the floor's), so a GIF palette meets shades between colours it
holds anyway, not new hues.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Iterator
from concurrent.futures import ThreadPoolExecutor

import numpy as np

#: Least luma contrast (0..1) over a pixel's four neighbours that counts as an
#: edge, relative to the brightest of them, and absolutely.
EDGE_THRESHOLD = 0.166
EDGE_THRESHOLD_MIN = 0.0625
#: How far the sub-pixel term may blend a pixel towards its neighbour (FXAA's default).
SUBPIXEL = 0.75
#: Step lengths (pixels) of the walk along an edge: short near the pixel, longer farther out
#: (reach 15), as FXAA's faster presets do.
SEARCH_STEPS = (1, 2, 4, 8)

def luma(pixels: np.ndarray) -> np.ndarray:
    """The luma :func:`smooth_edges` works on: the green channel (H, W) uint8 of ``pixels`` (H, W, 3).

    FXAA's "green as luma" option [doc]: green carries most of luma (0.59 of
    it in BT.601) and costs nothing to compute, where a weighted sum is
    a third of the whole filter's time. The figure's colours differ in green
    too (left blue 114, right vermillion 94, grey 128 of 255, floor and
    background above 190).
    """
    return pixels[..., 1]


#: Border (pixels) around the luma picture, repeating its edge: as far as a walk reaches, plus one.
_BORDER = sum(SEARCH_STEPS) + 1


def edge_pixels(lum: np.ndarray) -> np.ndarray:
    """Flat indices (k,) into (H, W) of the pixels :func:`smooth_edges` filters (step 1)."""
    return _edges(np.pad(np.asarray(lum, np.int16), 1, mode="edge"), 1)[0]


def _edges(padded: np.ndarray, border: int) -> tuple[np.ndarray, np.ndarray]:
    """Edge pixels of the luma picture inside ``padded`` (``border`` pixels of repeated edge
    around it): (flat indices into the picture, flat indices into ``padded``)."""
    b = border
    m = padded[b:-b, b:-b]
    n, s = padded[b - 1:-b - 1, b:-b], padded[b + 1:padded.shape[0] - b + 1, b:-b]
    w, e = padded[b:-b, b - 1:-b - 1], padded[b:-b, b + 1:padded.shape[1] - b + 1]
    hi = np.maximum(np.maximum(np.maximum(n, s), np.maximum(w, e)), m)
    lo = np.minimum(np.minimum(np.minimum(n, s), np.minimum(w, e)), m)
    threshold = np.maximum((hi * round(EDGE_THRESHOLD * 256)) >> 8, round(EDGE_THRESHOLD_MIN * 255))
    index = np.flatnonzero(hi - lo >= threshold)
    width = m.shape[1]
    y, x = np.divmod(index, width)
    return index, (y + b) * padded.shape[1] + (x + b)


def _pad_edge(picture: np.ndarray, border: int) -> np.ndarray:
    """``np.pad(picture, border, mode="edge")`` of a 2-D picture, without np.pad's general
    machinery (3x as fast at these sizes, a tenth of the filter's time)."""
    height, width = picture.shape
    b = border
    out = np.empty((height + 2 * b, width + 2 * b), dtype=picture.dtype)
    out[b:b + height, b:b + width] = picture
    out[:b, b:b + width] = picture[0]
    out[b + height:, b:b + width] = picture[-1]
    out[:, :b] = out[:, b:b + 1]
    out[:, b + width:] = out[:, b + width - 1:b + width]
    return out


#: Flat-offset rows of the 3 × 3 neighbourhood, in the order m, n, s, w, e, nw, ne, sw, se.
_NEIGHBOURS = ((0, 0), (-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1))


def smooth_edges(pixels: np.ndarray, box: tuple[int, int, int, int] | None = None, *,
                 out: np.ndarray | None = None) -> np.ndarray:
    """``pixels`` (H, W, 3) uint8 with their edges smoothed.

    ``box``: (left, top, right, bottom) in pixels, the part of the picture
    that can hold edges (the renderer knows where it drew the figure and its
    shadow; the floor's checker is already soft); default the whole picture.
    Outside it pixels stay as they are. ``out``: where the result goes, which
    may be ``pixels`` itself (every pixel is read before any is written);
    default a new array, the input unchanged.
    """
    pixels = np.ascontiguousarray(pixels, dtype=np.uint8)
    if pixels.ndim != 3 or pixels.shape[2] != 3:
        raise ValueError(f"expected (H, W, 3) pixels, got {pixels.shape}")
    height, width = pixels.shape[:2]
    left, top, right, bottom = (0, 0, width, height) if box is None else box
    left, right = max(int(left), 0), min(int(right), width)
    top, bottom = max(int(top), 0), min(int(bottom), height)
    if out is None:
        out = pixels.copy()
    elif out is not pixels:
        out[...] = pixels
    if right - left >= 2 and bottom - top >= 2:
        _smooth(pixels, (left, top, right, bottom), out)
    return out


def smooth_frames(frames: Iterable[tuple[np.ndarray, tuple[int, int, int, int] | None]],
                  ahead: int = 2) -> Iterator[np.ndarray]:
    """:func:`smooth_edges` of each ``(pixels, box)``, in a second thread, yielded in order;
    each ``pixels`` is smoothed in place (hand over arrays nothing else uses).

    While one frame is smoothed the next is drawn: GL waits on llvmpipe's
    threads with the GIL released, so on two cores most of the smoothing
    hides behind the drawing. At most ``ahead`` frames are in flight, so
    memory stays flat.
    """
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="mot-preview-smooth") as pool:
        pending: deque = deque()
        for pixels, box in frames:
            pending.append(pool.submit(smooth_edges, pixels, box, out=pixels))   # each frame is a new array
            if len(pending) > ahead:
                yield pending.popleft().result()
        while pending:
            yield pending.popleft().result()


_PIXEL = np.dtype((np.void, 3))


def _smooth(pixels: np.ndarray, box: tuple[int, int, int, int], out: np.ndarray) -> None:
    """:func:`smooth_edges` of the ``box`` of contiguous ``pixels`` (H, W, 3) uint8, into ``out``."""
    height, width = pixels.shape[:2]
    left, top, right, bottom = box
    padded = _pad_edge(luma(pixels[top:bottom, left:right]).astype(np.int16), _BORDER)
    index, at = _edges(padded, _BORDER)
    if index.size == 0:
        return
    by, bx = np.divmod(index, right - left)
    y, x = by + top, bx + left
    index = y * width + x                                              # into the whole picture
    flat_luma = padded.ravel()
    row = padded.shape[1]
    # Luma (0..1) of each edge pixel's 3 × 3 neighbourhood, one gather: (9, k).
    offsets = np.array([dy * row + dx for dy, dx in _NEIGHBOURS])
    # (np.take gathers several times faster than fancy indexing here.)
    near = np.take(flat_luma, offsets[:, None] + at[None, :]).astype(np.float32) * np.float32(1.0 / 255.0)
    m, n, s, w, e, nw, ne, sw, se = near
    cross = near[:5]
    rng = cross.max(axis=0) - cross.min(axis=0)

    # Step 2: a horizontal edge (a change from row to row) runs along x.
    across_rows = np.abs(nw - 2 * w + sw) + 2 * np.abs(n - 2 * m + s) + np.abs(ne - 2 * e + se)
    across_cols = np.abs(nw - 2 * n + ne) + 2 * np.abs(w - 2 * m + e) + np.abs(sw - 2 * s + se)
    horizontal = across_rows >= across_cols
    before = np.where(horizontal, n, w)           # the row above / the column to the left
    after = np.where(horizontal, s, e)
    to_after = np.abs(after - m) >= np.abs(before - m)
    side = np.where(to_after, after, before)
    gradient = 0.25 * np.maximum(np.abs(before - m), np.abs(after - m))
    edge_luma = 0.5 * (side + m)
    # Flat offsets across the edge (towards the chosen side) and along it, in the padded picture.
    sign = np.where(to_after, 1, -1)
    across = np.where(horizontal, row, 1) * sign
    along = np.where(horizontal, 1, row)

    # Step 3: walk both ways along the edge line (the mean of this row and the one across),
    # both directions as one array of 2k walks; the border is wide enough that no walk
    # leaves the padded picture.
    k = index.size
    start = np.concatenate([at, at])
    step_along = np.concatenate([-along, along])
    pair = np.concatenate([across, across])
    target = np.concatenate([edge_luma, edge_luma]) * np.float32(2 * 255)   # in sums of two luma levels
    reach = np.concatenate([gradient, gradient]) * np.float32(2 * 255)
    dist = np.zeros(2 * k, dtype=np.int64)
    delta = np.zeros(2 * k, dtype=np.float32)
    active = np.ones(2 * k, dtype=bool)
    for step in SEARCH_STEPS:
        dist += step * active
        where = start + dist * step_along
        sample = (np.take(flat_luma, where) + np.take(flat_luma, where + pair)) - target   # int16 + int16 -> float32
        np.copyto(delta, sample, where=active)
        active &= np.abs(delta) < reach
        if not active.any():
            break
    d1, d2 = dist[:k], dist[k:]
    nearer = np.where(d1 < d2, delta[:k], delta[k:])
    nearest = np.minimum(d1, d2).astype(np.float32)
    # Blend only when the nearer end turns the way this pixel does (the end of the step,
    # not an edge crossing it); then the more, the closer the pixel is to that end.
    turns = (nearer < 0) != (m < edge_luma)
    edge_weight = np.where(turns, 0.5 - nearest / (d1 + d2), 0.0)

    # Step 4: the sub-pixel term.
    average = (2.0 * (n + s + w + e) + nw + ne + sw + se) / 12.0
    sub = np.clip(np.abs(average - m) / np.maximum(rng, 1e-6), 0.0, 1.0)
    sub = sub * sub * (3.0 - 2.0 * sub)
    sub = sub * sub * SUBPIXEL

    # Step 5: blend with the neighbour across the edge; at the picture's border that is the pixel itself.
    # In 1/256 steps, blended in integers: (here·(256 − w) + there·w + 128) / 256 fits in uint16.
    weight = np.round(np.maximum(edge_weight, sub) * 256.0).astype(np.uint16)[:, None]
    step_y, step_x = np.where(horizontal, sign, 0), np.where(horizontal, 0, sign)
    inside = (y + step_y >= 0) & (y + step_y < height) & (x + step_x >= 0) & (x + step_x < width)
    neighbour = index + (step_y * width + step_x) * inside
    flat = pixels.reshape(-1, 3)
    here = np.take(flat, index, axis=0).astype(np.uint16)
    there = np.take(flat, neighbour, axis=0).astype(np.uint16)
    blended = ((here * (256 - weight) + there * weight + 128) >> 8).astype(np.uint8)
    # Written as whole 3-byte pixels (a void view), which numpy scatters faster than rows of three.
    out.reshape(-1).view(_PIXEL)[index] = blended.reshape(-1).view(_PIXEL)
