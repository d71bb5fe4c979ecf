"""What the commands share: exit codes, warnings on stderr, and the
argument ──▶ library object steps (a motion, a skeleton, RenderOptions, the frame times).
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import sys

import numpy as np

from preview.errors import PreviewError, UsageError
from preview.files.oserror import describe, one_line
from preview.log import logger
from preview.log import warn as log_warn
from preview.mot.motion import Motion

EXIT_OK, EXIT_MISMATCH, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


PROG = "mot-preview"


class StderrWarnings(logging.Handler):
    """Prints each record of the ``preview`` logger as ``mot-preview: warning: <message>`` on stderr,
    a notice (level INFO) as ``mot-preview: note: <message>`` unless ``quiet``; ``motion`` set (a
    batch job), a message that does not start with it is prefixed with it."""

    def __init__(self, motion: str | None = None, quiet: bool = False):
        super().__init__(logging.WARNING if quiet else logging.INFO)
        self.motion = motion
        self.held: list[str] | None = None      # lines kept back instead of printed (holding_warnings)

    def emit(self, record: logging.LogRecord) -> None:
        message = record.getMessage()
        if self.motion and not message.startswith(self.motion):
            message = f"{self.motion}: {message}"
        kind = "warning" if record.levelno >= logging.WARNING else "note"
        line = f"{PROG}: {kind}: {one_line(message)}"
        if self.held is not None:
            self.held.append(line)
        else:
            print(line, file=sys.stderr)


def _installed() -> StderrWarnings | None:
    return next((h for h in logger.handlers if isinstance(h, StderrWarnings)), None)


@contextlib.contextmanager
def printing_warnings(motion: str | None = None, *, quiet: bool = False):
    """Within it, the library's warnings (and :func:`warn`'s) are printed on stderr, naming ``motion``
    if given, and its notices unless ``quiet`` (-q). Installs one handler, or names the motion on the
    one already installed; undone on exit."""
    handler = _installed()
    if handler is not None:
        previous, handler.motion = handler.motion, motion or handler.motion
        try:
            yield handler
        finally:
            handler.motion = previous
        return
    handler = StderrWarnings(motion, quiet)
    previous_level = logger.level
    if logger.getEffectiveLevel() > logging.INFO:
        logger.setLevel(logging.INFO)          # the logger passes notices on; the handler decides
    logger.addHandler(handler)
    try:
        yield handler
    finally:
        logger.removeHandler(handler)
        logger.setLevel(previous_level)


@contextlib.contextmanager
def holding_warnings():
    """Within it, the warning lines :func:`printing_warnings` would print are kept in the list it
    yields instead, for the caller to print or drop (``watch``: a failed render says one line)."""
    with printing_warnings() as handler:
        previous, handler.held = handler.held, []
        try:
            yield handler.held
        finally:
            handler.held = previous


def failure_line(exc: BaseException) -> str:
    """The one stderr line of a command's :class:`PreviewError` or ``OSError``."""
    if isinstance(exc, OSError):
        where = f"{exc.filename}: " if exc.filename else ""
        return f"{PROG}: {one_line(where + describe(exc))}"
    return f"{PROG}: {one_line(str(exc))}"      # a newline in a path stays on the line


def warn(message: str) -> None:
    """One warning line on stderr (data goes to stdout only); in a batch, it names the motion."""
    if _installed() is None:          # called outside a command (a program, a test): print it as one would
        with printing_warnings():
            log_warn(message)
    else:
        log_warn(message)


def load_motion(path: str, args) -> Motion:
    """Read a motion for a command (:func:`preview.inputs.load.read_motion` with its options): a ``.mot``,
    ``ARCHIVE.dat:MEMBER`` or a ``.bvh``; a whole archive only where the command takes one."""
    from preview.inputs.load import read_motion
    from preview.model.archive import is_archive_path

    if is_archive_path(path) and getattr(args, "command", None) not in ("render", "check"):
        raise UsageError(f"{path} is a .dat archive; name one motion in it, ARCHIVE.dat:MEMBER "
                         f"(see {PROG} list {path})")
    return read_motion(path, any_magic=getattr(args, "any_magic", False), strict=getattr(args, "strict", False),
                       game=getattr(args, "game", None), index_map=getattr(args, "index_map", None),
                       bvh_positions=getattr(args, "bvh_positions", None), warn=warn)


