"""``export``: Motion + skeleton ──preview.gltf──▶ .glb."""

from __future__ import annotations

import sys

from ...errors import OutputError, UsageError
from ...mot import FPS
from ..common import (
    EXIT_OK,
    PROG,
    archive_model_default,
    bvh_skeleton_default,
    load_motion,
    load_skeleton_arg,
    warn,
)


def cmd_export(args) -> int:
    from pathlib import Path

    from ...errors import SkeletonError
    from ...write import check_output_path

    bvh_skeleton_default(args)
    hint = archive_model_default(args, as_skeleton=True)
    if not args.skeleton:
        raise UsageError("export needs --skeleton (the bone hierarchy: .json, .bvh, .glb or .gltf)" + hint)
    if not args.output:
        raise UsageError("export needs -o OUTPUT.glb")
    if Path(args.output).suffix.lower() not in (".glb", ".gltf"):
        raise OutputError(f"expected a .glb (or .gltf) file name, found the extension "
                          f"{Path(args.output).suffix or '(none)'!r}", file=args.output)
    check_output_path(args.output, "gltf", inputs=[args.motion, args.skeleton, args.index_map])
    motion = load_motion(args.motion, args)
    skeleton = load_skeleton_arg(args.skeleton, args.index_map, args)
    from ...gltf import motion_to_gltf, save_gltf

    try:
        gltf = motion_to_gltf(motion, skeleton, name=Path(args.motion).stem, warn=warn)
    except SkeletonError as exc:
        exc.file = exc.file or args.skeleton
        raise
    save_gltf(gltf, args.output)
    if not args.quiet:
        channels = len(gltf.animations[0].channels) if gltf.animations else 0
        print(f"{PROG}: wrote {args.output}: {len(skeleton)} bones, {channels} animated channels, "
              f"{max(motion.frame_count, 1)} frames ({max(motion.frame_count - 1, 0) / FPS:.2f} s)", file=sys.stderr)
    return EXIT_OK
