"""A command's inputs read as the library's objects: what ``render``, ``check`` (the command, its batches and
:func:`preview.checks.check.check`), ``export``, ``inspect`` and ``skeleton`` read alike.

    motion path (.mot, ARCHIVE.dat:MEMBER, .bvh) ──read_motion──▶ Motion
    rig path (.json, .bvh, .glb, .gltf, .vrm, a game model) ──load_rig──▶ Skeleton
    skeleton and/or model ──load_drawn──▶ (Skeleton, Model): what a picture draws
    Motion + start, end, fps, speed ──motion_times──▶ the motion frames an output shows

Each takes the options it needs by keyword, as the command line names them
(``index_map`` is ``--index-map``); the command line and a ``CheckRequest``
hand over their own fields. Read failures are one :class:`~preview.errors.PreviewError`,
in the command line's words; tolerated problems go to ``warn`` (default
:func:`preview.log.warn`). Nothing here prints.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from preview.errors import MotFormatError, SkeletonError, UsageError
from preview.log import warn as log_warn
from preview.mot.motion import Motion

Warn = Callable[[str], None]


def read_motion(path: str, *, any_magic: bool = False, strict: bool = False, game: str | None = None,
                index_map: str | None = None, bvh_positions: str | None = None, warn: Warn = log_warn) -> Motion:
    """The motion at ``path``: a ``.mot``, ``ARCHIVE.dat:MEMBER`` read out of its archive, or a ``.bvh``
    encoded in memory (full precision, as ``encode`` would write it, but not limited to the 254 curves a
    file holds; ``index_map`` and ``bvh_positions`` are its options). A file that cannot be read is a
    :class:`MotFormatError`; each problem the reader tolerated is a warning naming the file."""
    from preview.model.archive import is_member_spec, read_member
    from preview.mot.read import read_mot

    if path.lower().endswith(".bvh"):
        from preview.convert.bvh_motion import encode_bvh_file

        return encode_bvh_file(path, index_map=index_map, family="full", warn=warn, positions=bvh_positions,
                               written=False).motion
    try:
        source = read_member(path) if is_member_spec(path) else path
        motion = read_mot(source, any_magic=any_magic, strict=strict, name=path, game=game)
    except OSError as exc:
        raise MotFormatError(f"cannot read: {exc.strerror or exc}", file=path) from None
    for line in motion.warnings:
        warn(f"{path}: {line}")
    return motion


def load_rig(path: str, *, index_map: str | None = None, entry: int | None = None, skin: int | None = None,
             up: str | None = None, scale: float | None = None, root: str | None = None, drawn: bool = False,
             warn: Warn = log_warn):
    """The skeleton at ``path`` (.json, .bvh, .glb, .gltf, .vrm, a game model or an archive member) with
    ``--index-map``, ``--entry`` (of an MD or SCR; a warning says it is ignored for anything else),
    ``--skin``, ``--up``, ``--scale`` and ``--root``. ``drawn``: for a picture, so at least one bone
    must be drawn."""
    from preview.skeletons.loader import is_game_model_name, load_skeleton

    if entry is not None and not is_game_model_name(path):
        warn(f"--entry {entry}: {path} is not a game model (.md, .mdb, .scr); --entry is ignored")
    skeleton = load_skeleton(path, index_map=index_map, entry=entry, skin=skin, up=up, scale=scale, warn=warn,
                             root=root)
    if drawn and not skeleton.drawn.any():
        raise SkeletonError('every bone has "draw": false; there is nothing to draw', path="$.bones", file=path)
    return skeleton


def load_drawn(*, skeleton: str | None, model: str | None = None, bones: bool = False, entry: int | None = None,
               index_map: str | None = None, skin: int | None = None, up: str | None = None,
               scale: float | None = None, root: str | None = None, ps2: bool = False, warn: Warn = log_warn):
    """What a picture draws: ``(Skeleton, Model)``.

    Without a ``model``: the ``skeleton`` (with the index map, skin, root, up
    and scale) and no model. With one: the model read whole (``entry`` picks a
    container's entry; ``ps2``: the PS2 release's weights) and the
    ``skeleton`` that drives its bones instead of its own, or None for its
    own (then the index map applies to the model's skeleton). ``bones`` (the
    stick figure over the mesh) needs a model.
    """
    view = dict(skin=skin, up=up, scale=scale, root=root, warn=warn)
    if not model:
        if bones:
            raise UsageError("--bones draws the skeleton over a --model mesh; without --model the stick "
                             "figure is all that is drawn")
        return load_rig(skeleton, index_map=index_map, entry=entry, drawn=True, **view), None
    from dataclasses import replace

    from preview.model.read import load_model
    from preview.skeletons.loader import is_game_model_name

    loaded = load_model(model, entry=entry, ps2=ps2)
    for line in loaded.warnings:
        warn(f"{model}: {line}")
    if skeleton:
        # The entry picks the model's entry; it picks the skeleton's only when that is a game model too.
        own_entry = entry if is_game_model_name(skeleton) else None
        return load_rig(skeleton, index_map=index_map, entry=own_entry, **view), loaded
    if index_map:
        loaded = replace(loaded, skeleton=load_rig(model, index_map=index_map, entry=entry, **view))
    return None, loaded


def motion_times(motion: Motion, *, fps: float, start: float | None = 0.0, end: float | None = None,
                 speed: float | None = 1.0) -> list[float]:
    """The motion frames an output shows: ``start`` to ``end`` at ``fps`` frames a second, played at
    ``speed``; each checked for range, and a start or end outside the motion's frames 0..N-1 is refused
    (a single pose is held: any frame shows it)."""
    from preview.mot.layout import FPS_RANGE, MAX_FRAMES, SPEED_RANGE
    from preview.posing.sample import frame_times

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
