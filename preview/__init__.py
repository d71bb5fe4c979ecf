"""mot-preview: decode, pose and render Okami ``.mot`` skeletal animations headlessly.

The pipeline, one module per arrow::

    bytes ──mot.read_mot──▶ Motion ──sample.sample_channels──▶ Channels (F × C)
          ──pose.pose_channels──▶ (F, B, 9) ──pose.world_matrices──▶ (F, B, 4, 4)
          ──figure / render──▶ pixels (F, H, W, 3) ──write──▶ .gif / .apng / .webp / .mp4 / .png
    Motion + Skeleton ──gltf.motion_to_gltf──▶ glTF 2.0 ──gltf.save_gltf──▶ .glb
    .json / .bvh / .glb / .vrm ──skeleton.load_skeleton──▶ Skeleton
    .bvh (MOTION) ──encode.encode_bvh_file──▶ Motion ──mot.write_mot──▶ .mot

Nothing here imports OpenGL, pyrender or trimesh until rendering is asked for, nor numpy
until a name below is used.
"""

import signal
import sys

if hasattr(signal, "pthread_sigmask") and (
        "-m" in sys.orig_argv[1:] and sys.orig_argv[sys.orig_argv.index("-m") + 1:][:1] == [__name__]
        or sys.argv[0].endswith("mot-preview")):
    # The command itself (python -m preview, the mot-preview script), not a library import: from
    # here on a signal during start-up is exit 130 (preview.interrupt). The signals are blocked
    # (the kernel keeps them pending) while the handler's module loads, then delivered to it; the
    # window before this line is the interpreter's own start-up.
    _held = {signal.SIGINT, signal.SIGTERM, *((signal.SIGHUP,) if hasattr(signal, "SIGHUP") else ())}
    signal.pthread_sigmask(signal.SIG_BLOCK, _held)
    try:
        from preview.interrupt import arm as _arm

        _arm()
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, _held)

from preview.errors import MotFormatError, OutputError, PreviewError, RenderError, SkeletonError, UsageError

__version__ = "0.1.0"

# numpy is imported on first use, not with the package: ``mot-preview`` arms its signal
# handler before anything heavy loads (preview.interrupt).
_LAZY = {"Curve": "mot.motion", "Motion": "mot.motion", "read_mot": "mot.read", "write_mot": "mot.write",
         "Skeleton": "skeletons.skeleton", "load_skeleton": "skeletons.loader", "parse_skeleton": "skeletons.schema"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = [
    "Curve", "Motion", "MotFormatError", "OutputError", "PreviewError", "RenderError", "Skeleton",
    "SkeletonError", "UsageError", "load_skeleton", "parse_skeleton", "read_mot", "write_mot", "__version__",
]
