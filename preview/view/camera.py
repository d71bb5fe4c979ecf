"""Camera placement: fit one view to a whole motion.

    world positions (F, B, 3) ──fit_camera──▶ camera pose (4, 4)
                              ──follow_camera──▶ camera poses (F, 4, 4)   (should_follow decides which)
    joint chunks ──Reach.of──▶ Reach (F, 6) per-frame extremes ──fit_reach / follow_reach──▶ the same poses

(``follow_camera`` and ``follow_reach``, the follow camera and its smoothing, are
:mod:`preview.view.follow`'s.)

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
    if not (math.isfinite(azimuth_deg) and math.isfinite(elevation_deg)):
        raise ValueError(f"azimuth and elevation must be finite degrees, got {azimuth_deg:g} and {elevation_deg:g}")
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


#: The columns of :attr:`Reach.extremes` (and of the extremes :func:`preview.view.follow.smooth_follow`
#: takes), each over a frame's joints in camera axes (u right, v up, w back), relative to the anchor,
#: with tx, ty the half-field tangents the margin leaves.
REACH_COLUMNS = ("max w + u/tx", "max w - u/tx", "max w + v/ty", "max w - v/ty", "min w", "max w")


@dataclass(frozen=True)
class Reach:
    """Per-frame extremes of a figure's joints seen along one camera orientation: all a fit needs.

    ``axes``: (3, 3) :func:`camera_axes`; ``tx``, ``ty``: the half-field
    tangents the margin leaves (:func:`_tangents`). ``extremes``: (F, 6)
    float64, per frame the :data:`REACH_COLUMNS` of its joints' (u, v, w)
    in camera axes, metres. Subtracting a per-frame point from every joint
    (the follow camera's anchor) shifts each column by that point's own
    value, so the fits apply it to these numbers afterwards. ``spans``:
    (F, 2) float64, per frame the joints' extent along u and along v
    (metres), which no shift changes: how large the figure is in the picture.
    """

    axes: np.ndarray
    tx: float
    ty: float
    extremes: np.ndarray
    spans: np.ndarray

    @classmethod
    def of(cls, points, axes, tx: float, ty: float) -> Reach:
        """The reach of ``points`` (F, n, 3), world metres, n >= 1."""
        local = np.asarray(points, dtype=np.float64) @ axes                  # (F, n, 3): u, v, w
        u, v, w = local[..., 0], local[..., 1], local[..., 2]
        extremes = np.stack([(w + u / tx).max(axis=1), (w - u / tx).max(axis=1), (w + v / ty).max(axis=1),
                             (w - v / ty).max(axis=1), w.min(axis=1), w.max(axis=1)], axis=1)
        spans = np.stack([np.ptp(u, axis=1), np.ptp(v, axis=1)], axis=1)
        return cls(np.asarray(axes, dtype=np.float64), float(tx), float(ty), extremes, spans)

    @classmethod
    def concatenate(cls, parts: Iterable[Reach]) -> Reach:
        """One reach of consecutive chunks' reaches, in order (same axes and tangents)."""
        parts = list(parts)
        return cls(parts[0].axes, parts[0].tx, parts[0].ty, np.concatenate([p.extremes for p in parts]),
                   np.concatenate([p.spans for p in parts]))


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


#: The figure's own extent is never taken as less than this share of its largest per-frame box
#: diagonal, so a thin upright figure (a pole, a figure seen at rest with its feet together) that
#: sways a little is not taken for one that travels.
MIN_EXTENT_OF_SIZE = 0.25


def travel_and_extent(positions, root: int = 0) -> tuple[float, float]:
    """How far the root travels and how much ground the figure covers at once, both in model units.

    ``positions``: (F, B, 3). Travel: the diagonal of the box the root's
    horizontal (X, Z) path covers. Extent: the figure's own size on the
    ground, frame by frame: the largest diagonal of a frame's horizontal box
    of joints, but no less than :data:`MIN_EXTENT_OF_SIZE` of its largest
    per-frame 3-D box diagonal. Both come from per-frame quantities (the
    root's path, each frame's box), so a pounce's stretch or a jump's height
    does not make the figure "bigger" than it is in any one frame.
    """
    points = np.asarray(positions, dtype=np.float64)
    path = points[:, root, [0, 2]]
    travel = float(np.linalg.norm(np.ptp(path, axis=0)))
    box = points.max(axis=1) - points.min(axis=1)                         # (F, 3) per-frame box
    ground = float(np.linalg.norm(box[:, [0, 2]], axis=1).max(initial=0.0))
    size = float(np.linalg.norm(box, axis=1).max(initial=0.0))
    return travel, max(ground, MIN_EXTENT_OF_SIZE * size)


def should_follow(positions, root: int = 0) -> bool:
    """True when the root travels farther than the ground the figure covers in one frame
    (:func:`travel_and_extent`): a fixed camera would show the figure small, so the default
    camera follows it."""
    travel, extent = travel_and_extent(positions, root)
    return travel > extent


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


def planes_from_depths(farthest: float, nearest_ahead: float, *, pad: float = 0.0) -> tuple[float, float]:
    """Near and far distances (metres) that keep every point between them, from the depth range
    alone (:func:`depths`): ``farthest`` the largest depth of any point, ``nearest_ahead`` the least
    positive one (``inf`` when no point is in front of a camera: points behind a camera, such as the
    ground reaching past it, do not bring the near plane in). The near plane never comes closer
    than 1/1000 of the far one, which keeps depth precision; ``pad``: metres around each point."""
    far = farthest + pad
    near = nearest_ahead - pad if math.isfinite(nearest_ahead) else far * 1e-3
    near = max(near * 0.9, far * 1e-3)
    return near, max(far * 1.05, near * 2.0)


def screen_box(points, pose, *, yfov: float, size: tuple[int, int], pad: float = 0.0,
               margin: int = 2) -> tuple[int, int, int, int] | None:
    """Pixel rectangle (left, top, right, bottom) holding every point (n, 3) seen from ``pose``,
    each grown by a sphere of ``pad`` metres, plus ``margin`` pixels; None if a point is not
    in front of the camera (then nothing smaller than the picture is safe).

    ``yfov``: vertical field of view, radians; ``size``: (width, height) pixels.
    Rows count down from the top, as in the picture; right and bottom are exclusive.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    xy, depth = _screen(pts, pose, yfov=yfov, size=size)
    if pts.size == 0 or not (depth > 1e-9).all():
        return None
    x, y = xy.T
    r = (size[1] / 2.0) / math.tan(yfov / 2.0) * pad / depth + margin
    return (int(math.floor((x - r).min())), int(math.floor((y - r).min())),
            int(math.ceil((x + r).max())) + 1, int(math.ceil((y + r).max())) + 1)


def _screen(points: np.ndarray, pose, *, yfov: float, size) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (n, 2) (x right, y down from the top-left corner) and depths (n,) of
    ``points`` (n, 3) seen from ``pose``; a point not in front of the camera gets a meaningless x, y."""
    width, height = size
    pose = np.asarray(pose, dtype=np.float64)
    local = (points - pose[:3, 3]) @ pose[:3, :3]         # camera axes: right, up, back
    depth = -local[:, 2]
    focal = (height / 2.0) / math.tan(yfov / 2.0)     # pixels per unit of (offset / depth)
    with np.errstate(divide="ignore", invalid="ignore"):
        xy = np.column_stack([width / 2.0 + focal * local[:, 0] / depth, height / 2.0 - focal * local[:, 1] / depth])
    return xy, depth


def screen_points(points, pose, *, yfov: float, size: tuple[int, int]) -> np.ndarray:
    """Where ``points`` (n, 3), world metres, fall in a picture of ``size`` (width, height) seen from
    ``pose`` with vertical field ``yfov`` (radians): (n, 2) pixels, x right and y down from the
    top-left corner, NaN for a point that is not in front of the camera."""
    xy, depth = _screen(np.asarray(points, dtype=np.float64).reshape(-1, 3), pose, yfov=yfov, size=size)
    xy[~(depth > 1e-9)] = np.nan
    return xy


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