def load_skeleton_arg(path: str, index_map: str | None, args):
    """The skeleton a command was given (:func:`preview.inputs.load.load_rig`), with --index-map, --entry,
    --skin, --root, --up and --scale."""
    from preview.inputs.load import load_rig

    return load_rig(path, index_map=index_map, entry=getattr(args, "entry", None), skin=getattr(args, "skin", None),
                    up=getattr(args, "up", None), scale=getattr(args, "scale", None), root=getattr(args, "root", None),
                    warn=warn)


def parse_size(text) -> tuple[int, int]:
    """``"640x480"`` → (640, 480); checked against the renderer's limits before anything is allocated.

    A ``(width, height)`` tuple (the parser's default is RenderOptions.size itself) is checked the same way."""
    from preview.view.options import check_size

    if isinstance(text, tuple):
        w, h = text
        text = f"{w}x{h}"
    else:
        try:
            w, h = (int(v) for v in text.lower().replace("×", "x").split("x"))
        except ValueError:
            raise UsageError(f"--size {text!r}: expected WIDTHxHEIGHT, e.g. 480x480") from None
    try:
        return check_size((w, h))
    except PreviewError as exc:
        raise UsageError(f"--size {text}: {exc.message}") from None


#: The option that gives each number of RenderOptions.
OPTION_OF = {"azimuth": "--azimuth", "elevation": "--elevation", "distance": "--distance", "zoom": "--zoom",
             "frame_rate": "--fps"}


def render_options(args):
    """RenderOptions from the command line (camera, size, backend, ground); a number out of range is
    a UsageError naming its option; without --azimuth, a model is seen from its three-quarter view
    (:func:`preview.view.options.default_azimuth`)."""
    from preview.errors import RenderError
    from preview.view.options import RenderOptions, default_azimuth

    azimuth = default_azimuth(bool(getattr(args, "model", None))) if args.azimuth is None else args.azimuth
    try:
        return RenderOptions(size=parse_size(args.size), azimuth=azimuth, elevation=args.elevation,
                             distance=args.distance, zoom=args.zoom, follow=args.follow,
                             backend=args.backend, ground=not args.no_ground,
                             antialias="none" if args.no_antialias else RenderOptions.antialias,
                             frame_rate=getattr(args, "fps", RenderOptions.frame_rate))
    except RenderError as exc:
        if exc.where not in OPTION_OF:
            raise
        value = getattr(args, "fps" if exc.where == "frame_rate" else exc.where)
        raise UsageError(f"{OPTION_OF[exc.where]} {value:g}: {exc.message}") from None


def selected_times(motion: Motion, args):
    """The motion frames the output shows, from --start/--end/--fps/--speed
    (:func:`preview.inputs.load.motion_times`)."""
    from preview.inputs.load import motion_times

    return motion_times(motion, fps=args.fps, start=args.start, end=args.end, speed=args.speed)


def spread(n: int, k: int) -> list[int]:
    """k indices spread evenly over range(n) (fewer when n < k)."""
    return sorted({int(round(i)) for i in np.linspace(0, n - 1, min(n, k))})


def progress(iterable, total: int, quiet: bool, label: str):
    """A progress bar on stderr, only when stderr is a terminal and not --quiet (else ``iterable``
    itself: tqdm is imported only for a bar that shows)."""
    if quiet or not sys.stderr.isatty():
        return iterable
    from tqdm import tqdm

    return tqdm(iterable, total=total, unit="frame", desc=label, file=sys.stderr, leave=False)


def bvh_skeleton_default(args) -> None:
    """A single .bvh motion is posed on its own hierarchy unless --skeleton (or --model) says otherwise."""
    motions = getattr(args, "motions", None) or [getattr(args, "motion", "")]
    if (not args.skeleton and not getattr(args, "model", None) and len(motions) == 1
            and motions[0].lower().endswith(".bvh")):
        args.skeleton = motions[0]


