"""``encode``: a BVH ──preview.convert.encode──▶ .mot and its index map."""

from __future__ import annotations

import json
import math
import sys

from preview.cli.common import EXIT_OK, PROG, warn
from preview.errors import OutputError, UsageError
from preview.mot.layout import FPS


def cmd_encode(args) -> int:
    from preview.convert.bvh_motion import encode_bvh_file
    from preview.files.atomic import write_bytes_atomically
    from preview.output.registry import check_output_path

    if not args.input.lower().endswith(".bvh"):
        raise UsageError(f"encode reads a BVH motion (.bvh), found {args.input!r}")
    if not args.output.lower().endswith(".mot"):
        raise OutputError("expected a .mot file name", file=args.output)
    if not (math.isfinite(args.max_error) and args.max_error > 0):
        raise UsageError(f"--max-error {args.max_error:g}: expected a positive number")
    map_path = args.output + ".json"
    for target in (args.output, map_path):
        check_output_path(target, "mot", inputs=[args.input, args.index_map])
    encoded = encode_bvh_file(args.input, index_map=args.index_map, family=args.family, fps=args.fps,
                              max_error=args.max_error, warn=warn, positions=args.bvh_positions)
    index_map = json.dumps(dict(sorted(encoded.index_map.items(), key=lambda kv: kv[1])), indent=1,
                           ensure_ascii=False)
    write_bytes_atomically(map_path, (index_map + "\n").encode("utf-8"))
    write_bytes_atomically(args.output, encoded.data)                      # last: the .mot appears complete
    if not args.quiet:
        families = ", ".join(f"{n} {f}" for f, n in sorted(encoded.families.items(), key=lambda kv: -kv[1]))
        motion = encoded.motion
        seconds = max(motion.frame_count - 1, 0) / FPS
        print(f"{PROG}: wrote {args.output}: {motion.frame_count} frames ({seconds:.2f} s), "
              f"{len(motion.curves)} curves ({families or 'none'}), curves within {encoded.worst:.2g} of the "
              f"source, joints within {encoded.joint_error:.2g} of the figure's size; index map {map_path}",
              file=sys.stderr)
    return EXIT_OK
