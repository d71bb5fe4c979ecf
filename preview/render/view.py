"""View planning and lighting: everything decided about a picture before GL starts.

    positions (F, B, 3) + RenderOptions ──plan──▶ View (cameras, clip planes, joint sizes, floor, light)

Camera placement itself is :mod:`preview.camera`; this module turns the
options and the motion into one :class:`_View` per renderer, and holds the
per-vertex Lambert shading the fast renderers use instead of pyrender's PBR
shader (see :mod:`preview.render`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import camera as cam
from ..errors import RenderError
from ..figure import Ground, default_radii, figure_size, ground_grid, ground_y, haze_color, horizon_ring
from .options import RenderOptions, antialias_mode, check_size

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
    as :func:`preview.camera.camera_axes`: it shines along minus its third column."""
    return cam.camera_axes(azimuth - KEY_LIGHT_LEFT, min(elevation + KEY_LIGHT_ABOVE, 89.0))


def shade(normals: np.ndarray, base: np.ndarray, light: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Lambert shading: display colours (n, 3) in 0..1 of surfaces with unit
    ``normals`` (n, 3) and linear-light colours ``base`` (n, 3), lit by ambient
    plus a directional light towards ``light`` (3,)."""
    lambert = np.clip(normals @ light, 0.0, None)
    lit = base * (AMBIENT + KEY_LIGHT * lambert)[:, None]
    return np.power(np.clip(lit, 0.0, 1.0), 1.0 / GAMMA, out=out)


def _to_linear(rgb) -> np.ndarray:
    return np.clip(np.asarray(rgb, dtype=np.float64), 0.0, 1.0) ** GAMMA


@dataclass
class _View:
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


def _plan(positions, parents, colors, radii, options: RenderOptions) -> _View:
    width, height = check_size(options.size)
    antialias_mode(options.antialias)
    positions = np.asarray(positions, dtype=np.float64)
    parents = np.asarray(parents)
    if positions.ndim != 3 or positions.shape[-1] != 3 or positions.shape[0] == 0:
        raise RenderError(f"positions must be (F, B, 3) with F >= 1, got {positions.shape}")
    if parents.shape != (positions.shape[1],):
        raise RenderError(f"parents must be ({positions.shape[1]},), got {parents.shape}")
    if not np.isfinite(positions).all():
        raise RenderError("positions contain NaN or infinity")
    joints = positions.shape[1]
    if np.any((parents < -1) | (parents >= joints) | (parents == np.arange(joints))):
        raise RenderError(f"parents must be -1 or another joint's index 0..{joints - 1}")
    if np.shape(colors) != (joints, 3):
        raise RenderError(f"colors must be ({joints}, 3), got {np.shape(colors)}")
    if radii is not None and np.shape(radii) != (joints,):
        raise RenderError(f"radii must be ({joints},), got {np.shape(radii)}")
    if options.follow is not False and not 0 <= options.root < positions.shape[1]:
        raise RenderError(f"root joint {options.root} out of range 0..{positions.shape[1] - 1}")
    follow = cam.should_follow(positions, options.root) if options.follow is None else bool(options.follow)
    radii = default_radii(positions, parents, radii)
    yfov = math.radians(options.yfov)
    pad = float(radii.max(initial=0.0))
    fit = dict(azimuth_deg=options.azimuth, elevation_deg=options.elevation, distance=options.distance,
               zoom=options.zoom, yfov=yfov, aspect=width / height, pad=pad)
    try:
        if follow:
            poses = cam.follow_camera(positions, root=options.root, **fit)
        else:
            poses = cam.fit_camera(positions, **fit)[None]
    except ValueError as exc:
        raise RenderError(f"camera: {exc}") from None
    ground = gy = None
    seen = [positions if follow else positions.reshape(-1, 3)]   # per frame when the camera moves
    if options.ground:
        gy = ground_y(positions, radii)
        # With the floor going on to the horizon, the checker reaches farther too, so where it
        # gives way to the plain floor is small in the picture.
        ground = ground_grid(positions, gy, margin=HORIZON_CHECKER_MARGIN * figure_size(positions)
                             if options.horizon else None)
        seen.append(ground.vertices["position"])
    znear, zfar = cam.clip_planes(poses, *seen, pad=pad)
    horizon = None
    if ground is not None and options.horizon:
        horizon = horizon_ring(ground, _horizon_reach(poses, ground, yfov, height),
                               haze=haze_color(options.background))
        # The near plane comes in to where the picture's edge meets the floor (the floor passes
        # under the camera now), but no closer than 1/1000 of the figure's far plane; the far
        # plane goes out to the horizon ring, which costs no precision near the figure.
        floor = cam.nearest_floor_depth(poses, ground.height, yfov=yfov, aspect=width / height)
        znear = max(min(znear, 0.9 * floor), zfar * 1e-3)
        zfar = max(zfar, 1.05 * float(cam.depths(poses, horizon[0]["position"]).max()))
    figure_depth = float(cam.depths(poses, seen[0]).max()) + pad
    # The joints' size on screen picks the sphere's level: no more triangles than the pixels can show.
    dist = float(np.linalg.norm(poses[0, :3, 3] - positions[0].mean(axis=0)))
    radius_px = pad / (2.0 * dist * math.tan(yfov / 2.0)) * height
    level = 0 if radius_px < 4 else 1 if radius_px < 20 else 2
    light = key_light_axes(options.azimuth, options.elevation)[:, 2]
    return _View(width, height, poses, yfov, znear, zfar, figure_depth, radii, ground, gy, level, light, horizon)


#: Checker beyond the motion, in figure sizes, when the floor reaches the horizon (else one).
HORIZON_CHECKER_MARGIN = 4.0


def _horizon_reach(poses: np.ndarray, ground: Ground, yfov: float, height: int) -> float:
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


def _ground_gain(view: _View) -> float:
    """The key light and ambient on an upward floor, so the floor shows its given colours."""
    return AMBIENT + KEY_LIGHT * max(float(view.light[1]), 0.0)


def _shadow_lift(view: _View) -> float:
    """How far above the floor the shadow floats (metres): a few steps of the
    24-bit depth buffer where the figure is, so the floor never shows through
    it, and never less than 0.1 mm; far too little to see either way.

    A depth step at distance z is about z² / (near · 2^24).
    """
    step = view.figure_depth ** 2 / (view.znear * 2.0 ** 24)
    return max(8.0 * step, 1e-4)
