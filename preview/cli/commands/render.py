"""``render``: Motion + skeleton ──pipeline──▶ frames ──write──▶ GIF/APNG/WebP/MP4/PNG/sheet."""

from __future__ import annotations

import os
import sys

from preview.batch.jobs import Job, JobResult
from preview.checks.verdict import OK
from preview.cli.common import (
    EXIT_OK,
    PROG,
    archive_model_default,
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
from preview.errors import OutputError, UsageError

#: A GIF whose frames take no more than this (bytes, as drawn) is drawn once, held whole: the
#: frames its palette is chosen from are not drawn again, and the palette is chosen while the
#: others are drawn (as many bytes as frames may wait for the encoding thread).
HELD_BYTES = 64 * 2**20


def render_file(args, *, encoding=None) -> str:
    """Render ``args.motion`` to ``args.output``; returns the summary (``wrote out.gif: …``).

    Everything is checked before any rendering: the output path and format,
    the picture options, the motion and the skeleton. ``encoding``: what makes
    the second process a large output is encoded in (default
    :class:`preview.output.process.EncodingProcess`; ``watch`` hands over one started
    before it was needed).
    """
    from preview.output import process as encoder
    from preview.output.registry import check_output_fits, check_output_path, output_kind, writer_class

    if args.sheet is not None:
        if args.format:
            raise UsageError("--sheet writes one PNG; leave out --format")
        if os.path.splitext(args.output)[1].lower() != ".png":
            raise OutputError("--sheet writes a PNG; expected a file name ending in .png", file=args.output)
        kind = "sheet"
    else:
        kind = output_kind(args.output, args.format)
    check_output_path(args.output, kind, inputs=[args.motion, args.skeleton, args.index_map, args.model,
                                                 *(spec.partition("=")[2] for spec in args.texture)])
    writer_type = writer_class(kind, args.output)
    options = render_options(args)
    motion = load_motion(args.motion, args)
    skeleton, model = load_drawn(args)
    if args.texture and model is None:
        raise UsageError("--texture textures a game model's meshes: it needs --model")
    from preview.model.texture import load_textures

    textures = load_textures(args.texture, model.meshes, warn=warn) if args.texture else None
    times = selected_times(motion, args)
    shown = spread(len(times), args.sheet) if args.sheet is not None else None    # a sheet's tiles
    w, h = options.size
    # Frames the output cannot hold, or cannot keep in memory (APNG, a sheet): refused up front.
    check_output_fits(kind, w, h, len(times) if shown is None else len(shown), args.output)
    # A large streamed output is smoothed and encoded in a second process, started now so that
    # it imports while this one loads the renderer (preview.output.process).
    apart = None
    if shown is None and not args.labels and not writer_type.held_bytes_per_pixel \
            and encoder.worthwhile(len(times), w, h):
        apart = (encoding or encoder.EncodingProcess)()
    try:
        return _render(args, kind, writer_type, options, motion, skeleton, model, times, shown, apart,
                       textures=textures)
    finally:
        if apart is not None:
            apart.abort()              # nothing if it committed; else its temporary files go


def _render(args, kind, writer_type, options, motion, skeleton, model, times, shown, apart, *,
            textures=None) -> str:
    """render_file's rendering and writing; ``apart``: the encoding process started for it, or None;
    ``textures``: texture index → image, for the model's meshes."""
    from preview.output import process as encoder
    from preview.output.registry import open_writer, write_frames
    from preview.posing.posed import PosedMotion, pose_motion
    from preview.render.motion import drawn_figure, figure_renderer, model_renderer

    w, h = options.size
    label_joints = None                                     # the stick figure's own joints
    if model is None:
        # Posed a chunk of frames at a time, checked and planned in a first pass: memory flat in frames.
        renderer = figure_renderer(PosedMotion(motion, skeleton, times), skeleton, options, warn=warn,
                                   source=args.motion)
    else:
        renderer = model_renderer(motion, model, times, options, skeleton=skeleton, bones=args.bones, warn=warn,
                                  source=args.motion, model_source=args.model, textures=textures)
        skeleton = model.skeleton if skeleton is None else skeleton
        if args.labels:
            # The mesh renderer holds the skinned mesh's boxes, not joints: the names go at the
            # joints of the skeleton that moves the mesh, posed again (cheap next to skinning;
            # the warnings were given the first time).
            joints = pose_motion(motion, skeleton, times, warn=None, source=args.motion)
            label_joints = drawn_figure(joints, skeleton, None)[0]
    loop = motion.loop if args.loop is None else args.loop
    note = writer_type.note(w, h)
    if note:
        warn(f"{args.output}: {note}")
    with renderer:
        def frames(indices=None):
            if not args.labels:
                return renderer.frames(indices)
            from preview.render.labels import drawn_names, labelled
            return labelled(renderer.frames(indices), renderer, drawn_names(skeleton), indices, label_joints)

        palette_frames, held = None, None
        if writer_type.palette_samples:
            picks = spread(len(times), writer_type.palette_samples)
            drawn = list(frames(picks))
            if apart is None and shown is None and len(times) * w * h * 3 <= HELD_BYTES:
                held = dict(zip(picks, drawn))             # a short output: no frame is drawn twice
            palette_frames = [palette_sample(f) for f in drawn]
            del drawn
        opening = dict(fps=args.fps, loop=loop, palette_frames=palette_frames,
                       labels=None if shown is None else [f"frame {times[i]:g}" for i in shown])
        writer = None
        if apart is not None:
            try:
                writer = apart.open(args.output, kind, **opening)
            except encoder.EncoderUnavailable as exc:     # render_file aborts it
                warn(f"{args.output}: {exc}; encoding in this process")
        if writer is not None:
            encoder.write_drawn(progress(renderer.drawn(), len(times), args.quiet, args.output), writer)
        elif held is not None:
            writer = _write_held(args, kind, opening, frames, held, len(times))
        else:
            writer = open_writer(args.output, kind, **opening)
            stream = frames(shown)
            if shown is None:
                stream = progress(stream, len(times), args.quiet, args.output)
            write_frames(stream, writer)
    return f"wrote {args.output}: {writer.summary(args.fps, loop)}"


def _write_held(args, kind, opening: dict, frames, held: dict, count: int):
    """A short GIF's frames to its writer, ``held``: the palette's frames already drawn (index →
    pixels), ``frames(indices)`` draws the others. The writer chooses its palette (Pillow's
    quantizer, which releases the GIL) in a thread while the frames the palette did not take are
    drawn; once it has, the frames go out in order, the rest drawn as the writer takes them.
    Returns the committed writer.

    The writer the thread opens is this function's to drop from before the thread starts: on any
    failure or interrupt, the thread is waited for and what it opened is aborted, so nothing the
    writer made at its opening stays behind."""
    from concurrent.futures import ThreadPoolExecutor

    from preview.output.registry import open_writer, write_frames

    opened: list = []     # the writer, once the thread has it

    def open_it():
        opened.append(open_writer(args.output, kind, **opening))
        return opened[-1]

    rest = [i for i in range(count) if i not in held]
    drawing = zip(rest, progress(frames(rest), len(rest), args.quiet, args.output))
    pool = ThreadPoolExecutor(1, thread_name_prefix="mot-preview-palette")
    try:
        opening_writer = pool.submit(open_it)
        for i, frame in drawing:
            held[i] = frame
            if opening_writer.done():
                break
        writer = opening_writer.result()
        pool.shutdown()

        def in_order():
            for i in range(count):
                while i not in held:
                    j, frame = next(drawing)
                    held[j] = frame
                yield held.pop(i)

        write_frames(in_order(), writer)         # commits, or aborts and raises
    except BaseException:
        pool.shutdown(wait=True, cancel_futures=True)   # the thread has opened the writer, or never will
        for made in opened:
            made.abort()
        raise
    return writer


def cmd_render(args) -> int:
    bvh_skeleton_default(args)
    hint = archive_model_default(args)
    if not args.skeleton and not args.model:
        raise UsageError("rendering needs --skeleton FILE (the bone hierarchy) or --model FILE (a game model)"
                         + hint)
    if not args.output:
        raise UsageError("rendering needs -o OUTPUT (.gif, .apng, .webp, .mp4, .png, a %04d.png pattern "
                         "or a directory)")
    if args.sheet is not None and args.sheet < 1:
        raise UsageError(f"--sheet {args.sheet}: expected at least 1 frame")
    from preview.batch.jobs import expand_archives

    args.motions, from_archive = expand_archives(args.motions)
    if len(args.motions) > 1 or from_archive or args.shard:
        from preview.cli.batch import run_batch

        return run_batch(args, render_job)
    args.motion = args.motions[0]
    summary = render_file(args)
    if not args.quiet:
        print(f"{PROG}: {summary}", file=sys.stderr)
    return EXIT_OK


def render_job(job: Job) -> JobResult:
    """A batch's ``render`` of one motion (preview.cli.batch): ``job.task``, the command's arguments for
    that motion and its output; its warnings name the motion."""
    with printing_warnings(job.motion):
        return JobResult(job.motion, OK, render_file(job.task))
