"""What a model file holds, decoded: its skeleton and its meshes (as mot/motion.py is for a motion).

    .mdb / .md / .scr bytes ──read.read_model──▶ Model (Skeleton + ModelMesh …)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from preview.skeletons.skeleton import Skeleton


@dataclass(frozen=True, eq=False)
class ModelMesh:
    """One mesh of a model, ready to skin.

    ``positions``: (V, 3) float64, model units, in the skeleton's model space
    (game axes, Y up), in the bind pose, which is the skeleton's rest pose.
    ``triangles``: (T, 3) int64 indices into ``positions``, strips unrolled,
    counter-clockwise seen from the front.
    ``colors``: (V, 4) float32 RGBA in 0..1, None when the file has none.
    ``joints``: (V, 3) int64 positions in ``Model.skeleton``'s arrays (its
    ``names`` order, not raw MDB indices), −1 for an unused slot.
    ``weights``: (V, 3) float32 as stored, 0 where ``joints`` is −1; skinning
    divides them by their sum and leaves a vertex whose weights are all zero
    at rest (:func:`preview.posing.skin.normalized_weights`).
    ``texture``: the mesh header's texture index (informational; not drawn).
    ``uvs``: (V, 2) float32 texture coordinates (u, v), the image's top-left
    corner (0, 0) and v running down it, as glTF has them; None when the
    file has none. ``normals``: (V, 3) float32 unit normals in model space,
    from an MD's normal table; None when it has none (and for an SCR, whose
    normal layout is not known).
    """

    positions: np.ndarray
    triangles: np.ndarray
    colors: np.ndarray | None
    joints: np.ndarray | None
    weights: np.ndarray | None
    texture: int
    uvs: np.ndarray | None = None
    normals: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class Model:
    """A model file read whole: its skeleton (root ``"root"``, MDB bone *i* → ``"i"``) and meshes.

    ``warnings``: what the reader tolerated, each naming its byte offset.
    """

    skeleton: Skeleton
    meshes: tuple[ModelMesh, ...]
    name: str
    warnings: tuple[str, ...] = field(default=())
