"""Camera placement: fit one view to a whole motion.

    world positions (F, B, 3) ──fit_camera──▶ camera pose (4, 4)
                              ──follow_camera──▶ camera poses (F, 4, 4)   (should_follow decides which)
    joint chunks ──Reach.of──▶ Reach (F, 6) per-frame extremes ──fit_reach / follow_reach──▶ the same poses

Pure numpy, no GL. A pose is a camera-to-world matrix in the OpenGL/pyrender
convention: the camera looks down its local -Z, local +X is the picture's
right and local +Y its up.

Orientation (metres, world Y up):

* azimuth 0, elevation 0 is a front view: the camera is on the +Z side looking
  towards -Z, world +X is to the right of the picture, +Y up;
* positive elevation lifts the camera and looks down on the figure;
* positive azimuth turns the camera counter-clockwise about +Y seen from
  above (right-handed): at azimuth 90 it is on the +X side looking towards
  -X, and world -Z is to the right of the picture.

The fixed fit is done once over all joints of all frames, so the camera
never jitters and every joint stays inside the picture in every frame. A
travelling motion (the root goes farther than the figure's extent) is
followed instead, along a smoothed path, at a smoothed distance.

Both fits read the joints only through six numbers per frame (a
:class:`Reach`: the largest ``w ± u/t`` and ``w ± v/t`` and the least and
largest depth ``w`` in camera axes, see :func:`_fit`), so a long motion is
fitted from its joints a chunk of frames at a time without holding them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

#: Share of the picture's half-width kept free at the tightest edge.
DEFAULT_MARGIN = 0.10
#: Metres; the closest a fitted camera gets to the middle of the figure.
MIN_DISTANCE = 0.01


def camera_axes(azimuth_deg: float = 0.0, elevation_deg: float = 15.0) -> np.ndarray:
    """Camera orientation (3, 3): columns are the picture's right, up, and the
    camera's back axis (from the figure towards the camera), in world coordinates."""
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    back = np.array([math.sin(az) * math.cos(el), math.sin(el), math.cos(az) * math.cos(el)])
    right = np.array([math.cos(az), 0.0, -math.sin(az)])
    up = np.cross(back, right)
    return np.stack([right, up, back], axis=1)


def _pose(axes: np.ndarray, position: np.ndarray) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = axes
    pose[:3, 3] = position
    return pose


def _tangents(*, yfov: float, aspect: float, zoom: float, margin: float, distance) -> tuple[float, float]:
    """Checks the framing arguments; the half-field tangents (x, y) that the margin leaves."""
    if not (0.0 < yfov < math.pi):
        raise ValueError(f"yfov must be in (0, pi) radians, got {yfov}")
    if not aspect > 0:
        raise ValueError(f"aspect must be positive, got {aspect}")
    if not zoom > 0:
        raise ValueError(f"zoom must be positive, got {zoom}")
    if not 0.0 <= margin < 1.0:
        raise ValueError(f"margin must be in [0, 1), got {margin}")
    if distance is not None and not float(distance) > 0:
        raise ValueError(f"distance must be positive, got {distance}")
    ty = math.tan(yfov / 2.0) * (1.0 - margin)
    return ty * aspect, ty


def _fit(points: np.ndarray, axes: np.ndarray, *, yfov: float, aspect: float, distance, zoom: float,
         margin: float, pad: float) -> np.ndarray:
    """Camera position (3,) that frames ``points`` (n, 3) seen along ``axes``.

    In camera axes a point is (u, v, w) (right, up, back). For a camera at
    (cu, cv, cw) the point is inside the horizontal field of view when
    ``|u - cu| <= t (cw - w)`` with ``t = tan(xfov / 2)``, i.e.
    ``cw >= w + |u - cu| / t``. The smallest such ``cw`` over all points is
    ``max(A - cu/t, B + cu/t)`` with ``A = max(w + u/t)``, ``B = max(w - u/t)``,
    least at ``cu = t (A - B) / 2`` where it is ``(A + B) / 2``: the tightest
    camera that still sees every point, centred on the extreme ones. The same
    holds vertically; the camera takes the farther of the two.
    """
    tx, ty = _tangents(yfov=yfov, aspect=aspect, zoom=zoom, margin=margin, distance=distance)
    return fit_reach(Reach.of(points.reshape(1, -1, 3), axes, tx, ty), distance=distance, zoom=zoom, pad=pad)


