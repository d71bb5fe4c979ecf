"""How to draw: the options every renderer takes, checked before any GL work.

    user choices ──RenderOptions──▶ check_size / antialias_mode ──▶ view.plan

No GL here; the command line and the golden sets take their defaults from
:class:`RenderOptions`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from preview.errors import RenderError
from preview.mot.layout import FPS, FPS_RANGE

MIN_SIDE, MAX_SIDE = 16, 8192

@dataclass
class RenderOptions:
    """How to draw. Angles in degrees, distances in metres.

    ``size``: (width, height) in pixels, 16..8192 each. ``azimuth``,
    ``elevation``, ``distance``, ``zoom``: the camera, see
    :func:`preview.view.camera.fit_camera` (``distance=None`` fits it; positive
    azimuth turns the camera counter-clockwise seen from above, positive
    elevation looks from above). ``follow``: the camera travels with joint
    ``root`` horizontally (:func:`preview.view.follow.follow_camera`); ``None``
    (the default) decides by the motion (:func:`preview.view.camera.should_follow`).
    ``backend``: ``"osmesa"`` or ``"egl"``.
    ``ground``: a checkerboard floor under the lowest point of the motion;
    ``horizon``: the floor goes on, plain, from the checker to the horizon;
    ``shadow``: the figure's shadow on it. ``background``: display RGB in
    0..1. ``yfov``: vertical field of view. ``antialias``: how edges are
    smoothed, one of :data:`ANTIALIAS`: ``"fxaa"`` (the default, a pass
    over the read-back pixels, :mod:`preview.render.antialias`), ``"msaa"`` (4×
    multisampling, about 2.3× the cost of a frame on llvmpipe) or
    ``"none"``; ``True`` and ``False`` are read as ``"msaa"`` and ``"none"``,
    what they meant before the pass existed. ``frame_rate``: output frames a
    second; a following camera smooths over time, so its windows (counted at
    30 frames a second) scale with it.
    """

    size: tuple[int, int] = (480, 480)
    azimuth: float = 0.0
    elevation: float = 15.0
    distance: float | None = None
    zoom: float = 1.0
    follow: bool | None = None
    root: int = 0
    backend: str = "osmesa"
    ground: bool = True
    horizon: bool = True
    shadow: bool = True
    background: tuple[float, float, float] = (0.97, 0.97, 0.97)
    yfov: float = 35.0
    antialias: str | bool = "fxaa"
    frame_rate: float = FPS

    def __post_init__(self):
        for name, (low, high) in RANGES.items():
            value = getattr(self, name)
            if value is None and name == "distance":
                continue                        # fitted to the motion
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise RenderError(f"expected a finite number, found {value!r}", where=name)
            if not low <= value <= high:
                raise RenderError(f"expected {low:g} to {high:g}, found {value:g}", where=name)


#: The range (inclusive) of each number of :class:`RenderOptions`, checked when one is made: beyond
#: them there is nothing to see, and the camera's arithmetic overflows (a zoom of 1e-300).
RANGES = {"azimuth": (-36000.0, 36000.0), "elevation": (-36000.0, 36000.0), "distance": (1e-3, 1e6),
          "zoom": (1e-3, 1e3), "yfov": (1.0, 179.0), "frame_rate": FPS_RANGE}


#: The camera's azimuth (degrees) for a game model when none is given: a three-quarter view. Game models
#: face +Z, so from the front (azimuth 0, the stick figure's default) a four-legged creature shows as an
#: arch of legs in front of a hollow head; from 45 degrees its body, legs and head are all in sight.
MODEL_AZIMUTH = 45.0


def default_azimuth(model: bool) -> float:
    """The azimuth a picture takes when none is given: :data:`MODEL_AZIMUTH` for a game model's mesh,
    ``RenderOptions.azimuth`` (the front) for a stick figure."""
    return MODEL_AZIMUTH if model else RenderOptions.azimuth


#: Ways of smoothing edges (RenderOptions.antialias).
ANTIALIAS = ("fxaa", "msaa", "none")


def antialias_mode(value) -> str:
    """One of :data:`ANTIALIAS` for a ``RenderOptions.antialias`` value; RenderError otherwise."""
    if value is True or value is False:
        return "msaa" if value else "none"
    if value not in ANTIALIAS:
        raise RenderError(f"antialias must be one of {', '.join(ANTIALIAS)}, got {value!r}")
    return value


def check_size(size) -> tuple[int, int]:
    """``(width, height)`` as ints, or RenderError if either side is outside 16..8192 pixels."""
    try:
        width, height = (int(s) for s in size)
        if (width, height) != tuple(size):
            raise ValueError
    except (TypeError, ValueError):
        raise RenderError(f"picture size must be two whole numbers of pixels, got {size!r}") from None
    for name, side in (("width", width), ("height", height)):
        if not MIN_SIDE <= side <= MAX_SIDE:
            raise RenderError(f"picture {name} {side} px is outside {MIN_SIDE}..{MAX_SIDE}")
    return width, height
