"""View planning and lighting: everything decided about a picture before GL starts.

    Figure + RenderOptions ──view_summary──▶ FigureSummary (one pass over the joints' chunks)
          ──plan_view──▶ View (cameras, clip planes, joint sizes, floor, light)
    world points (F, N, 3) + radii (N,) ──frame_points──▶ View   (what plan_view does with the joints)
    View ──view_record──▶ JSON (a golden set's "view") ──pinned_view──▶ the same View again

Camera placement itself is :mod:`preview.view.camera`; this module turns the
options and the motion into one :class:`View` per renderer, and holds the
per-vertex Lambert shading the fast renderers use instead of pyrender's PBR
shader (see :mod:`preview.render`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from preview.errors import RenderError
from preview.view import camera as cam
from preview.view import follow as follow_camera
from preview.view.figure import as_figure, chunks_of, default_radii, figure_size, points_shape, radii_from
from preview.view.ground import Ground, ground_grid, ground_quad, haze_color, horizon_ring
from preview.view.options import RenderOptions, antialias_mode, check_size
from preview.view.summary import FigureSummary, summarise

# --------------------------------------------------------------------------- look

#: Background and ground are given in display (sRGB) values; lighting is done
#: in linear light and encoded back with gamma 2.2, as pyrender's shader does.
GAMMA = 2.2
KEY_LIGHT = 0.72                  # diffuse strength of the key light: facing surfaces show their colour
AMBIENT = 0.30
#: The key light comes from behind the camera's left shoulder: this many degrees above and to the side.
KEY_LIGHT_ABOVE, KEY_LIGHT_LEFT = 35.0, 25.0


def key_light_axes(azimuth: float, elevation: float) -> np.ndarray:
    """Orientation (3, 3) of the key light for a camera at ``azimuth``, ``elevation`` (degrees),
    as :func:`preview.view.camera.camera_axes`: it shines along minus its third column."""
    return cam.camera_axes(azimuth - KEY_LIGHT_LEFT, min(elevation + KEY_LIGHT_ABOVE, 89.0))


def shade(normals: np.ndarray, base: np.ndarray, light: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Lambert shading: display colours (n, 3) in 0..1 of surfaces with unit
    ``normals`` (n, 3) and linear-light colours ``base`` (n, 3), lit by ambient
    plus a directional light towards ``light`` (3,)."""
    lambert = np.clip(normals @ light, 0.0, None)
    lit = base * (AMBIENT + KEY_LIGHT * lambert)[:, None]
    return np.power(np.clip(lit, 0.0, 1.0), 1.0 / GAMMA, out=out)


def to_linear(rgb) -> np.ndarray:
    return np.clip(np.asarray(rgb, dtype=np.float64), 0.0, 1.0) ** GAMMA


@dataclass
class View:
    """What both renderers decide before GL starts: camera, clip planes, joint sizes, ground."""

    width: int
    height: int
    poses: np.ndarray            # (F, 4, 4) or (1, 4, 4) camera-to-world
    yfov: float                  # radians
    znear: float
    zfar: float
    figure_depth: float          # metres to the farthest joint any frame's camera sees
    radii: np.ndarray            # (B,) joint radii, metres
    ground: Ground | None
    ground_y: float | None
    sphere_subdivisions: int
    light: np.ndarray            # (3,) towards the key light
    horizon: tuple[np.ndarray, np.ndarray] | None = None   # floor beyond the checker: (V,) VERTEX, (T, 3)
    horizon_reach: float | None = None   # metres from the checker's centre the plain floor reaches
    distance: float = 0.0                # metres from the first camera to frame 0's figure


def summary_key(options: RenderOptions, joints: int) -> tuple:
    """What a :class:`~preview.view.summary.FigureSummary` made for ``options`` depends on: the camera's
    orientation and field, the picture's shape and the root joint (of ``joints``) it follows."""
    width, height = check_size(options.size)
    root = options.root if 0 <= options.root < joints else None
    return (float(options.azimuth), float(options.elevation), float(options.yfov), width / height, root)


def view_summary(figure, options: RenderOptions, chunks=None) -> FigureSummary:
    """The reductions of ``figure``'s joints that :func:`plan_view` reads for ``options``, in one pass over
    ``chunks`` (default: :meth:`Figure.chunks <preview.view.figure.Figure.chunks>`); with the bones'
    lengths when some joint's radius is left to the default."""
    figure = as_figure(figure)
    radii = figure.radii
    lengths = radii is None or not np.isfinite(np.asarray(radii, dtype=np.float64)).all()
    return points_summary(figure.positions, options, chunks, parents=figure.parents if lengths else None)


