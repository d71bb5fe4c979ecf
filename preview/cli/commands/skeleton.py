"""``skeleton convert`` (any rig ──▶ our JSON) and ``skeleton show`` (rig ──▶ one PNG)."""

from __future__ import annotations

import json
import sys

import numpy as np

from preview.cli.common import EXIT_OK, PROG, load_skeleton_arg, render_options, warn
from preview.convert.dump import skeleton_text
from preview.errors import OutputError, UsageError
from preview.mot.layout import FPS
from preview.mot.motion import Motion


def cmd_skeleton(args) -> int:
    raise UsageError("skeleton needs an action: 'skeleton convert IN -o OUT.json' or 'skeleton show IN -o OUT.png'")


def cmd_skeleton_show(args) -> int:
    from preview.output.registry import check_output_path, open_writer, output_kind, write_frames
    from preview.render.motion import render_motion

    if output_kind(args.output) != "png":
        raise OutputError("skeleton show draws one picture; expected a file name ending in .png", file=args.output)
    check_output_path(args.output, "png", inputs=[args.input, args.index_map])
    options = render_options(args)
    skeleton = load_skeleton_arg(args.input, args.index_map, args)
    rest = Motion(frame_count=1, loop=False)                 # no curves: every bone keeps its rest pose
    count = write_frames(render_motion(rest, skeleton, [0.0], options, warn=warn, source=args.input),
                         open_writer(args.output, "png", fps=FPS, loop=False))
    if not args.quiet:
        print(f"{PROG}: wrote {args.output}: the rest pose of {len(skeleton)} bones, {count} frame, "
              f"{options.size[0]}×{options.size[1]}", file=sys.stderr)
    return EXIT_OK


def cmd_skeleton_convert(args) -> int:
    from preview.files.atomic import write_bytes_atomically
    from preview.output.registry import check_output_path
    from preview.skeletons.schema import parse_skeleton

    check_output_path(args.output, "json", inputs=[args.input, args.index_map])
    skeleton = load_skeleton_arg(args.input, args.index_map, args)
    if args.name:
        from dataclasses import replace

        skeleton = replace(skeleton, name=args.name)
    text = skeleton_text(skeleton.to_json())
    again = parse_skeleton(json.loads(text), file=args.output)
    same = (again.names == skeleton.names and np.array_equal(again.parents, skeleton.parents)
            and np.array_equal(again.indices, skeleton.indices) and np.array_equal(again.rest, skeleton.rest)
            and np.array_equal(again.world_placement, skeleton.world_placement))
    if not same:  # to_json and parse_skeleton disagree: a bug here, not a user error
        raise AssertionError(f"{args.input}: the converted skeleton does not read back the same")
    write_bytes_atomically(args.output, text.encode("utf-8"))
    if not args.quiet:
        indexed = int((skeleton.indices != -128).sum())
        print(f"{PROG}: wrote {args.output}: {len(skeleton)} bones, {indexed} with a .mot index", file=sys.stderr)
    return EXIT_OK