def archive_model_default(args, *, as_skeleton: bool = False) -> str:
    """Motions that all come from one ``.dat`` archive (given whole or as members) are drawn on that
    archive's one model unless --skeleton or --model says otherwise, as the game draws them; a
    warning says so. ``as_skeleton``: the model's skeleton is the ``--skeleton`` (``export``).
    Returns "" or, when the archive cannot give one (none, several), the words the usage error
    adds."""
    if args.skeleton or getattr(args, "model", None):
        return ""
    from preview.model.archive import is_archive_path, is_member_spec, model_spec, split_member_spec

    def archive_of(motion: str) -> str | None:
        return motion if is_archive_path(motion) else split_member_spec(motion)[0] if is_member_spec(motion) else None

    motions = getattr(args, "motions", None) or [getattr(args, "motion", "")]
    archives = [archive_of(m) for m in motions]
    if None in archives or len({os.path.realpath(a) for a in archives}) != 1:
        return ""
    archive = archives[0]
    try:
        spec = model_spec(archive)
    except PreviewError as exc:
        if exc.where:          # damaged at a byte: the archive's own error, naming it and the place
            raise
        return f"; {exc.message.replace('the archive', os.path.basename(archive), 1)}"
    if as_skeleton:
        args.skeleton = spec
        warn(f"no --skeleton: the skeleton of the archive's own model, {spec}")
    else:
        args.model = spec
        warn(f"no --skeleton or --model: drawn on the archive's own model, {spec}")
    return ""


def load_drawn(args):
    """What a render or check draws: ``(skeleton, model)`` (:func:`preview.inputs.load.load_drawn` with
    --skeleton, --model, --bones, --entry, --index-map, --skin, --up, --scale, --root and --ps2)."""
    from preview.inputs.load import load_drawn as load_inputs

    return load_inputs(skeleton=args.skeleton, model=getattr(args, "model", None), bones=getattr(args, "bones", False),
                       entry=getattr(args, "entry", None), index_map=args.index_map, skin=getattr(args, "skin", None),
                       up=getattr(args, "up", None), scale=getattr(args, "scale", None),
                       root=getattr(args, "root", None), ps2=getattr(args, "ps2", False), warn=warn)


def palette_sample(frame: np.ndarray, pixels: int = 2**18) -> np.ndarray:
    """Every n-th row and column of ``frame`` (H, W, 3), at most ``pixels`` in all: the GIF palette is
    chosen from 8 of these, so an 8192² GIF does not hold 8 full frames (1.6 GB) for it. The
    figure's flat colours cover whole regions, so they survive the sampling."""
    step = max(1, math.ceil(math.sqrt(frame.shape[0] * frame.shape[1] / pixels)))
    return np.ascontiguousarray(frame[::step, ::step])


# Options that change the picture: with `check` they come from the golden set,
# so giving one without --update would be silently ignored. Refuse instead.
PICTURE_OPTIONS = ("--size", "--azimuth", "--elevation", "--distance", "--zoom", "--follow", "--no-follow",
                   "--no-ground",
                   "--backend", "--start", "--end", "--fps", "--speed", "--frames", "--no-antialias", "--up",
                   "--scale", "--bones")


def parse_frames(text: str) -> list[float]:
    try:
        times = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise UsageError(f"--frames {text!r}: expected comma-separated frame numbers, e.g. 0,10,20.5") from None
    if not times or not all(math.isfinite(t) for t in times):
        raise UsageError(f"--frames {text!r}: expected at least one finite frame number")
    return times


def check_file_beside(path: str, made: str, kind: str, inputs=()) -> None:
    """:func:`preview.output.registry.check_output_path` for a file (``--junit``) that may lie directly in ``made``,
    a directory the command makes before it writes the file (``--report``, ``report merge -o``)."""
    from preview.output.registry import check_output_path

    inside = os.path.abspath(os.path.dirname(os.path.abspath(path))) == os.path.abspath(made)
    if inside and not os.path.isdir(made):
        check_output_path(made, "png-dir")           # the directory can be made where it is
        return
    check_output_path(path, kind, inputs=inputs)


def report_place(args) -> dict:
    """Where a check's run report goes and what it records, from the command line: the keywords of
    preview.checks.report's write_single_report and write_batch_report."""
    return {"report_dir": args.report, "golden": args.golden, "junit": getattr(args, "junit", None),
            "shard": getattr(args, "shard", None)}


def load_archive_arg(path: str):
    """An archive a command was given, its tolerated problems said as warnings."""
    from preview.model.archive import load_archive

    archive = load_archive(path)
    for line in archive.warnings:
        warn(f"{path}: {line}")
    return archive