#: The columns of :attr:`Reach.extremes`.
REACH_COLUMNS = ("max w + u/tx", "max w - u/tx", "max w + v/ty", "max w - v/ty", "min w", "max w")


@dataclass(frozen=True)
class Reach:
    """Per-frame extremes of a figure's joints seen along one camera orientation: all a fit needs.

    ``axes``: (3, 3) :func:`camera_axes`; ``tx``, ``ty``: the half-field
    tangents the margin leaves (:func:`_tangents`). ``extremes``: (F, 6)
    float64, per frame the :data:`REACH_COLUMNS` of its joints' (u, v, w)
    in camera axes, metres. Subtracting a per-frame point from every joint
    (the follow camera's anchor) shifts each column by that point's own
    value, so the fits apply it to these numbers afterwards.
    """

    axes: np.ndarray
    tx: float
    ty: float
    extremes: np.ndarray

    @classmethod
    def of(cls, points, axes, tx: float, ty: float) -> Reach:
        """The reach of ``points`` (F, n, 3), world metres, n >= 1."""
        local = np.asarray(points, dtype=np.float64) @ axes                  # (F, n, 3): u, v, w
        u, v, w = local[..., 0], local[..., 1], local[..., 2]
        extremes = np.stack([(w + u / tx).max(axis=1), (w - u / tx).max(axis=1), (w + v / ty).max(axis=1),
                             (w - v / ty).max(axis=1), w.min(axis=1), w.max(axis=1)], axis=1)
        return cls(np.asarray(axes, dtype=np.float64), float(tx), float(ty), extremes)

    @classmethod
    def concatenate(cls, parts: Iterable[Reach]) -> Reach:
        """One reach of consecutive chunks' reaches, in order (same axes and tangents)."""
        parts = list(parts)
        return cls(parts[0].axes, parts[0].tx, parts[0].ty, np.concatenate([p.extremes for p in parts]))


def fit_reach(reach: Reach, *, distance=None, zoom: float = 1.0, pad: float = 0.0) -> np.ndarray:
    """Camera position (3,), world metres, that frames every frame of ``reach`` at once (see :func:`_fit`);
    ``distance``, ``zoom`` and ``pad`` as for :func:`fit_camera`."""
    tx, ty, axes = reach.tx, reach.ty, reach.axes
    e = reach.extremes
    ax, bx, ay, by = e[:, 0].max(), e[:, 1].max(), e[:, 2].max(), e[:, 3].max()
    w_min, w_max = e[:, 4].min(), e[:, 5].max()
    cu, cv = tx * (ax - bx) / 2.0, ty * (ay - by) / 2.0
    # A joint sphere of radius pad at depth d needs roughly pad·(1 + 1/t) more distance.
    cw = max((ax + bx) / 2.0 + pad * (1.0 + 1.0 / tx), (ay + by) / 2.0 + pad * (1.0 + 1.0 / ty))
    target_w = (w_min + w_max) / 2.0                      # middle of the figure in depth
    if distance is None:
        reach = max(cw - target_w, MIN_DISTANCE)         # a motion that is a single point still gets a view
    else:
        reach = float(distance)
    cw = target_w + reach / zoom
    return axes @ np.array([cu, cv, cw])


def fit_camera(positions, *, azimuth_deg: float = 0.0, elevation_deg: float = 15.0, distance: float | None = None,
               zoom: float = 1.0, yfov: float, aspect: float, margin: float = DEFAULT_MARGIN,
               pad: float = 0.0) -> np.ndarray:
    """A fixed camera pose (4, 4) that keeps every joint of every frame in the picture.

    ``positions``: (F, B, 3) world joint positions in metres (any (..., 3)
    array of points works). ``yfov``: vertical field of view in radians;
    ``aspect``: width / height of the picture. ``margin``: share of the
    half-picture kept free at the tightest edge. ``pad``: metres added around
    each joint (its sphere's radius). ``distance``: metres from the camera to
    the middle of the figure along the viewing axis, instead of the fitted
    one; ``zoom`` divides the distance either way (2 = twice as large).
    Orientation conventions are in the module docstring.
    """
    axes = camera_axes(azimuth_deg, elevation_deg)
    points = np.asarray(positions, dtype=np.float64)
    position = _fit(points, axes, yfov=yfov, aspect=aspect, distance=distance, zoom=zoom, margin=margin, pad=pad)
    return _pose(axes, position)


