"""What a check draws: a :class:`~preview.checks.check.CheckRequest`'s inputs ──read──▶ Motion, Skeleton or Model
──check_frames──▶ the pictures it compares and the drawn bones' joints.

    request.motion ──read_motion──▶ Motion          request.skeleton / .model ──load_drawn──▶ (Skeleton, Model)
    Motion + request.frames / start / end / speed ──selected_times──▶ motion frames
    Motion + Skeleton or Model + frames + RenderOptions ──check_frames──▶ Drawn (pictures, view, joints)

Warnings go to ``warn`` (default :func:`preview.log.warn`); nothing here
prints. The words of the errors are those of the command line (``--frames``,
``--entry``), whose options the request's fields are.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from preview.errors import MotFormatError, SkeletonError, UsageError
from preview.log import warn as log_warn
from preview.mot.motion import Motion

#: ``progress(frames, total, label)``: the frames as they are drawn, wrapped (a progress bar) or as they are.
Progress = Callable[[Iterable, int, str], Iterable]


def read_motion(request, warn: Callable[[str], None] = log_warn) -> Motion:
    """The request's motion: a ``.mot``, ``ARCHIVE.dat:MEMBER`` read out of its archive, or a ``.bvh``
    encoded in memory (full precision, as ``encode`` would write it, but not limited to the 254 curves a
    file holds); read failures are one :class:`MotFormatError`, tolerated problems warnings."""
    from preview.model.archive import is_member_spec, read_member
    from preview.mot.read import read_mot

    path = request.motion
    if path.lower().endswith(".bvh"):
        from preview.convert.bvh_motion import encode_bvh_file

        return encode_bvh_file(path, index_map=request.index_map, family="full", warn=warn,
                               positions=request.bvh_positions, written=False).motion
    try:
        source = read_member(path) if is_member_spec(path) else path
        motion = read_mot(source, any_magic=request.any_magic, strict=request.strict, name=path, game=request.game)
    except OSError as exc:
        raise MotFormatError(f"cannot read: {exc.strerror or exc}", file=path) from None
    for line in motion.warnings:
        warn(f"{path}: {line}")
    return motion


def load_skeleton_of(path: str, request, *, entry, drawn: bool = False, warn: Callable[[str], None] = log_warn,
                     index_map: str | None = None):
    """The skeleton at ``path`` with the request's view of it: ``index_map``, ``entry`` (of an MD or SCR),
    ``skin``, ``root``, ``up`` and ``scale``. ``drawn``: for a picture, so at least one bone must be drawn."""
    from preview.skeletons.loader import is_game_model_name, load_skeleton

    if entry is not None and not is_game_model_name(path):
        warn(f"--entry {entry}: {path} is not a game model (.md, .mdb, .scr); --entry is ignored")
    skeleton = load_skeleton(path, index_map=index_map, entry=entry, skin=request.skin, up=request.up,
                             scale=request.scale, warn=warn, root=request.root)
    if drawn and not skeleton.drawn.any():
        raise SkeletonError('every bone has "draw": false; there is nothing to draw', path="$.bones", file=path)
    return skeleton


def load_drawn(request, warn: Callable[[str], None] = log_warn):
    """What the request draws: ``(skeleton, model)``.

    Without a model: the skeleton (with the index map, skin, root, up and
    scale) and no model. With one: the model read whole (``entry`` picks a
    container's entry) and the skeleton that drives its bones instead of its
    own, or None for its own (then the index map applies to the model's
    skeleton).
    """
    if not request.model:
        if request.bones:
            raise UsageError("--bones draws the skeleton over a --model mesh; without --model the stick "
                             "figure is all that is drawn")
        return load_skeleton_of(request.skeleton, request, entry=request.entry, drawn=True, warn=warn,
                                index_map=request.index_map), None
    from dataclasses import replace

    from preview.model.read import load_model
    from preview.skeletons.loader import is_game_model_name

    model = load_model(request.model, entry=request.entry)
    for line in model.warnings:
        warn(f"{request.model}: {line}")
    if request.skeleton:
        # The entry picks the model's entry; it picks the skeleton's only when that is a game model too.
        entry = request.entry if is_game_model_name(request.skeleton) else None
        return load_skeleton_of(request.skeleton, request, entry=entry, warn=warn,
                                index_map=request.index_map), model
    if request.index_map:
        model = replace(model, skeleton=load_skeleton_of(request.model, request, entry=request.entry, warn=warn,
                                                         index_map=request.index_map))
    return None, model


def selected_times(motion: Motion, request, fps: float) -> list[float]:
    """The motion frames an update keeps: ``request.frames`` (each within the motion), else
    ``start`` to ``end`` at ``fps`` frames a second, played at ``speed``; each checked for range,
    and a start or end outside the motion's frames 0..N-1 is refused (a single pose is held: any
    frame shows it)."""
    if request.frames:
        return frames_in_motion(list(request.frames), motion)
    from preview.mot.layout import FPS_RANGE, MAX_FRAMES, SPEED_RANGE
    from preview.posing.sample import frame_times

    start, end, speed = request.start, request.end, request.speed
    frames = (-MAX_FRAMES, MAX_FRAMES)
    for option, value, (low, high) in (("--fps", fps, FPS_RANGE), ("--speed", speed, SPEED_RANGE),
                                       ("--start", start, frames), ("--end", end, frames)):
        if value is not None and not low <= value <= high:
            raise UsageError(f"{option} {value:g}: expected {low:g} to {high:g}")
    last = motion.frame_count - 1
    for flag, value in (("--start", start), ("--end", end)):
        if last > 0 and value is not None and math.isfinite(value) and not 0 <= value <= last:
            raise UsageError(f"{flag} {value:g}: outside the motion, whose frames are 0..{last}")
    try:
        return frame_times(motion.frame_count, start=start, end=end, fps=fps, speed=speed)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def frames_in_motion(times: list[float], motion: Motion) -> list[float]:
    """``--frames`` checked against the motion: every one within its frames 0..N-1, or UsageError.
    A single pose (one frame) is held: every frame shows it."""
    if motion.frame_count <= 1:
        return times
    last = motion.frame_count - 1
    outside = [t for t in times if not 0 <= t <= last]
    if outside:
        listed = ", ".join(f"{t:g}" for t in outside)
        raise UsageError(f"--frames {listed}: outside the motion, whose frames are 0..{last}")
    return times


@dataclass
class Drawn:
    """What a check drew: the pictures, the view they were drawn under and the one fitted to the
    motion now (the same unless pinned), and the drawn bones' joints at each frame."""

    frames: list[np.ndarray]     # or a generator of them (check_frames keep=False)
    view: object                 # preview.view.plan.View drawn under
    fitted: object               # the View fitted to the motion now
    skeleton: object             # the Skeleton that was posed
    names: list[str]             # (D,) the drawn bones
    parents: np.ndarray          # (D,) their parents among them, -1 for roots
    joints: np.ndarray           # (F, D, 3) world metres


