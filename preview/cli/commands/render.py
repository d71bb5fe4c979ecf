"""``render``: Motion + skeleton ──pipeline──▶ frames ──write──▶ GIF/APNG/WebP/MP4/PNG/sheet."""

from __future__ import annotations

import math
import os
import sys

from ...batch import OK, JobResult
from ...errors import OutputError, UsageError
from ..common import (
    EXIT_OK,
    PROG,
    bvh_skeleton_default,
    load_drawn,
    load_motion,
    palette_sample,
    printing_warnings,
    progress,
    render_options,
    selected_times,
    spread,
    warn,
)


def render_file(args) -> str:
    """Render ``args.motion`` to ``args.output``; returns the summary (``wrote out.gif: …``).

    Everything is checked before any rendering: the output path and format,
    the picture options, the motion and the skeleton.
    """
    from ...pipeline import PosedMotion, figure_renderer, model_renderer
    from ...write import check_buffered, check_output_path, even_size, open_writer, output_kind, write_frames

    if args.sheet is not None:
        if args.format:
            raise UsageError("--sheet writes one PNG; leave out --format")
        if os.path.splitext(args.output)[1].lower() != ".png":
            raise OutputError("--sheet writes a PNG; expected a file name ending in .png", file=args.output)
        kind = "sheet"
    else:
        kind = output_kind(args.output, args.format)
    check_output_path(args.output, kind, inputs=[args.motion, args.skeleton, args.index_map, args.model])
    options = render_options(args)
    motion = load_motion(args.motion, args)
    skeleton, model = load_drawn(args)
    if model is not None and getattr(args, "labels", False):
        raise UsageError("--labels names the stick figure's joints; it cannot be used with --model")
    times = selected_times(motion, args)
    w, h = options.size
    check_buffered(kind, w, h, len(times), args.output)      # WebP/APNG hold every frame: refuse up front
    if model is None:
        # Posed a chunk of frames at a time, checked and planned in a first pass: memory flat in frames.
        renderer = figure_renderer(PosedMotion(motion, skeleton, times), skeleton, options, warn=warn,
                                   source=args.motion)
    else:
        renderer = model_renderer(motion, model, times, options, skeleton=skeleton, bones=args.bones, warn=warn,
                                  source=args.motion, model_source=args.model)
    loop = motion.loop if args.loop is None else args.loop
    if kind == "mp4" and even_size(w, h) != (w, h):
        pw, ph = even_size(w, h)
        warn(f"{args.output}: H.264 video needs an even width and height; {w}×{h} is padded to {pw}×{ph} "
             f"by repeating the last {'column' if pw != w else 'row'}{' and row' if pw != w and ph != h else ''}")
    with renderer:
        def frames(indices=None):
            if not args.labels:
                return renderer.frames(indices)
            from ...labels import drawn_names, labelled
            return labelled(renderer.frames(indices), renderer, drawn_names(skeleton), indices)

        if kind == "sheet":
            shown = spread(len(times), args.sheet)
            writer = open_writer(args.output, kind, fps=args.fps, loop=loop,
                                 labels=[f"frame {times[i]:g}" for i in shown])
            count = write_frames(frames(shown), writer)
            columns = math.ceil(math.sqrt(count))
            return (f"wrote {args.output}: {count} frames of {w}×{h} in a {columns}×{math.ceil(count / columns)} "
                    f"grid")
        palette_frames = [palette_sample(f) for f in frames(spread(len(times), 8))] if kind == "gif" else None
        writer = open_writer(args.output, kind, fps=args.fps, loop=loop, palette_frames=palette_frames)
        count = write_frames(progress(frames(), len(times), args.quiet, args.output), writer)
    return (f"wrote {args.output}: {count} frames, {w}×{h}, {count / args.fps:.2f} s"
            + (", loops" if loop and kind in ("gif", "webp", "apng") else ""))


def cmd_render(args) -> int:
    bvh_skeleton_default(args)
    if not args.skeleton and not args.model:
        raise UsageError("rendering needs --skeleton FILE (the bone hierarchy) or --model FILE (a game model)")
    if not args.output:
        raise UsageError("rendering needs -o OUTPUT (.gif, .apng, .webp, .mp4, .png, a %04d.png pattern "
                         "or a directory)")
    if args.sheet is not None and args.sheet < 1:
        raise UsageError(f"--sheet {args.sheet}: expected at least 1 frame")
    from ...batch import expand_archives

    args.motions, from_archive = expand_archives(args.motions)
    if len(args.motions) > 1 or from_archive or args.shard:
        from ..batch import run_batch

        return run_batch(args, render_job)
    args.motion = args.motions[0]
    summary = render_file(args)
    if not args.quiet:
        print(f"{PROG}: {summary}", file=sys.stderr)
    return EXIT_OK


def render_job(args) -> JobResult:
    """A batch's ``render`` of one motion (preview.cli.batch); its warnings name the motion."""
    with printing_warnings(args.motion):
        return JobResult(args.motion, OK, render_file(args))
