"""Skeleton files: the bone hierarchy a ``.mot`` animates (the names callers import).

    skeleton file ──load_skeleton / parse_skeleton──▶ Skeleton

A ``.mot`` names bones by index only (``mot-format.md``, "Bone indices"), so the
skeleton file supplies everything else: names, parents, the rest pose, and
which ``.mot`` index drives which bone. The format is described by
``skeleton.schema.json``; a minimal file::

    {"name": "wolf",
     "bones": [
       {"name": "root",  "index": -1, "parent": null,   "translation": [0, 0, 0]},
       {"name": "spine", "index": 0,  "parent": "root", "translation": [0, 0.6, 0],
        "rotation": [0, 0, 0], "scale": [1, 1, 1]}]}

The code lives in :mod:`preview.skeletons`: the :class:`Skeleton` value object
(``skeletons.skeleton``), the limits every reader shares (``skeletons.limits``:
:data:`MAX_FILE_BYTES`, :data:`MAX_BONES`), one module per format (``schema``
for this JSON, ``bvh``, ``gltf``; the game's models in :mod:`preview.model`)
and the loader that picks one by file name (``skeletons.loader``).
"""

from .skeletons.limits import MAX_BONES, MAX_FILE_BYTES, NO_INDEX, _parents_first, parents_first, read_limited  # noqa: F401
from .skeletons.loader import (  # noqa: F401
    FOREIGN_SUFFIXES,
    MODEL_SUFFIXES,
    READERS,
    is_game_model_name,
    load_skeleton,
    skeleton_kind,
)
from .skeletons.schema import (  # noqa: F401
    _decode_json,
    closest_name,
    load_index_map,
    parse_skeleton,
    with_index_map,
)
from .skeletons.skeleton import (  # noqa: F401
    NAMELESS,
    REST_FIELDS,
    SIDE_COLORS,
    UNITS_IN_METRES,
    UP_AXES,
    Skeleton,
    guess_side,
    mirror_sides,
    with_view,
)
