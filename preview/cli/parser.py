"""The ``mot-preview`` argument parser: argv ──build_parser──▶ Namespace.

Only options and their help live here; a sub-command names its function by
``func`` (a key of :data:`preview.cli.main.COMMANDS`), so this module imports no
command. Every default is the library's own object, taken from its one home:
the picture's from :class:`preview.view.options.RenderOptions` (a light module: no GL
until a frame is drawn), the backends from preview.render, the comparison's from
preview.checks.compare, the output rate from preview.mot.layout.FPS, the encoder's from
preview.convert.encode.
"""

from __future__ import annotations

import argparse
import os

from preview import __version__
from preview.cli.common import PICTURE_OPTIONS, PROG
from preview.errors import UsageError
from preview.mot.layout import FPS, GAMES
from preview.output.registry import FORMATS
from preview.render.platform import BACKENDS
from preview.view.options import MODEL_AZIMUTH, RenderOptions


class Parser(argparse.ArgumentParser):
    """An argument parser that keeps the parsers of the commands :func:`build_parser` gives it:
    ``subcommands``, name → parser (``render``, ``check`` …; a command's own parser keeps none)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.subcommands: dict[str, argparse.ArgumentParser] = {}


def build_parser() -> Parser:
    """The command line's parser, made anew each call; its sub-commands are its ``subcommands``."""
    # allow_abbrev=False everywhere: an abbreviation (--azim) must not reach an option under another spelling.
    parser = Parser(
        prog=PROG, allow_abbrev=False,
        description="Preview Okami .mot skeletal animations headlessly. "
                    f"'{PROG} anim.mot --skeleton bones.json -o out.gif' renders; "
                    "the sub-commands below inspect, check, merge check reports, export to glTF, convert "
                    "skeletons and read the game's .dat archives.",
        epilog="Exit status: 0 success, 1 a check found differences, 2 bad input or usage, 130 interrupted.")
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    def command(name, func, help_):
        p = sub.add_parser(name, help=help_, description=help_, allow_abbrev=False)
        p.set_defaults(func=func)
        parser.subcommands[name] = p
        return p

    def skeleton_args(p, help_="the bone hierarchy: our JSON (docs/skeletons.md), .bvh, .glb, .gltf, .vrm, or a game "
                                  "model .md/.mdb/.scr (also ARCHIVE.dat:MEMBER)"):
        p.add_argument("--skeleton", metavar="FILE", help=help_)
        p.add_argument("--index-map", metavar="JSON",
                       help='which .mot index drives which bone: {"bone name": index, ...} '
                            "(replaces the skeleton's own mapping)")
        view_args(p)

    def view_args(p):
        p.add_argument("--entry", type=int, metavar="N",
                       help="with a game model (.md, .scr): the entry whose skeleton to take (default 0)")
        p.add_argument("--skin", type=int, metavar="N",
                       help="a glTF file's skin N (default: the one with the most joints)")
        p.add_argument("--root", metavar="NODE",
                       help="a glTF file without skins: the node (index or name) whose tree is the skeleton "
                            "(default: the scene root with the most nodes)")
        p.add_argument("--up", choices=["y", "z"], help="the rig's up axis (default: the skeleton's, else y); "
                                                        "z turns a Z-up rig upright")
        p.add_argument("--scale", type=float, metavar="F",
                       help="metres per model unit (default: from the skeleton's units, else 1)")

    def model_args(p):
        p.add_argument("--model", metavar="FILE",
                       help="draw this game model's own mesh (.md, .mdb, .scr, or ARCHIVE.dat:MEMBER), skinned, "
                            "instead of the stick figure; its skeleton is the one used unless --skeleton is given; "
                            "all entries of an MD are drawn, --entry N draws entry N alone")
        p.add_argument("--bones", action="store_true", help="with --model: draw the stick figure over the mesh")

    def texture_arg(p):
        p.add_argument("--texture", action="append", default=[], metavar="INDEX=IMAGE",
                       help="with --model: texture the meshes whose header names texture INDEX with IMAGE (any "
                            "image Pillow reads: PNG, TGA, DDS, …), multiplied by their vertex colours; "
                            "repeat for other indices (default: vertex colours alone)")

    def output_args(p, batch=True):
        skeleton_args(p)
        model_args(p)
        texture_arg(p)
        p.add_argument("-o", "--output", metavar="PATH",
                       help="out.gif, out.apng, out.webp, out.mp4, out.png (one frame), out_%%04d.png, or a "
                            "directory for numbered PNGs; with several motions, the directory for one file each")
        p.add_argument("--format", choices=list(FORMATS),
                       help="override the format the output's extension implies (apng: an animated .png); "
                            "with several motions, what each file is (default gif)")
        p.add_argument("--sheet", type=int, metavar="N",
                       help="write one PNG of N evenly spaced frames in a grid, captioned with frame numbers")
        p.add_argument("--labels", action="store_true", help="write each bone's name next to its joint")
        if batch:
            jobs_arg(p)
        camera_args(p)
        p.add_argument("--loop", dest="loop", action="store_true", default=None,
                       help="GIF, WebP and APNG loop forever (default: the motion's loop flag)")
        p.add_argument("--no-loop", dest="loop", action="store_false", help="GIF, WebP and APNG play once")
        p.add_argument("-q", "--quiet", action="store_true", help="no progress bar, no summary line")

    def jobs_arg(p):
        p.add_argument("--jobs", type=int, default=1, metavar="N",
                       help="with several motions, work on N of them at once, each in its own process (default 1)")
        from preview.batch.shard import shard_argument

        p.add_argument("--shard", metavar="K/N", type=shard_argument,
                       help="work only on shard K of N of the motions (round-robin over their sorted file stems), "
                            "laid out as a batch whatever the count")

    def camera_args(p, frames=True):
        g = p.add_argument_group("picture and camera")
        g.add_argument("--size", default=RenderOptions.size, metavar="WxH",
                       help="picture size in pixels (default {}x{})".format(*RenderOptions.size))
        g.add_argument("--azimuth", type=float, default=None, metavar="DEG",
                       help="turn the camera about the vertical axis; 0 looks from +Z, 90 from +X "
                            f"(default {RenderOptions.azimuth:g}, the front; with --model {MODEL_AZIMUTH:g}, "
                            "a three-quarter view)")
        g.add_argument("--elevation", type=float, default=RenderOptions.elevation, metavar="DEG",
                       help=f"look down from above by this angle (default {RenderOptions.elevation:g})")
        g.add_argument("--distance", type=float, default=RenderOptions.distance, metavar="D",
                       help="camera distance in model units: metres once the skeleton's units or --scale convert "
                            "them (default: fitted to the motion)")
        g.add_argument("--zoom", type=float, default=RenderOptions.zoom,
                       help=f"magnify the fitted view (default {RenderOptions.zoom:g})")
        g.add_argument("--follow", dest="follow", action="store_true", default=RenderOptions.follow,
                       help="the camera tracks the root bone (default: when the root travels farther than "
                            "the figure's own extent)")
        g.add_argument("--no-follow", dest="follow", action="store_false", default=RenderOptions.follow,
                       help="a fixed camera that sees the whole motion, however far it travels")
        # RenderOptions.ground and .antialias are on by default: the flags turn them off.
        g.add_argument("--no-ground", action="store_true", help="no ground grid")
        g.add_argument("--no-antialias", action="store_true",
                       help="leave edges as drawn, without smoothing (the picture before antialiasing existed)")
        g.add_argument("--backend", choices=list(BACKENDS), default=RenderOptions.backend,
                       help=f"offscreen GL: osmesa (CPU) or egl (default {RenderOptions.backend})")
        if not frames:
            return
        t = p.add_argument_group("frames")
        t.add_argument("--start", type=float, default=0.0, metavar="FRAME", help="first motion frame (default 0)")
        t.add_argument("--end", type=float, metavar="FRAME", help="last motion frame, inclusive (default: the last)")
        t.add_argument("--fps", type=float, default=FPS,
                       help=f"output frames per second; other than {FPS} resamples the curves (default {FPS})")
        t.add_argument("--speed", type=float, default=1.0, help="playback speed factor (default 1)")

    def motion_args(p, several=False):
        if several:
            p.add_argument("motions", nargs="+", metavar="motion",
                           help="the .mot file, or several (then -o / --golden is a directory holding one per motion); "
                                "ARCHIVE.dat:MEMBER reads one from an archive, ARCHIVE.dat every motion it holds")
        else:
            p.add_argument("motion", help="the .mot file (or ARCHIVE.dat:MEMBER)")
        p.add_argument("--any-magic", action="store_true", help="read a file whose magic is not 'mtb3' anyway")
        p.add_argument("--strict", action="store_true",
                       help="treat tolerated problems (missing terminator, keys past the end, NaN) as errors")
        p.add_argument("--game", choices=list(GAMES),
                       help="the game whose .mot layout to read (default: told from the bytes; "
                            "Okami's 8-byte or God Hand's 12-byte records)")
        bvh_positions_arg(p)

    def bvh_positions_arg(p):
        from preview.convert.bvh_motion import POSITION_MODES

        p.add_argument("--bvh-positions", choices=POSITION_MODES,
                       help="a .bvh motion's position channels: added to the joint's OFFSET (as three.js reads "
                            "them) or replacing it (as Blender does); default: replace where they restate the "
                            "OFFSET, else add, with a warning saying which")

    p = command("render", "cmd_render", "render a motion to a GIF, APNG, WebP, MP4, PNG frames or a contact sheet "
                                      "(the default command)")
    motion_args(p, several=True)
    output_args(p)

    from preview.watch.loop import SETTLE_S
    from preview.watch.serve import DEFAULT_PORT
    p = command("watch", "cmd_watch", "render a motion, then again whenever the motion, the skeleton or the model "
                                    "changes (a process that stays: no start-up after the first)")
    motion_args(p)
    output_args(p, batch=False)
    p.add_argument("--settle", type=float, default=SETTLE_S, metavar="SECONDS",
                   help=f"read a changed file once it has been still this long (default {SETTLE_S:g})")
    p.add_argument("--serve", type=int, nargs="?", const=DEFAULT_PORT, metavar="PORT",
                   help=f"also show the latest output on a page at http://127.0.0.1:PORT/ that reloads itself "
                        f"(default port {DEFAULT_PORT}; 0: any free one)")

    p = command("check", "cmd_check", "render and compare against a golden frame set (exit 1 on mismatch)")
    motion_args(p, several=True)
    skeleton_args(p)
    model_args(p)
    p.add_argument("--golden", required=True, metavar="DIR",
                   help="the golden set: golden.json and PNG frames; with several motions, DIR/<motion stem>/ each")
    jobs_arg(p)
    p.add_argument("--update", action="store_true",
                   help="write or rewrite the golden set with the picture options given here")
    p.add_argument("--report", default="check-report", metavar="DIR",
                   help="where failing frames' expected/actual/diff PNGs and a summary go (default check-report; "
                        "with several motions, DIR/<motion stem>/ each)")
    p.add_argument("--frames", metavar="LIST", help="with --update: the motion frames to keep, e.g. 0,15,30")
    p.add_argument("--golden-per-renderer", action="store_true",
                   help="keep one golden set per GL renderer: DIR/<renderer>/ (e.g. DIR/llvmpipe/)")
    p.add_argument("--junit", metavar="FILE", help="also write the verdict as JUnit XML: one testcase per motion")
    p.add_argument("--refit", action="store_true",
                   help="draw under the view fitted to the motion now, not the one the golden set recorded "
                        "(the camera, light, joint sizes and floor)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar, no notices")
    p.add_argument("--accept-failing", action="store_true",
                   help="after reviewing the last report: copy its failing frames' actual pictures into the "
                        "golden sets, without rendering anything")
    from preview.checks.compare import DEFAULT_MAX_SHARE, DEFAULT_MIN_SSIM, DEFAULT_TOLERANCE
    p.add_argument("--tolerance", type=int, default=DEFAULT_TOLERANCE, metavar="LEVELS",
                   help=f"per-channel difference (0-255) that still counts as equal (default {DEFAULT_TOLERANCE})")
    p.add_argument("--max-share", type=float, default=DEFAULT_MAX_SHARE, metavar="FRACTION",
                   help=f"share of pixels allowed beyond the tolerance (default {DEFAULT_MAX_SHARE})")
    p.add_argument("--min-ssim", type=float, default=DEFAULT_MIN_SSIM, metavar="SSIM",
                   help=f"lowest structural similarity that passes (default {DEFAULT_MIN_SSIM})")
    camera_args(p)

    p = command("report", "cmd_report", "work with check reports ('report merge DIR... -o DIR')")
    report_sub = p.add_subparsers(dest="report_command", metavar="ACTION")
    p = report_sub.add_parser("merge", help="merge the --report directories of several checks (e.g. shards)",
                              description="merge the --report directories of several checks (e.g. one per "
                                          "--shard) into one, with one index.html and report.json",
                              allow_abbrev=False)
    p.set_defaults(func="cmd_report_merge")
    p.add_argument("inputs", nargs="+", metavar="DIR", help="report directories, each with report.json")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="the merged report directory")
    p.add_argument("--junit", metavar="FILE", help="also write the merged verdict as JUnit XML")
    p.add_argument("-q", "--quiet", action="store_true", help="no summary line")

    p = command("info", "cmd_info", "print the header and a table of curves")
    motion_args(p)
    p.add_argument("--json", action="store_true", help="print the same as JSON")

    p = command("dump", "cmd_dump", "print every channel's value at every frame as JSON (or CSV)")
    motion_args(p)
    skeleton_args(p, "also give world joint positions per frame (.json, .bvh, .glb, .gltf or a game model)")
    p.add_argument("--csv", action="store_true", help="one row per frame, one column per channel")
    p.add_argument("--compact", action="store_true", help="JSON without spaces")

    p = command("export", "cmd_export", "write the skeleton, a stick-figure mesh (or a game model's meshes) and "
                                      "the motion as glTF 2.0 (.glb)")
    motion_args(p)
    skeleton_args(p)
    p.add_argument("--model", metavar="FILE",
                   help="write this game model (.md, .mdb, .scr, or ARCHIVE.dat:MEMBER) with its skeleton, its "
                        "meshes skinned, instead of a stick figure")
    texture_arg(p)
    p.add_argument("-o", "--output", metavar="PATH", help="out.glb (binary glTF; .gltf writes JSON)")
    p.add_argument("-q", "--quiet", action="store_true", help="no summary line")

    from preview.convert.encode import DEFAULT_MAX_ERROR, FAMILIES
    p = command("encode", "cmd_encode", "turn a BVH's motion into a .mot (and the index map beside it)")
    p.add_argument("input", help="the .bvh file (hierarchy and MOTION section)")
    p.add_argument("-o", "--output", required=True, metavar="OUT.mot",
                   help="the .mot to write; OUT.mot.json gets the index map (bone name: .mot index)")
    p.add_argument("--family", choices=FAMILIES, default="auto",
                   help="curve family: auto (default) takes, per curve, the smallest one within --max-error")
    p.add_argument("--fps", type=float, default=FPS,
                   help=f"resample to this rate (default {FPS}, the rate a .mot plays at)")
    p.add_argument("--max-error", type=float, default=DEFAULT_MAX_ERROR, metavar="E",
                   help=f"largest difference between a decoded curve and the source, in the channel's unit "
                        f"(radians; model units for positions; default {DEFAULT_MAX_ERROR:g})")
    p.add_argument("--index-map", metavar="JSON",
                   help='{"joint name": index, ...}: which joints get a .mot index, and so curves')
    bvh_positions_arg(p)
    p.add_argument("-q", "--quiet", action="store_true", help="no summary line")

    p = command("skeleton", "cmd_skeleton", "work with skeleton files ('skeleton convert in.bvh -o bones.json')")
    skeleton_sub = p.add_subparsers(dest="skeleton_command", metavar="ACTION")
    p = skeleton_sub.add_parser("convert", help="write a BVH, glTF or game model's bone hierarchy as a skeleton "
                                                "JSON file",
                                description="write a BVH, glTF or game model's (.md, .mdb, .scr) bone hierarchy "
                                            "(or a skeleton JSON file) as a skeleton JSON file, checked by reading "
                                            "it back",
                                allow_abbrev=False)
    p.set_defaults(func="cmd_skeleton_convert")
    p.add_argument("input", help="in.bvh, in.glb, in.gltf, a game model (.md, .mdb, .scr, or ARCHIVE.dat:MEMBER) "
                                 "or a skeleton .json")
    p.add_argument("-o", "--output", required=True, metavar="JSON", help="the skeleton file to write")
    p.add_argument("--index-map", metavar="JSON", help='{"bone name": index, ...}: the .mot index of each bone')
    view_args(p)
    p.add_argument("--name", help="the skeleton's name (default: the input's file name)")
    p.add_argument("-q", "--quiet", action="store_true", help="no summary line")
    p = skeleton_sub.add_parser("show", help="draw a rig's rest pose (no motion needed) as a PNG",
                                description="draw a rig's rest pose as one PNG, as a render would show it",
                                allow_abbrev=False)
    p.set_defaults(func="cmd_skeleton_show")
    p.add_argument("input", help="a skeleton .json, .bvh, .glb, .gltf, .vrm or a game model")
    p.add_argument("-o", "--output", required=True, metavar="PNG", help="the picture to write")
    p.add_argument("--index-map", metavar="JSON", help='{"bone name": index, ...}')
    view_args(p)
    camera_args(p, frames=False)
    p.add_argument("-q", "--quiet", action="store_true", help="no summary line")

    p = command("list", "cmd_list", "list what a .dat archive holds (index, type, name, size; motions' frames "
                                  "and curves)")
    p.add_argument("archive", help="the .dat archive")
    p.add_argument("--json", action="store_true", help="print the same as JSON")

    p = command("unpack", "cmd_unpack", "write every member of a .dat archive to a directory, named as listed")
    p.add_argument("archive", help="the .dat archive")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="the directory (created if missing)")
    p.add_argument("-q", "--quiet", action="store_true", help="no summary line")
    return parser


def refuse_picture_options(args) -> None:
    """With ``check`` (no --update) the picture settings come from the golden set: refuse any given here.

    An option counts as given when its exact flag is on the command line (even
    with the default value) or its parsed value differs from the default, so
    no spelling argparse accepts can slip through.
    """
    check = build_parser().subcommands["check"]
    argv = getattr(args, "argv", [])
    dest = {flag: action.dest for action in check._actions for flag in action.option_strings}
    on_line = [flag for flag in PICTURE_OPTIONS if any(a == flag or a.startswith(flag + "=") for a in argv)]
    given = on_line + [flag for flag in PICTURE_OPTIONS
                       if flag in dest and dest[flag] not in {dest.get(f) for f in on_line}
                       and getattr(args, dest[flag], None) != check.get_default(dest[flag])
                       and flag == next(f for f in PICTURE_OPTIONS if dest.get(f) == dest[flag])]
    if given:
        raise UsageError(f"{', '.join(given)}: the picture settings of a check come from "
                         f"{os.path.join(args.golden, 'golden.json')}; give them with --update to change them")
