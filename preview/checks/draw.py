"""What a check draws: a :class:`~preview.checks.check.CheckRequest`'s inputs ──read──▶ Motion, Skeleton or Model
──check_frames──▶ the pictures it compares and the drawn bones' joints.

    request.motion ──read_motion──▶ Motion          request.skeleton / .model ──load_drawn──▶ (Skeleton, Model)
        (preview.inputs.load's, given the request's fields)
    Motion + request.frames / start / end / speed ──selected_times──▶ motion frames
    Motion + Skeleton or Model + frames + RenderOptions ──check_frames──▶ Drawn (pictures, view, joints)

Warnings go to ``warn`` (default :func:`preview.log.warn`); nothing here
prints. The words of the errors are those of the command line (``--frames``,
``--entry``), whose options the request's fields are.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from preview.errors import UsageError
from preview.inputs.load import load_drawn as load_input_drawn
from preview.inputs.load import motion_times
from preview.inputs.load import read_motion as read_input_motion
from preview.log import warn as log_warn
from preview.mot.motion import Motion

#: ``progress(frames, total, label)``: the frames as they are drawn, wrapped (a progress bar) or as they are.
Progress = Callable[[Iterable, int, str], Iterable]


def read_motion(request, warn: Callable[[str], None] = log_warn) -> Motion:
    """The request's motion (:func:`preview.inputs.load.read_motion` with its fields)."""
    return read_input_motion(request.motion, any_magic=request.any_magic, strict=request.strict, game=request.game,
                             index_map=request.index_map, bvh_positions=request.bvh_positions, warn=warn)


def load_drawn(request, warn: Callable[[str], None] = log_warn):
    """What the request draws: ``(skeleton, model)`` (:func:`preview.inputs.load.load_drawn` with its fields)."""
    return load_input_drawn(skeleton=request.skeleton, model=request.model, bones=request.bones,
                            entry=request.entry, index_map=request.index_map, skin=request.skin, up=request.up,
                            scale=request.scale, root=request.root, warn=warn)


def selected_times(motion: Motion, request, fps: float) -> list[float]:
    """The motion frames an update keeps: ``request.frames`` (each within the motion), else
    ``start`` to ``end`` at ``fps`` frames a second, played at ``speed``
    (:func:`preview.inputs.load.motion_times`)."""
    if request.frames:
        return frames_in_motion(list(request.frames), motion)
    return motion_times(motion, fps=fps, start=request.start, end=request.end, speed=request.speed)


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
