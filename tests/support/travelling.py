"""Travelling motions as joint positions, and how large the figure is in each frame's picture.

    frames ──straight_walk / lunge / forward_jump / figure_eight──▶ (positions (F, B, 3), parents, colours)
    positions + RenderOptions ──picture_spans──▶ (F, 2) width and height as shares of the picture
"""

import numpy as np

from preview.view.plan import plan_view
from support.projection import perspective, project
from support.synthetic import walker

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
    view = plan_view(positions, parents, colors, None, options)
    projection = perspective(view.yfov, view.width / view.height, view.znear, view.zfar)
    poses = np.broadcast_to(view.poses, (len(positions), 4, 4))
    ndc = np.stack([project(positions[f], poses[f], projection) for f in range(len(positions))])
    assert np.abs(ndc[..., :2]).max() <= 1.0, "a joint leaves the picture"
    return np.ptp(ndc[..., :2], axis=1) / 2.0