def points_summary(points, options: RenderOptions, chunks=None, *, parents=None) -> FigureSummary:
    """The reductions of ``points`` ((F, N, 3) or a :class:`~preview.view.figure.JointSource`) that
    :func:`frame_points` reads for ``options``, in one pass over ``chunks`` (default:
    :func:`~preview.view.figure.chunks_of` the points); the lengths of the bones ``parents`` (N,) draws
    between them when given."""
    key = summary_key(options, points_shape(points)[1])
    yfov, aspect, root = math.radians(key[2]), key[3], key[4]
    try:
        tangents = cam._tangents(yfov=yfov, aspect=aspect, zoom=options.zoom, margin=cam.DEFAULT_MARGIN,
                                 distance=options.distance)
        axes = cam.camera_axes(options.azimuth, options.elevation)
    except ValueError:
        tangents = axes = None                          # frame_points says what is wrong, in its order
    return summarise(chunks_of(points) if chunks is None else chunks, parents, root=root, axes=axes,
                     tangents=tangents, key=key)


def plan_view(positions, parents=None, colors=None, radii=None, options: RenderOptions | None = None, *,
          summary: FigureSummary | None = None) -> View:
    """The view of a :class:`~preview.view.figure.Figure` (or its four arrays) for ``options``: its joints
    framed (:func:`frame_points`), each as large as the figure draws it (the given radii, the default
    ones where NaN or None: :func:`~preview.view.figure.radii_from` its bones' lengths).

    The joints are read through a :class:`~preview.view.summary.FigureSummary`
    (``summary`` when it was made for these options, else one pass over the
    figure's chunks), so a figure whose positions come a chunk at a time is
    planned without holding them.
    """
    figure = as_figure(positions, parents, colors, radii)
    options = options if options is not None else RenderOptions()
    check_size(options.size)
    antialias_mode(options.antialias)
    positions, parents, colors, radii = figure
    parents = np.asarray(parents)
    joints = _check_points(positions)
    if parents.shape != (joints,):
        raise RenderError(f"parents must be ({joints},), got {parents.shape}")
    if np.any((parents < -1) | (parents >= joints) | (parents == np.arange(joints))):
        raise RenderError(f"parents must be -1 or another joint's index 0..{joints - 1}")
    if np.shape(colors) != (joints, 3):
        raise RenderError(f"colors must be ({joints}, 3), got {np.shape(colors)}")
    if radii is not None and np.shape(radii) != (joints,):
        raise RenderError(f"radii must be ({joints},), got {np.shape(radii)}")
    if summary is None or summary.key != summary_key(options, joints) or (
            summary.lengths is None and (radii is None or not np.isfinite(radii).all())):
        summary = view_summary(figure, options)
    _check_summary(summary, options, joints)
    proxy = summary.proxy()
    radii = default_radii(proxy, parents, radii) if summary.lengths is None else \
        radii_from(summary.lengths, figure_size(proxy), parents, radii)
    return _framed(positions, radii, summary, options)


def frame_points(points, radii, options: RenderOptions | None = None, *,
                 summary: FigureSummary | None = None) -> View:
    """The view that frames ``points`` for ``options``, whatever draws them.

    ``points``: (F, N, 3) float64 world points, metres, Y up, or a
    :class:`~preview.view.figure.JointSource` of them, read a chunk at a time.
    ``radii``: (N,) metres each point's drawing reaches around it (0: the
    point itself). The camera sees every point with its radius in every
    frame (a following one tracks point ``options.root``), the floor lies
    under the lowest, the clip planes hold them all. ``summary``: the
    points' :func:`points_summary` for these options, if made already.
    """
    options = options if options is not None else RenderOptions()
    check_size(options.size)
    antialias_mode(options.antialias)
    count = _check_points(points)
    radii = np.array(radii, dtype=np.float64)
    if radii.shape != (count,) or not np.isfinite(radii).all():
        raise RenderError(f"radii must be ({count},) finite metres, got {radii.shape}")
    if summary is None or summary.key != summary_key(options, count):
        summary = points_summary(points, options)
    _check_summary(summary, options, count)
    return _framed(points, radii, summary, options)


def _check_points(points) -> int:
    """How many points ``points`` holds a frame; RenderError unless it is (F, N, 3) with F >= 1."""
    shape = points_shape(points)
    if len(shape) != 3 or shape[-1] != 3 or shape[0] == 0:
        raise RenderError(f"positions must be (F, B, 3) with F >= 1, got {tuple(shape)}")
    return shape[1]


def _check_summary(summary: FigureSummary, options: RenderOptions, count: int) -> None:
    if not summary.finite:
        raise RenderError("positions contain NaN or infinity")
    if options.follow is not False and not 0 <= options.root < count:
        raise RenderError(f"root joint {options.root} out of range 0..{count - 1}")


