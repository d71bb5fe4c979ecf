"""The ``mot-preview`` command line.

Only argument parsing and wiring of the pipeline's functions happen here;
each sub-command is one small function. Every :class:`PreviewError` and
``OSError`` becomes one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys

from . import __version__
from .errors import MotFormatError, PreviewError
from .mot import FPS, Motion, read_mot

EXIT_OK, EXIT_MISMATCH, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
PROG = "mot-preview"


def warn(message: str) -> None:
    """One warning line on stderr (data goes to stdout only)."""
    print(f"{PROG}: warning: {message}", file=sys.stderr)


def load_motion(path: str, args) -> Motion:
    """Read a .mot for a command, turning read failures into one-line errors."""
    try:
        motion = read_mot(path, any_magic=getattr(args, "any_magic", False),
                          strict=getattr(args, "strict", False))
    except OSError as exc:
        raise MotFormatError(f"cannot read: {exc.strerror or exc}", file=path) from None
    for line in motion.warnings:
        warn(f"{path}: {line}")
    return motion


def _finite_or_none(x: float):
    return x if math.isfinite(x) else None


def _rounded(values, digits: int = 9) -> list:
    """Floats for JSON: NaN/inf become null (JSON has no such numbers)."""
    return [_finite_or_none(round(float(v), digits)) for v in values]


# --------------------------------------------------------------------------
# info


def curve_table(motion: Motion) -> list[dict]:
    """One row per curve, as ``info`` shows it."""
    from .sample import default_frames, sample_curve

    frames = default_frames(motion)
    rows = []
    for curve in motion.curves:
        row = {"bone": curve.bone, "code": curve.code, "family": curve.family,
               "channel": curve.channel_name, "keys": curve.keys}
        if curve.channel is not None:
            sampled = sample_curve(curve, frames)
            row.update(first_frame=int(curve.frames[0]), last_frame=int(curve.frames[-1]),
                       min=_finite_or_none(float(sampled.min())), max=_finite_or_none(float(sampled.max())))
            if curve.offset is not None:
                row["offset"] = curve.offset
        else:
            row["data"] = curve.data
        rows.append(row)
    return rows


def cmd_info(args) -> int:
    motion = load_motion(args.motion, args)
    rows = curve_table(motion)
    summary = {
        "file": args.motion, "magic": motion.magic.decode("latin-1"),
        "frame_count": motion.frame_count, "loop": motion.loop, "fps": FPS,
        "duration_s": round(motion.frame_count / FPS, 6),
        "curves": rows, "warnings": motion.warnings,
    }
    if args.json:
        json.dump(summary, sys.stdout, indent=2)
        print()
        return EXIT_OK
    n_unknown = len(motion.unknown)
    print(f"{args.motion}: {summary['magic']}, {motion.frame_count} frames "
          f"({motion.frame_count / FPS:.2f} s at {FPS} fps), {'loops' if motion.loop else 'plays once'}, "
          f"{len(rows)} curves" + (f" ({n_unknown} with unknown property codes)" if n_unknown else ""))
    if not rows:
        return EXIT_OK
    header = ("bone", "code", "family", "channel", "keys", "frames", "values")
    table = [header]
    for r in rows:
        if r["channel"] is None:
            table.append((str(r["bone"]), str(r["code"]), "unknown", "-", str(r["keys"]), "-", "-"))
            continue
        lo, hi = r["min"], r["max"]
        values = f"{lo:.4g} … {hi:.4g}" if lo is not None and hi is not None else "non-finite"
        table.append((str(r["bone"]), str(r["code"]), r["family"], r["channel"], str(r["keys"]),
                      f"{r['first_frame']}–{r['last_frame']}", values))
    widths = [max(len(row[i]) for row in table) for i in range(len(header))]
    right = {0, 1, 4}
    for row in table:
        print("  ".join(cell.rjust(w) if i in right else cell.ljust(w)
                        for i, (cell, w) in enumerate(zip(row, widths))).rstrip())
    return EXIT_OK


# --------------------------------------------------------------------------
# dump


def dump_document(motion: Motion, skeleton=None) -> dict:
    """The ``dump`` JSON: one value per frame 0 … frame_count − 1 for each known curve.

    Shape (stable, documented in the README)::

        {"frame_count", "loop", "fps",
         "channels": [{"bone", "channel", "family", "code", "values"}],
         "unknown": [{"bone", "code", "keys"}],
         "joints": [{"name", "index", "positions"}]}   # only with a skeleton
    """
    from .sample import sample_channels

    channels = sample_channels(motion)
    doc = {
        "frame_count": motion.frame_count, "loop": motion.loop, "fps": FPS,
        "channels": [
            {"bone": curve.bone, "channel": curve.channel_name, "family": curve.family,
             "code": curve.code, "values": _rounded(channels.values[:, c])}
            for c, curve in enumerate(channels.curves)],
        "unknown": [{"bone": c.bone, "code": c.code, "keys": c.keys} for c in motion.unknown],
    }
    if skeleton is not None:
        positions = joint_positions_for(motion, skeleton, channels)
        doc["joints"] = [
            {"name": name, "index": _index_or_none(skeleton, b),
             "positions": [_rounded(p) for p in positions[:, b]]}
            for b, name in enumerate(skeleton.names)]
    return doc


def _index_or_none(skeleton, b: int):
    from .skeleton import NO_INDEX

    index = int(skeleton.indices[b])
    return None if index == NO_INDEX else index


def joint_positions_for(motion: Motion, skeleton, channels=None, frames=None):
    """World joint positions (F, B, 3) of ``skeleton`` posed by ``motion``; reports missing bones once."""
    from .pose import joint_positions, local_matrices, pose_channels, world_matrices
    from .sample import sample_channels

    if channels is None:
        channels = sample_channels(motion, frames)
    pose, missing = pose_channels(skeleton, channels.keys, channels.values)
    if missing:
        warn(f"the skeleton has no bone with .mot index {', '.join(map(str, missing))}; "
             f"curves for {'it' if len(missing) == 1 else 'them'} are ignored")
    return joint_positions(world_matrices(local_matrices(pose), skeleton.parents))


def cmd_dump(args) -> int:
    motion = load_motion(args.motion, args)
    skeleton = load_skeleton_arg(args.skeleton) if args.skeleton else None
    doc = dump_document(motion, skeleton)
    if args.csv:
        write_csv(doc, sys.stdout)
    else:
        json.dump(doc, sys.stdout, separators=(",", ":") if args.compact else (", ", ": "),
                  indent=None if args.compact else 1)
        print()
    return EXIT_OK


def write_csv(doc: dict, out) -> None:
    """One row per frame, one column per channel (``bone<i>.<channel>``), then joint x/y/z columns."""
    columns = [(f"bone{ch['bone']}.{ch['channel']}", ch["values"]) for ch in doc["channels"]]
    for joint in doc.get("joints", []):
        for axis in range(3):
            columns.append((f"{joint['name']}.{'xyz'[axis]}", [p[axis] for p in joint["positions"]]))
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["frame"] + [name for name, _ in columns])
    for f in range(max(doc["frame_count"], 1)):
        writer.writerow([f] + ["" if col[f] is None else repr(col[f]) for _, col in columns])


def load_skeleton_arg(path: str):
    from .skeleton import load_skeleton

    return load_skeleton(path)


# --------------------------------------------------------------------------


SUBCOMMANDS = {}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Preview Okami .mot skeletal animations headlessly. "
                    f"'{PROG} anim.mot --skeleton bones.json -o out.gif' renders; "
                    "the sub-commands below inspect and check.",
        epilog="Exit status: 0 success, 1 a check found differences, 2 bad input or usage, 130 interrupted.")
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    def command(name, func, help_):
        p = sub.add_parser(name, help=help_, description=help_)
        p.set_defaults(func=func)
        SUBCOMMANDS[name] = p
        return p

    def motion_args(p):
        p.add_argument("motion", help="the .mot file")
        p.add_argument("--any-magic", action="store_true", help="read a file whose magic is not 'mtb3' anyway")
        p.add_argument("--strict", action="store_true",
                       help="treat tolerated problems (missing terminator, keys past the end, NaN) as errors")

    p = command("info", cmd_info, "print the header and a table of curves")
    motion_args(p)
    p.add_argument("--json", action="store_true", help="print the same as JSON")

    p = command("dump", cmd_dump, "print every channel's value at every frame as JSON (or CSV)")
    motion_args(p)
    p.add_argument("--skeleton", metavar="JSON", help="also give world joint positions per frame")
    p.add_argument("--csv", action="store_true", help="one row per frame, one column per channel")
    p.add_argument("--compact", action="store_true", help="JSON without spaces")
    return parser


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    if argv and not argv[0].startswith("-") and argv[0] not in SUBCOMMANDS:
        argv.insert(0, "render")
    try:
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help(sys.stderr)
            return EXIT_USAGE
        return args.func(args)
    except PreviewError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # The reader of stdout went away (e.g. `| head`): not an error of ours.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