#: Output frames the follow camera averages the root's path over (about a second at 30 fps,
#: near one gait cycle, so the hips' sway and bob do not shake the picture).
FOLLOW_WINDOW = 31


def travel_and_extent(positions, root: int = 0) -> tuple[float, float]:
    """How far the root travels and how large the figure is, both in model units.

    ``positions``: (F, B, 3). Travel: the diagonal of the box the root's
    horizontal (X, Z) path covers. Extent: the diagonal of the box every joint
    covers relative to the root's horizontal position, over all frames: what
    a camera travelling with the root has to frame (a pounce's stretch and a
    jump's height count; the distance walked does not).
    """
    points = np.asarray(positions, dtype=np.float64)
    path = points[:, root, [0, 2]]
    relative = points.copy()
    relative[..., [0, 2]] -= path[:, None, :]
    travel = float(np.linalg.norm(np.ptp(path, axis=0)))
    extent = float(np.linalg.norm(np.ptp(relative.reshape(-1, 3), axis=0)))
    return travel, extent


def should_follow(positions, root: int = 0) -> bool:
    """True when the root travels farther than the figure's own extent (:func:`travel_and_extent`):
    a fixed camera would show the figure small, so the default camera follows it."""
    travel, extent = travel_and_extent(positions, root)
    return travel > extent


def _odd_window(window: int, frames: int) -> int:
    window = max(1, min(int(window), frames))
    return window if window % 2 else window - 1


def moving_average(values, window: int) -> np.ndarray:
    """Centred moving average over ``window`` frames of ``values`` (F, ...), same shape.

    The ends are padded by point reflection (2·v[0] − v[k]), so a path at
    constant velocity comes out unchanged, without lag at the ends.
    """
    v = np.asarray(values, dtype=np.float64)
    window = _odd_window(window, len(v))
    half = window // 2
    if half == 0:
        return v.copy()
    padded = np.concatenate([2 * v[:1] - v[half:0:-1], v, 2 * v[-1:] - v[-2:-half - 2:-1]])
    cumulative = np.cumsum(np.concatenate([np.zeros_like(v[:1]), padded]), axis=0)
    return (cumulative[window:] - cumulative[:-window]) / window


def moving_max(values, window: int) -> np.ndarray:
    """Centred moving maximum over ``window`` frames of ``values`` (F,); the ends take what they have."""
    v = np.asarray(values, dtype=np.float64)
    window = _odd_window(window, len(v))
    half = window // 2
    padded = np.concatenate([np.full(half, -np.inf), v, np.full(half, -np.inf)])
    return np.lib.stride_tricks.sliding_window_view(padded, window).max(axis=1)


def follow_camera(positions, *, root: int = 0, azimuth_deg: float = 0.0, elevation_deg: float = 15.0,
                  distance: float | None = None, zoom: float = 1.0, yfov: float, aspect: float,
                  margin: float = DEFAULT_MARGIN, pad: float = 0.0, window: int = FOLLOW_WINDOW) -> np.ndarray:
    """Camera poses (F, 4, 4) that travel with the root joint, smoothly, keeping the figure large.

    Orientation is the same in every frame. The camera's X and Z follow a
    centred moving average over ``window`` frames of ``positions[:, root]``
    (:func:`moving_average`), so a gait's sway does not shake the picture.
    Relative to that path each frame is framed as :func:`fit_camera` frames a
    motion: its centre in the picture (right, up, depth) is averaged over the
    window too, and its distance (unless ``distance`` is given) is a moving
    maximum then a moving average of what each frame needs, which is never
    closer than any frame within half a window needs: every joint stays in
    the picture, the figure stays large when it crouches, and nothing jitters.
    A jump lifts the camera only as much as the average over the window.
    """
    tx, ty = _tangents(yfov=yfov, aspect=aspect, zoom=zoom, margin=margin, distance=distance)
    points = np.asarray(positions, dtype=np.float64)
    reach = Reach.of(points, camera_axes(azimuth_deg, elevation_deg), tx, ty)
    return follow_reach(reach, points[:, root], distance=distance, zoom=zoom, pad=pad, window=window)


