"""``export``: Motion + skeleton (or a game model) ──preview.convert.gltf──▶ .glb."""

from __future__ import annotations

import sys

from preview.cli.common import (
    EXIT_OK,
    PROG,
    archive_model_default,
    bvh_skeleton_default,
    load_motion,
    load_skeleton_arg,
    warn,
)
from preview.errors import OutputError, UsageError
from preview.mot.layout import FPS


def cmd_export(args) -> int:
    from pathlib import Path

    from preview.errors import SkeletonError
    from preview.model.texture import load_textures
    from preview.output.registry import check_output_path

    model_file = getattr(args, "model", None)
    if args.texture and not model_file:
        raise UsageError("--texture textures a game model's meshes: it needs --model")
    if model_file and args.skeleton:
        raise UsageError("export --model writes the model with its own skeleton; leave out --skeleton")
    bvh_skeleton_default(args)
    hint = archive_model_default(args, as_skeleton=True)
    if not args.skeleton and not model_file:
        raise UsageError("export needs --skeleton (the bone hierarchy: .json, .bvh, .glb or .gltf) or --model "
                         "(a game model)" + hint)
    if not args.output:
        raise UsageError("export needs -o OUTPUT.glb")
    if Path(args.output).suffix.lower() not in (".glb", ".gltf"):
        raise OutputError(f"expected a .glb (or .gltf) file name, found the extension "
                          f"{Path(args.output).suffix or '(none)'!r}", file=args.output)
    check_output_path(args.output, "gltf", inputs=[args.motion, args.skeleton or model_file, args.index_map,
                                                   *(spec.partition("=")[2] for spec in args.texture)])
    motion = load_motion(args.motion, args)
    from preview.convert.gltf import model_motion_to_gltf, motion_to_gltf
    from preview.convert.gltf_document import save_gltf

    mesh = ""
    try:
        if model_file:
            model, skeleton = _model(args)
            textures = load_textures(args.texture, model.meshes, warn=warn)
            gltf = model_motion_to_gltf(motion, model, skeleton, name=Path(args.motion).stem, warn=warn,
                                        source=model_file, textures=textures)
            vertices = sum(gltf.accessors[p.attributes.POSITION].count for p in gltf.meshes[0].primitives)
            mesh = f", {vertices} vertices in {len(gltf.meshes[0].primitives)} meshes"
        else:
            skeleton = load_skeleton_arg(args.skeleton, args.index_map, args)
            gltf = motion_to_gltf(motion, skeleton, name=Path(args.motion).stem, warn=warn)
    except SkeletonError as exc:
        exc.file = exc.file or args.skeleton or model_file
        raise
    save_gltf(gltf, args.output)
    if not args.quiet:
        channels = len(gltf.animations[0].channels) if gltf.animations else 0
        print(f"{PROG}: wrote {args.output}: {len(skeleton)} bones{mesh}, {channels} animated channels, "
              f"{max(motion.frame_count, 1)} frames ({max(motion.frame_count - 1, 0) / FPS:.2f} s)", file=sys.stderr)
    return EXIT_OK


def _model(args):
    """The ``--model`` read whole (``--entry`` picks an entry), and its skeleton with ``--index-map``, ``--up``
    and ``--scale``."""
    from preview.model.read import load_model

    model = load_model(args.model, entry=getattr(args, "entry", None))
    for line in model.warnings:
        warn(f"{args.model}: {line}")
    return model, load_skeleton_arg(args.model, args.index_map, args)