def _framed(points, radii: np.ndarray, summary: FigureSummary, options: RenderOptions) -> View:
    """The view of checked ``points`` drawn ``radii`` large, from their ``summary``."""
    width, height = check_size(options.size)
    proxy = summary.proxy()                       # the points' per-frame boxes and root path, (F, 3, 3)
    follow = cam.should_follow(proxy, 0) if options.follow is None else bool(options.follow)
    size = figure_size(proxy)
    yfov = math.radians(options.yfov)
    pad = float(radii.max(initial=0.0))
    fit = dict(distance=options.distance, zoom=options.zoom, pad=pad)
    try:
        if summary.reach is None:                 # the options were refused when it was made: say why
            cam._tangents(yfov=yfov, aspect=width / height, zoom=options.zoom, margin=cam.DEFAULT_MARGIN,
                          distance=options.distance)
            cam.camera_axes(options.azimuth, options.elevation)
        if follow:
            poses = follow_camera.follow_reach(summary.reach, summary.root, rate=options.frame_rate, **fit)
        else:
            poses = cam._pose(summary.reach.axes, cam.fit_reach(summary.reach, **fit))[None]
    except ValueError as exc:
        raise RenderError(f"camera: {exc}") from None
    farthest, nearest = _point_depths(poses, summary, points, follow)
    ground = gy = None
    if options.ground:
        gy = float((summary.lowest - radii).min())
        # With the floor going on to the horizon, the checker reaches farther too, so where it
        # gives way to the plain floor is small in the picture.
        ground = ground_grid(proxy, gy, margin=HORIZON_CHECKER_MARGIN * size if options.horizon else None)
        floor_depth = cam.depths(poses, ground.vertices["position"])
        ahead = floor_depth[floor_depth > 0]
        farthest_seen = max(farthest, float(floor_depth.max()))
        nearest = min(nearest, float(ahead.min()) if ahead.size else math.inf)
    else:
        farthest_seen = farthest
    znear, zfar = cam.planes_from_depths(farthest_seen, nearest, pad=pad)
    horizon = reach = None
    if ground is not None and options.horizon:
        reach = horizon_reach(poses, ground, yfov, height)
        horizon = horizon_ring(ground, reach, haze=haze_color(options.background))
        # The near plane comes in to where the picture's edge meets the floor (the floor passes
        # under the camera now), but no closer than 1/1000 of the figure's far plane; the far
        # plane goes out to the horizon ring, which costs no precision near the figure.
        floor = cam.nearest_floor_depth(poses, ground.height, yfov=yfov, aspect=width / height)
        znear = max(min(znear, 0.9 * floor), zfar * 1e-3)
        zfar = max(zfar, 1.05 * float(cam.depths(poses, horizon[0]["position"]).max()))
    figure_depth = farthest + pad
    # The points' size on screen picks the sphere's level: no more triangles than the pixels can show.
    dist = float(np.linalg.norm(poses[0, :3, 3] - summary.first.mean(axis=0)))
    radius_px = pad / (2.0 * dist * math.tan(yfov / 2.0)) * height
    level = 0 if radius_px < 4 else 1 if radius_px < 20 else 2
    light = key_light_axes(options.azimuth, options.elevation)[:, 2]
    return View(width, height, poses, yfov, znear, zfar, figure_depth, radii, ground, gy, level, light, horizon,
                 reach, dist)


def _point_depths(poses: np.ndarray, summary: FigureSummary, points, follow: bool) -> tuple[float, float]:
    """The largest depth of any point from its camera(s), and the least positive one (``inf`` if none).

    A point's depth is the camera's own depth along its back axis less the
    point's (the reach's ``w``), so the extremes give both while every point
    is in front of its camera, the usual case (a fitted camera frames them
    all). A camera placed among the points (``--distance``, ``--zoom``) has
    some behind it, and the least positive depth is then found from the
    points themselves, a chunk at a time.
    """
    back, origin = poses[:, :3, 2], poses[:, :3, 3]
    own = np.einsum("fk,fk->f", origin, back)                       # (P,) P = F or 1
    e = summary.reach.extremes
    if follow:
        far, near = own - e[:, 4], own - e[:, 5]
    else:
        far, near = own - e[:, 4].min(), own - e[:, 5].max()
    farthest, nearest = float(far.max()), float(near.min())
    if nearest > 0:
        return farthest, nearest
    nearest = math.inf
    for first, chunk in chunks_of(points):
        depth = cam.depths(poses[first:first + len(chunk)], chunk) if follow else \
            cam.depths(poses, chunk.reshape(-1, 3))
        ahead = depth[depth > 0]
        if ahead.size:
            nearest = min(nearest, float(ahead.min()))
    return farthest, nearest