def follow_reach(reach: Reach, root, *, distance=None, zoom: float = 1.0, pad: float = 0.0,
                 window: int = FOLLOW_WINDOW) -> np.ndarray:
    """:func:`follow_camera` from the motion's :class:`Reach` and its root joint's path ``root`` (F, 3).

    The anchor (the root's smoothed horizontal path) is subtracted from the
    joints linearly, so from each frame's extremes: a joint at (u, v, w)
    relative to the anchor (au, av, aw) is at (u − au, …), and ``max(w + u/t)``
    drops by ``aw + au/t``. What a frame needs for its distance, the largest
    ``w + |u − cu|/t`` over its joints, is ``max(A − cu/t, B + cu/t)`` with
    A, B the frame's ``max(w ± u/t)``; the same vertically.
    """
    tx, ty, axes = reach.tx, reach.ty, reach.axes
    frames = len(reach.extremes)
    anchor = np.zeros((frames, 3))
    anchor[:, [0, 2]] = moving_average(np.asarray(root, dtype=np.float64)[:, [0, 2]], window)
    au, av, aw = (anchor @ axes).T
    e = reach.extremes
    ax, bx = e[:, 0] - (aw + au / tx), e[:, 1] - (aw - au / tx)        # per frame, relative to the anchor
    ay, by = e[:, 2] - (aw + av / ty), e[:, 3] - (aw - av / ty)
    w_min, w_max = e[:, 4] - aw, e[:, 5] - aw
    # Each frame's own centring (see _fit), smoothed.
    cu = moving_average(tx * (ax - bx) / 2.0, window)
    cv = moving_average(ty * (ay - by) / 2.0, window)
    target_w = moving_average((w_min + w_max) / 2.0, window)
    if distance is None:
        need = np.maximum(np.maximum(ax - cu / tx, bx + cu / tx) + pad * (1.0 + 1.0 / tx),
                          np.maximum(ay - cv / ty, by + cv / ty) + pad * (1.0 + 1.0 / ty))
        reach_w = np.maximum(moving_average(moving_max(need - target_w, window), window), MIN_DISTANCE)
    else:
        reach_w = np.full(frames, float(distance))
    cw = target_w + reach_w / zoom
    poses = np.broadcast_to(_pose(axes, np.zeros(3)), (frames, 4, 4)).copy()
    poses[:, :3, 3] = anchor + np.column_stack([cu, cv, cw]) @ axes.T
    return poses


def depths(poses, points) -> np.ndarray:
    """Distance (metres) in front of each camera along its view axis, negative behind it.

    ``poses``: (4, 4) or (F, 4, 4); ``points``: (n, 3), seen from every pose,
    or (F, n, 3), one set per pose. Returns (F, n).
    """
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    back, origin = poses[:, :3, 2], poses[:, :3, 3]
    origin_depth = np.einsum("fk,fk->f", origin, back)[:, None]
    pts = np.asarray(points, dtype=np.float64)
    # The camera looks down -back: depth = -(p - t) . back.
    if pts.ndim == 3:
        if len(pts) != len(poses):
            raise ValueError(f"{len(pts)} per-pose point sets for {len(poses)} poses")
        return origin_depth - np.einsum("fnk,fk->fn", pts, back)
    return origin_depth - np.einsum("nk,fk->fn", pts.reshape(-1, 3), back)


def clip_planes(poses, *point_sets, pad: float = 0.0) -> tuple[float, float]:
    """Near and far distances (metres) that keep every point between them.

    ``poses``: (4, 4) or (F, 4, 4). Each of ``point_sets`` is either (n, 3),
    seen from every pose (the ground), or (F, n, 3), one set per pose (each
    frame's joints: a travelling figure is only ever seen by its own frame's
    camera, and this keeps the cost at O(F n), not O(F² n)).

    Points behind a camera are ignored for the near plane (the ground may reach
    past the camera); the near plane never comes closer than 1/1000 of the far
    one, which keeps depth precision.
    """
    depth = np.concatenate([depths(poses, points).ravel() for points in point_sets])
    ahead = depth[depth > 0]
    return planes_from_depths(float(depth.max()), float(ahead.min()) if ahead.size else math.inf, pad=pad)


