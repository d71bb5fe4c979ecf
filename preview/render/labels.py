"""Bone names written next to their joints, over the rendered picture.

    pixels (H, W, 3) uint8, joints (B, 3), camera ──draw_labels──▶ pixels with names

Composited with Pillow after the GL read-back (and after smoothing, so the
letters stay crisp): text is no GL geometry, and a preview needs it only
when asked (``--labels``). Each name sits to the right of its joint, dark
with a light outline so it reads on the floor and on the figure; a name
whose place is taken by one already written is left out rather than
overprinted, joints nearer the camera first.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator

import numpy as np

TEXT, OUTLINE = (30, 30, 30), (250, 250, 250)


def joint_pixels(points, pose, *, yfov: float, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Where joints ``points`` (B, 3) appear from camera ``pose`` (4, 4): ``(xy (B, 2) pixels, x right and
    y down from the top-left corner; depth (B,) metres in front of the camera, <= 0 behind it)``."""
    width, height = size
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    local = (pts - pose[:3, 3]) @ pose[:3, :3]
    depth = -local[:, 2]
    focal = (height / 2.0) / math.tan(yfov / 2.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = width / 2.0 + focal * local[:, 0] / depth
        y = height / 2.0 - focal * local[:, 1] / depth
    return np.column_stack([x, y]), depth


def draw_labels(pixels: np.ndarray, xy: np.ndarray, depth: np.ndarray, names: list[str],
                offset: float = 4.0) -> np.ndarray:
    """``pixels`` (H, W, 3) uint8 with ``names`` written at ``xy`` (B, 2) + ``offset`` pixels right;
    joints behind the camera (``depth`` <= 0) or outside the picture get none. A new array."""
    from PIL import Image, ImageDraw, ImageFont

    height, width = pixels.shape[:2]
    image = Image.fromarray(np.ascontiguousarray(pixels, dtype=np.uint8))
    draw = ImageDraw.Draw(image)
    font = ImageFont.load_default()
    taken: list[tuple[float, float, float, float]] = []
    for b in np.argsort(depth):
        x, y = xy[b]
        if not (depth[b] > 0 and 0 <= x < width and 0 <= y < height):
            continue
        left, top, right, bottom = draw.textbbox((x + offset, y), names[b], font=font, anchor="lm", stroke_width=1)
        if any(left < r and l < right and top < bt and t < bottom for l, t, r, bt in taken):
            continue
        taken.append((left, top, right, bottom))
        draw.text((x + offset, y), names[b], fill=TEXT, font=font, anchor="lm", stroke_width=1, stroke_fill=OUTLINE)
    return np.asarray(image)


def labelled(frames: Iterable[np.ndarray], renderer, names: list[str],
             indices: Iterable[int] | None = None, positions=None) -> Iterator[np.ndarray]:
    """``frames`` of ``renderer`` (a :class:`preview.render.stick.FigureRenderer` or
    :class:`preview.render.MeshRenderer`, frames ``indices``, default all in order) with
    each joint's name from ``names`` at its place seen by the renderer's camera.

    ``positions``: (F, B, 3) the joints that ``names`` (B) name, world metres; default
    the stick figure's own drawn joints (``renderer.positions``). A mesh renderer's
    points are the corners of the mesh's boxes, so its caller passes the skeleton's
    drawn joints (:func:`preview.render.motion.drawn_figure`).
    """
    view = renderer.view
    joints = renderer.positions if positions is None else np.asarray(positions, dtype=np.float64)
    order = range(renderer.frame_count) if indices is None else indices
    for frame, pixels in zip(order, frames):
        pose = view.poses[frame if len(view.poses) > 1 else 0]
        xy, depth = joint_pixels(joints[frame], pose, yfov=view.yfov, size=(view.width, view.height))
        yield draw_labels(pixels, xy, depth, names)


def drawn_names(skeleton) -> list[str]:
    """Names of the bones the stick figure draws, in the order of :func:`preview.render.motion.drawn_figure`."""
    return [skeleton.names[b] for b in np.flatnonzero(skeleton.drawn)]
