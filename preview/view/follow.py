"""The follow camera: whether it follows (said once), and camera poses that travel with the root joint,
smoothed so a gait does not shake them.

    world positions (F, B, 3) or their FigureSummary, RenderOptions(follow=None)
          ──decide_follow──▶ RenderOptions(follow=True|False)
    Reach (per-frame extremes in camera axes) + root path (F, 3) ──follow_reach──▶ camera poses (F, 4, 4)
    world positions (F, B, 3) ──follow_camera──▶ the same, for positions in hand
    per-frame extremes ──smooth_follow (moving_average, moving_max)──▶ camera path (F, 3) in camera axes

Pure. Whether the camera follows is :func:`preview.view.camera.should_follow`
(the root travels farther than the figure's own extent over the frames shown);
:func:`decide_follow` resolves the option and words the one line a user sees,
so the CLI and library callers say the same thing. The fixed camera and the
conventions (axes, tangents, :class:`~preview.view.camera.Reach`) are
:mod:`preview.view.camera`'s. Units are metres.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from preview.view.camera import DEFAULT_MARGIN, MIN_DISTANCE, Reach, _pose, _tangents, camera_axes, travel_and_extent


def decide_follow(positions, options, *, say: Callable[[str], None] | None = None):
    """``options`` with ``follow`` decided: as given if True or False, else by the motion.

    ``positions``: (F, B, 3), the drawn joints (``options.root`` indexes them),
    or their :class:`~preview.view.summary.FigureSummary` made for ``options``
    (whose proxy stands in for them, the root first). When the camera is made
    to follow by this decision, ``say`` gets one line saying so and how to
    turn it off (a notice, not a warning: nothing is wrong).
    """
    summary = hasattr(positions, "proxy")
    joints, frames = (positions.joint_count, positions.frame_count) if summary else positions.shape[:2]
    if options.follow is not None or not 0 <= options.root < joints or frames == 0:
        return options
    travel, extent = travel_and_extent(positions.proxy(), 0) if summary else travel_and_extent(positions,
                                                                                                options.root)
    follow = travel > extent
    if follow and say:
        say(f"the figure travels {travel:.3g} units, farther than its own extent ({extent:.3g}): "
             f"the camera follows it (--no-follow for a fixed camera)")
    return dataclasses.replace(options, follow=follow)



#: Output frames the follow camera averages the root's path over (about a second at 30 fps,
#: near one gait cycle, so the hips' sway and bob do not shake the picture). This and the
#: catch-up windows below are counted at :data:`WINDOW_RATE` output frames a second; at
#: another rate :func:`frames_at` scales them, so they keep their length in time.
FOLLOW_WINDOW = 31
WINDOW_RATE = 30.0


def frames_at(window: int, rate: float) -> int:
    """``window`` (an odd count of frames at :data:`WINDOW_RATE` a second) at ``rate`` output frames a
    second: the odd count nearest the same time, at least 1."""
    return 2 * max(0, round((window - 1) / 2 * rate / WINDOW_RATE)) + 1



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


#: Frames over which the follow camera's centre catches up (about a third of a second at 30 fps):
#: where the long averages would leave the figure off-centre, the camera is moved towards what
#: the frame needs over this many frames, so the correction itself does not jerk.
CATCH_UP_WINDOW = 11
#: The distance's catch-up: two moving averages over this many frames (a triangle 13 frames
#: wide), smoother than one average as wide for the same reach.
DISTANCE_CATCH_UP = 7
#: The share of the picture (its larger side: height for a standing figure, width for a long one)
#: the follow camera keeps the figure at, at the least, by its distance...
FOLLOW_GOAL = 0.45
#: ... and by its centring, a little more, so that the distance has room to meet its own goal.
CENTRE_GOAL = 0.55
#: Where between its nearest (0) and farthest (1) joint a figure's size in the picture is taken:
#: a figure deep in the view (a pounce towards the camera) looks as large as it is near its front.
SIZE_DEPTH = 0.25
#: Passes of the centring's catch-up: an upward correction and a downward one next to it can
#: undo each other in part, and a few passes settle them.
CENTRE_PASSES = 4

def _raise_to(values, floor, window: int, averages: int = 1) -> np.ndarray:
    """``values`` (F,) plus a smooth correction so that they are >= ``floor`` (F,) in every frame.

    The correction is a moving maximum of each frame's shortfall over
    ``averages · (window − 1) + 1`` frames, then ``averages`` moving averages
    over ``window``: never less than the shortfall within reach of the
    averages, zero where there is none, and without corners (two averages
    make a triangle of the ramp, whose slope changes gradually). Near the
    ends the average's point-reflected padding could dip below a frame's own
    shortfall, so that is kept as the least correction.
    """
    values = np.asarray(values, dtype=np.float64)
    shortfall = np.maximum(floor - values, 0.0)
    correction = moving_max(shortfall, averages * (window - 1) + 1)
    for _ in range(averages):
        correction = moving_average(correction, window)
    return values + np.maximum(correction, shortfall)


def _lower_to(values, ceiling, window: int, averages: int = 1) -> np.ndarray:
    """``values`` (F,) minus a smooth correction so that they are <= ``ceiling`` (F,) in every frame."""
    return -_raise_to(-np.asarray(values, dtype=np.float64), -np.asarray(ceiling, dtype=np.float64), window, averages)


def smooth_follow(extremes, span, *, tx: float, ty: float, distance: float | None = None, zoom: float = 1.0,
                  pad: float = 0.0, window: int = FOLLOW_WINDOW, catch_up: int = CATCH_UP_WINDOW,
                  distance_catch_up: int = DISTANCE_CATCH_UP, goal: float = FOLLOW_GOAL) -> np.ndarray:
    """The follow camera's position (F, 3) in camera axes (u, v, w), relative to the anchor, from
    per-frame arrays.

    ``extremes``: (F, 6) float, the :data:`~preview.view.camera.REACH_COLUMNS` of each frame's
    joints relative to the anchor, metres; ``tx``, ``ty``: the half-field
    tangents the margin leaves (:func:`_tangents`). ``span``: (F,) the
    figure's larger extent in the picture at unit depth, each frame:
    ``max(ptp(u) / Tx, ptp(v) / Ty)`` with Tx, Ty the full half-field
    tangents (no margin). ``distance``, ``zoom``, ``pad`` as for
    :func:`follow_camera`.

    Each frame's own framing (as :func:`_fit` frames a motion: centre and
    distance) is averaged over ``window`` frames, so a gait does not shake
    the picture; the distance is a moving maximum then a moving average of
    what each frame needs, never closer than any frame within half a window
    needs. Where those long averages would leave the figure smaller than
    ``goal`` of the picture (a crouch next to a leap, a figure running out of
    a lagging centre) the centre and then the distance catch up, smoothly
    (:func:`_raise_to`: the centre over ``catch_up`` frames, the distance over
    ``distance_catch_up``, twice); last, the distance is raised
    wherever a joint would leave the picture, so every joint stays in it.
    A steady motion needs no catch-up and is framed by the long averages
    alone. With ``distance`` given only the long averages are used.
    """
    e = np.asarray(extremes, dtype=np.float64)
    ax, bx, ay, by, w_min, w_max = e.T
    px, py = pad * (1.0 + 1.0 / tx), pad * (1.0 + 1.0 / ty)
    cu_own, cv_own, target_own = tx * (ax - bx) / 2.0, ty * (ay - by) / 2.0, (w_min + w_max) / 2.0
    cu, cv, target_w = (moving_average(x, window) for x in (cu_own, cv_own, target_own))

    def need(cu, cv):                     # per frame, the least camera w that sees every joint
        return np.maximum(np.maximum(ax - cu / tx, bx + cu / tx) + px, np.maximum(ay - cv / ty, by + cv / ty) + py)

    if distance is not None:
        reach = np.full(len(e), float(distance))
    else:
        # The farthest camera w at which a frame still fills ``share`` of the picture: its span seen
        # from the depth a quarter of the way into the figure.
        size_depth = w_min + SIZE_DEPTH * (w_max - w_min)

        def farthest(share):
            return size_depth + np.asarray(span, dtype=np.float64) / (2.0 * share)

        # Centring: a camera at w sees every joint of a frame when its centre is within
        # t (w - fit) of the frame's own centre; kept so at the centring goal's distance.
        room = farthest(goal * CENTRE_GOAL / FOLLOW_GOAL)
        half_u = tx * np.maximum(room - (ax + bx) / 2.0 - px, 0.0)
        half_v = ty * np.maximum(room - (ay + by) / 2.0 - py, 0.0)
        for _ in range(CENTRE_PASSES):
            cu = _lower_to(_raise_to(cu, cu_own - half_u, catch_up), cu_own + half_u, catch_up)
            cv = _lower_to(_raise_to(cv, cv_own - half_v, catch_up), cv_own + half_v, catch_up)
        least = need(cu, cv) - target_w
        reach = moving_average(moving_max(least, window), window)
        reach = _lower_to(reach, farthest(goal) - target_w, distance_catch_up, averages=2)
        reach = _raise_to(reach, least, distance_catch_up, averages=2)
        reach = np.maximum(reach, MIN_DISTANCE)
    return np.column_stack([cu, cv, target_w + reach / zoom])


def follow_camera(positions, *, root: int = 0, azimuth_deg: float = 0.0, elevation_deg: float = 15.0,
                  distance: float | None = None, zoom: float = 1.0, yfov: float, aspect: float,
                  margin: float = DEFAULT_MARGIN, pad: float = 0.0, rate: float = WINDOW_RATE) -> np.ndarray:
    """Camera poses (F, 4, 4) that travel with the root joint, smoothly, keeping the figure large.

    Orientation is the same in every frame. The camera's X and Z follow a
    centred moving average over about a second (:data:`FOLLOW_WINDOW` frames
    at ``rate`` = 30 output frames a second, scaled to another ``rate``) of
    ``positions[:, root]`` (:func:`moving_average`), so a gait's sway does
    not shake the picture.
    Relative to that path each frame's centre and distance are smoothed by
    :func:`smooth_follow`: every joint stays in the picture, and the figure
    fills at least :data:`FOLLOW_GOAL` of it where it can (unless
    ``distance`` is given), without jitter.
    """
    tx, ty = _tangents(yfov=yfov, aspect=aspect, zoom=zoom, margin=margin, distance=distance)
    points = np.asarray(positions, dtype=np.float64)
    reach = Reach.of(points, camera_axes(azimuth_deg, elevation_deg), tx, ty)
    return follow_reach(reach, points[:, root], distance=distance, zoom=zoom, pad=pad, rate=rate, margin=margin)


def follow_reach(reach: Reach, root, *, distance=None, zoom: float = 1.0, pad: float = 0.0,
                 rate: float = WINDOW_RATE, margin: float = DEFAULT_MARGIN) -> np.ndarray:
    """:func:`follow_camera` from the motion's :class:`Reach` and its root joint's path ``root`` (F, 3).

    The anchor (the root's smoothed horizontal path) is subtracted from the
    joints linearly, so from each frame's extremes: a joint at (u, v, w)
    relative to the anchor (au, av, aw) is at (u − au, …), and ``max(w + u/t)``
    drops by ``aw + au/t``; a frame's spans do not move. ``margin``: the one
    the reach's tangents were made with (:func:`_tangents`), so the spans can
    be measured against the whole picture. The smoothing is
    :func:`smooth_follow`'s, its windows scaled to ``rate`` output frames a
    second (:func:`frames_at`).
    """
    tx, ty, axes = reach.tx, reach.ty, reach.axes
    frames = len(reach.extremes)
    anchor = np.zeros((frames, 3))
    window = frames_at(FOLLOW_WINDOW, rate)
    anchor[:, [0, 2]] = moving_average(np.asarray(root, dtype=np.float64)[:, [0, 2]], window)
    au, av, aw = (anchor @ axes).T
    shift = np.column_stack([aw + au / tx, aw - au / tx, aw + av / ty, aw - av / ty, aw, aw])
    extremes = reach.extremes - shift                                   # per frame, relative to the anchor
    whole = 1.0 - margin                                                # tangents without the margin
    span = np.maximum(reach.spans[:, 0] * whole / tx, reach.spans[:, 1] * whole / ty)
    centre = smooth_follow(extremes, span, tx=tx, ty=ty, distance=distance, zoom=zoom, pad=pad, window=window,
                           catch_up=frames_at(CATCH_UP_WINDOW, rate),
                           distance_catch_up=frames_at(DISTANCE_CATCH_UP, rate))
    poses = np.broadcast_to(_pose(axes, np.zeros(3)), (frames, 4, 4)).copy()
    poses[:, :3, 3] = anchor + centre @ axes.T
    return poses