def planes_from_depths(farthest: float, nearest_ahead: float, *, pad: float = 0.0) -> tuple[float, float]:
    """:func:`clip_planes` from the depth range alone: ``farthest`` the largest depth of any point,
    ``nearest_ahead`` the least positive one (``inf`` when no point is in front of a camera)."""
    far = farthest + pad
    near = nearest_ahead - pad if math.isfinite(nearest_ahead) else far * 1e-3
    near = max(near * 0.9, far * 1e-3)
    return near, max(far * 1.05, near * 2.0)


def perspective(yfov: float, aspect: float, znear: float, zfar: float) -> np.ndarray:
    """OpenGL projection matrix (4, 4), the one pyrender's PerspectiveCamera builds."""
    f = 1.0 / math.tan(yfov / 2.0)
    return np.array([
        [f / aspect, 0.0, 0.0, 0.0],
        [0.0, f, 0.0, 0.0],
        [0.0, 0.0, (zfar + znear) / (znear - zfar), 2.0 * zfar * znear / (znear - zfar)],
        [0.0, 0.0, -1.0, 0.0],
    ])


def project(points, pose, projection) -> np.ndarray:
    """Normalised device coordinates (..., 3) of world ``points`` (..., 3):
    x right, y up, each in [-1, 1] inside the picture, z in [-1, 1] between the clip planes."""
    pts = np.asarray(points, dtype=np.float64)
    homo = np.concatenate([pts, np.ones(pts.shape[:-1] + (1,))], axis=-1)
    clip = homo @ (projection @ np.linalg.inv(pose)).T
    return clip[..., :3] / clip[..., 3:4]


def screen_box(points, pose, *, yfov: float, size: tuple[int, int], pad: float = 0.0,
               margin: int = 2) -> tuple[int, int, int, int] | None:
    """Pixel rectangle (left, top, right, bottom) holding every point (n, 3) seen from ``pose``,
    each grown by a sphere of ``pad`` metres, plus ``margin`` pixels; None if a point is not
    in front of the camera (then nothing smaller than the picture is safe).

    ``yfov``: vertical field of view, radians; ``size``: (width, height) pixels.
    Rows count down from the top, as in the picture; right and bottom are exclusive.
    """
    width, height = size
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    pose = np.asarray(pose, dtype=np.float64)
    local = (pts - pose[:3, 3]) @ pose[:3, :3]         # camera axes: right, up, back
    depth = -local[:, 2]
    if pts.size == 0 or not (depth > 1e-9).all():
        return None
    focal = (height / 2.0) / math.tan(yfov / 2.0)     # pixels per unit of (offset / depth)
    x = width / 2.0 + focal * local[:, 0] / depth
    y = height / 2.0 - focal * local[:, 1] / depth
    r = focal * pad / depth + margin
    return (int(math.floor((x - r).min())), int(math.floor((y - r).min())),
            int(math.ceil((x + r).max())) + 1, int(math.ceil((y + r).max())) + 1)


def nearest_floor_depth(poses, floor_y: float, *, yfov: float, aspect: float) -> float:
    """The least depth (metres along the view axis) at which any camera in ``poses`` (4, 4) or
    (F, 4, 4) sees the horizontal plane ``y = floor_y``: where the picture's corner rays meet it
    (the nearest visible point of a plane is on the frustum's edge). ``inf`` when no corner ray
    reaches it (a camera looking up, or below the plane looking down).
    """
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    ty = math.tan(yfov / 2.0)
    tx = ty * aspect
    corners = np.array([[sx * tx, sy * ty, -1.0] for sx in (-1, 1) for sy in (-1, 1)])   # depth 1 each
    rays = np.einsum("fij,cj->fci", poses[:, :3, :3], corners)                         # (F, 4, 3) world
    height = floor_y - poses[:, None, 1, 3]                                             # (F, 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        depth = height / rays[..., 1]
    depth = depth[np.isfinite(depth) & (depth > 0)]
    return float(depth.min()) if depth.size else math.inf