#: Checker beyond the motion, in figure sizes, when the floor reaches the horizon (else one).
HORIZON_CHECKER_MARGIN = 4.0


def horizon_reach(poses: np.ndarray, ground: Ground, yfov: float, height: int) -> float:
    """How far (metres from the checker's centre, on each axis) the floor must reach for its far
    edge to lie within half a pixel of the horizon from every camera in ``poses`` (F, 4, 4).

    From a camera h metres above the floor, floor at horizontal distance D is
    atan(h / D) below the horizon; half a pixel is (yfov / height) / 2, so
    D >= 2 h · focal length in pixels.
    """
    centre = ground.vertices["position"].mean(axis=0)
    offset = poses[:, :3, 3] - centre
    focal = (height / 2.0) / math.tan(yfov / 2.0)
    above = float(np.abs(offset[:, 1]).max())
    return float(np.abs(offset[:, [0, 2]]).max()) + 2.0 * above * focal

#: Display colour of the shadow (unlit, like the floor, which shows its given colours).
SHADOW_COLOR = (0.42, 0.42, 0.44)


def ground_gain(view: View) -> float:
    """The key light and ambient on an upward floor, so the floor shows its given colours."""
    return AMBIENT + KEY_LIGHT * max(float(view.light[1]), 0.0)


def shadow_lift(view: View) -> float:
    """How far above the floor the shadow floats (metres): a few steps of the
    24-bit depth buffer where the figure is, so the floor never shows through
    it, and never less than 0.1 mm; far too little to see either way.

    A depth step at distance z is about z² / (near · 2^24).
    """
    step = view.figure_depth ** 2 / (view.znear * 2.0 ** 24)
    return max(8.0 * step, 1e-4)


# --------------------------------------------------------------------------- a view kept


def view_record(view: View) -> dict:
    """What :func:`pinned_view` needs to draw under ``view`` again, as JSON: the camera (its
    orientation, and one position for a fixed camera or one per frame for a following one; field of
    view and clip planes in radians and metres), the key light's direction, the joints' radii,
    the floor's placement. Floats are kept as they are, so the same view comes back exactly."""
    ground = None
    if view.ground is not None:
        corners = view.ground.vertices["position"][:, [0, 2]]
        ground = {"height": float(view.ground.height), "tile": float(view.ground.tile),
                  "from": [float(x) for x in corners.min(axis=0)], "to": [float(x) for x in corners.max(axis=0)],
                  "horizon": None if view.horizon_reach is None else float(view.horizon_reach)}
    return {"camera": {"follow": len(view.poses) > 1, "yfov": float(view.yfov), "znear": float(view.znear),
                       "zfar": float(view.zfar), "distance": float(view.distance),
                       "orientation": view.poses[0, :3, :3].tolist(), "positions": view.poses[:, :3, 3].tolist()},
            "light": [float(x) for x in view.light],
            "joints": {"radii": [float(r) for r in view.radii], "depth": float(view.figure_depth),
                       "subdivisions": int(view.sphere_subdivisions)},
            "ground": ground}


def pinned_view(fitted: View, record: dict, options: RenderOptions) -> View:
    """``fitted`` (the view :func:`plan_view` chose for this figure) with the camera, light, joint sizes
    and floor of ``record`` (:func:`view_record`), so a figure is drawn exactly where one was before.
    Radii recorded for another number of joints are not used (the figure's own are)."""
    camera = record["camera"]
    positions = np.asarray(camera["positions"], dtype=np.float64).reshape(-1, 3)
    poses = np.broadcast_to(np.eye(4), (len(positions), 4, 4)).copy()
    poses[:, :3, :3] = np.asarray(camera["orientation"], dtype=np.float64)
    poses[:, :3, 3] = positions
    joints = record["joints"]
    radii = np.asarray(joints["radii"], dtype=np.float64)
    if radii.shape != fitted.radii.shape:
        radii = fitted.radii
    ground = horizon = reach = None
    placed = record.get("ground")
    if placed is not None and options.ground:
        ground = ground_quad(placed["from"], placed["to"], placed["tile"], placed["height"])
        reach = placed.get("horizon")
        if reach is not None and options.horizon:
            horizon = horizon_ring(ground, reach, haze=haze_color(options.background))
    return View(fitted.width, fitted.height, poses, float(camera["yfov"]), float(camera["znear"]),
                 float(camera["zfar"]), float(joints["depth"]), radii, ground,
                 None if ground is None else ground.height, int(joints["subdivisions"]),
                 np.asarray(record["light"], dtype=np.float64), horizon, reach, float(camera["distance"]))