def check_frames(request, motion: Motion, skeleton, model, times, options, *, pin: dict | None = None,
                 keep: bool = True, progress: Progress | None = None) -> Drawn:
    """The pictures a check compares (the stick figure, or with a model the skinned mesh, the stick
    figure over it with ``request.bones``), drawn under the recorded view ``pin`` when given; each
    frame through ``progress`` when given. The frames are a list, or with ``keep=False`` a generator
    that renders each as it is asked for (close it to let the GL context go)."""
    from preview.posing.posed import PosedMotion, pose_motion
    from preview.render.motion import drawn_figure, figure_renderer, model_renderer

    # The drawn bones' joints first: nothing below may fail once a renderer holds a GL context.
    posed = skeleton if skeleton is not None else model.skeleton
    figure = drawn_figure(pose_motion(motion, posed, times, warn=None, source=request.motion), posed)
    names = [posed.names[k] for k in np.flatnonzero(posed.drawn)]
    # A notice that the camera follows is for a view that is fitted; a recorded one is not.
    info = (lambda message: None) if pin is not None else None
    if model is None:
        renderer = figure_renderer(PosedMotion(motion, skeleton, times), skeleton, options, warn=log_warn,
                                   source=request.motion, pin=pin, info=info)
    else:
        renderer = model_renderer(motion, model, times, options, skeleton=skeleton, bones=request.bones,
                                  warn=log_warn, source=request.motion, model_source=request.model, pin=pin,
                                  info=info)
    frames = _frames(renderer, len(times), progress, request.motion)
    if keep:
        frames = list(frames)
    return Drawn(frames, renderer.view, renderer.fitted_view, posed, names, np.asarray(figure.parents),
                 np.asarray(figure.positions))


def _frames(renderer, count: int, progress: Progress | None, name: str):
    """The renderer's frames as they are asked for; closing the generator (or reaching its end)
    closes the renderer, and with it the GL context."""
    with renderer:
        frames = renderer.frames()
        yield from (frames if progress is None else progress(frames, count, name))
