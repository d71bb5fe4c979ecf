"""One loader for every skeleton format: the file name picks the reader.

    path ──READERS[suffix]──▶ skeleton file dict ──schema.parse_skeleton──▶ Skeleton ──with_view──▶ Skeleton

Each format module turns its file into a skeleton file dict (our JSON format's
plain values) and knows nothing of this table; adding a format is one module
and one row here.
"""

from __future__ import annotations

import os

from preview.errors import SkeletonError
from preview.skeletons.limits import read_limited
from preview.skeletons.schema import _decode_json, load_index_map, parse_skeleton, with_index_map
from preview.skeletons.skeleton import Skeleton, misread_hints, with_view


def _read_json(name: str, **_) -> dict:
    return _decode_json(read_limited(name), name)


def _read_model(name: str, *, entry=None, warn=None, **_) -> dict:
    from preview.model.read import load_model_skeleton

    return load_model_skeleton(name, entry=entry, warn=warn)


def _read_bvh(name: str, *, warn=None, **_) -> dict:
    from preview.skeletons.bvh import read_bvh

    return read_bvh(name, warn=warn)


def _read_gltf(name: str, *, skin=None, root=None, warn=None, **_) -> dict:
    from preview.skeletons.gltf import read_gltf_skeleton

    return read_gltf_skeleton(name, skin=skin, root=root, warn=warn)


#: File name endings read by another tool's importer rather than as skeleton JSON.
FOREIGN_SUFFIXES = {".bvh": "BVH", ".glb": "glTF", ".gltf": "glTF", ".vrm": "glTF"}

#: Game model files whose bone table is the skeleton (preview.model); also as ``ARCHIVE.dat:MEMBER``.
MODEL_SUFFIXES = (".md", ".mdb", ".scr")

#: Reader of each file kind (the readers are imported when first used).
READERS = {"JSON": _read_json, "BVH": _read_bvh, "glTF": _read_gltf, "model": _read_model}


def is_game_model_name(name: str) -> bool:
    """A game model's file name: ``.md``, ``.mdb``, ``.scr``, an archive member ``ARCHIVE.dat:MEMBER``,
    or a whole ``.dat`` archive (its one model)."""
    name = name.lower()
    return name.endswith(MODEL_SUFFIXES) or ".dat:" in name or name.endswith(".dat")


def skeleton_kind(name: str) -> str:
    """Which reader a file name asks for: a key of :data:`READERS`."""
    if is_game_model_name(name):
        return "model"
    return FOREIGN_SUFFIXES.get(os.path.splitext(name)[1].lower(), "JSON")

def load_skeleton(path, *, index_map=None, entry=None, skin: int | None = None, up: str | None = None,
                  scale: float | None = None, warn=None, root: str | None = None) -> Skeleton:
    """Read and check a skeleton: our JSON format, or a BVH or glTF file's bone hierarchy.

    The kind follows the extension: ``.bvh`` (:func:`preview.skeletons.bvh.read_bvh`),
    ``.glb``/``.gltf``/``.vrm`` (:func:`preview.skeletons.gltf.read_gltf_skeleton`), a game
    model ``.md``/``.mdb``/``.scr`` or an archive member ``ARCHIVE.dat:MEMBER``
    (:func:`preview.model.read.load_model_skeleton`; ``entry`` picks a container's
    entry), anything else UTF-8 JSON in the format of ``skeleton.schema.json``.
    Files are limited to :data:`preview.skeletons.limits.MAX_SKELETON_BYTES`. ``warn`` hears what a reader tolerated.

    ``index_map``: which ``.mot`` index drives which bone, replacing the
    file's own mapping: a dict ``{"bone name": index or None}`` or the path of
    a JSON file holding one (:func:`load_index_map`). Bones it does not name
    get no index.

    ``skin``: which skin of a glTF file (default the one with the most joints); ``root``: the node
    (index or name) whose tree is the skeleton of a glTF file without skins (default the scene
    root with the most nodes). ``up`` (``"y"``
    or ``"z"``) and ``scale`` (metres per model unit) replace the file's up
    axis and unit factor (see :class:`Skeleton`). ``warn``: called with one
    line for each choice the importers make for the user (default: stderr).

    Raises :class:`SkeletonError` naming the file for everything that goes
    wrong, including a file that cannot be read (``cannot read: No such file
    or directory``).
    """
    name = os.fspath(path)
    if warn is None:
        from preview.log import warn
    if skin is not None and FOREIGN_SUFFIXES.get(os.path.splitext(name)[1].lower()) != "glTF":
        raise SkeletonError(f"--skin {skin}: only a glTF file has skins", file=name)
    if root is not None and FOREIGN_SUFFIXES.get(os.path.splitext(name)[1].lower()) != "glTF":
        raise SkeletonError(f"--root {root}: only a glTF file's node tree has a root to choose", file=name)
    obj = READERS[skeleton_kind(name)](name, entry=entry, skin=skin, root=root, warn=warn)
    if index_map is not None:
        mapping, map_file = (load_index_map(index_map), os.fspath(index_map)) if isinstance(
            index_map, (str, os.PathLike)) else (index_map, None)
        obj = with_index_map(obj, mapping, file=map_file, skeleton_file=name)
    skeleton = parse_skeleton(obj, file=name)
    skeleton = with_view(skeleton, up=up, scale=scale, warn=lambda message: warn(f"{name}: {message}"))
    kind = skeleton_kind(name)
    if kind in ("BVH", "glTF"):      # another tool's rig: its units and axes are where imports go wrong
        import numpy as np

        from preview.posing.pose import Pose

        with np.errstate(all="ignore"):          # numbers too large to draw are refused later, in words
            rest = Pose.rest(skeleton).joints()[0]
        if np.isfinite(rest).all():
            for line in misread_hints(rest, flat=kind == "BVH" and up is None):
                warn(f"{name}: {line}")
    return skeleton
