"""Skinning: a model's meshes carried by the posed skeleton.

    meshes + bind skeleton ──Skin.from_meshes──▶ Skin (V vertices, 3 influences each)
    world matrices (F, B, 4, 4) ──skin_matrices──▶ (F, J, 4, 4)
          ──skin_vertices──▶ positions (F, V, 3) ──vertex_normals──▶ normals (F, V, 3)

Linear-blend skinning: a vertex ``v`` given in the bind pose, with joints
``j_k`` and weights ``w_k`` (k = 1..3), is drawn at ``Σ_k w_k · M_{j_k} · v``
where ``M_j(t) = W_j(t) · W_j(bind)⁻¹`` takes the bind pose to frame t. The
bind pose is the skeleton's rest pose (the model file says so: its bone table
*is* the rest pose). Skinning is the model tools' (:func:`normalized_weights`):
a vertex's weights are divided by their sum, so weights that do not add up to
1 still place it among its bones, and a vertex with no weight at all stays
where it is in the bind pose, as Blender's armature deform does with the
weights the Okami HD add-on imports (``docs/model-format.md``).

Pure numpy: no files, no GL. Everything is vectorised over vertices and
frames; only forward kinematics (in :mod:`preview.posing.pose`) walks the bones.
Units are the skeleton's (model units), Y up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from preview.posing.pose import Pose

#: Joint 0, the first root (parents come first): what a joint no other skeleton's bone drives follows.
ROOT = 0
#: Vertices skinned at once when a whole motion is skinned for its bounds: about 40 MB of scratch.
CHUNK_VERTICES = 1 << 17


def normalized_weights(joints: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Weights as the model tools apply them: ``(joints (V, K) int64, weights (V, K) float64, rest (V,) bool)``.

    A slot counts when its joint is ≥ 0 and its weight finite and above 0;
    the others get weight 0 (and joint :data:`ROOT`, so that any matrix table
    can be indexed by it). A vertex's counted weights are divided by their
    sum (Blender's armature deform divides the blend by the total weight,
    ``armature_deform.c``); ``rest`` marks the vertices with none, which that
    deform leaves where they are. ``export --model`` writes these same weights
    (:func:`preview.convert.gltf.model_primitives`).
    """
    joints = np.asarray(joints, dtype=np.int64)
    weights = np.asarray(weights, dtype=np.float64)
    used = (joints >= 0) & np.isfinite(weights) & (weights > 0)
    weights = np.where(used, weights, 0.0)
    total = weights.sum(axis=1)
    rest = total <= 0
    weights = weights / np.where(rest, 1.0, total)[:, None]
    return np.where(used, joints, ROOT), weights, rest


def bind_matrices(skeleton) -> np.ndarray:
    """World matrices (B, 4, 4) float64 of ``skeleton``'s rest pose: the pose its meshes are bound in."""
    return Pose.rest(skeleton, placed=False).world()[0]


def skin_matrices(world: np.ndarray, bind: np.ndarray) -> np.ndarray:
    """``M_j = W_j · bind_j⁻¹``: (..., J, 4, 4) from world (..., J, 4, 4) and bind (J, 4, 4).

    A bind matrix that cannot be inverted (a zero scale in the rest pose) raises
    ValueError naming the joint: nothing bound to it could be placed.
    """
    bind = np.asarray(bind, dtype=np.float64)
    det = np.linalg.det(bind[:, :3, :3])
    scale = np.abs(bind[:, :3, :3]).max(axis=(1, 2))
    bad = np.flatnonzero(~(np.abs(det) > 1e-12 * np.maximum(scale, 1e-300) ** 3))
    if len(bad):
        raise ValueError(f"joint {int(bad[0])}'s rest pose is singular (zero scale); the mesh cannot be bound to it")
    return np.asarray(world, dtype=np.float64) @ np.linalg.inv(bind)


def joint_map(bind_skeleton, skeleton) -> tuple[np.ndarray, list[str]]:
    """Which bone of ``skeleton`` drives each joint of ``bind_skeleton``, matched by ``.mot`` index.

    Returns ``(bones (J,) int64, unmapped)``: the position in ``skeleton`` of
    the bone with the joint's ``.mot`` index, -1 where there is none, and the
    names of those unmapped joints.
    """
    bones = np.asarray(skeleton.bones_for_indices(bind_skeleton.indices), dtype=np.int64)
    return bones, [bind_skeleton.names[j] for j in np.flatnonzero(bones < 0)]


def posed_skin_matrices(world: np.ndarray, skeleton, bind_skeleton=None) -> tuple[np.ndarray, list[str]]:
    """Skin matrices (F, J, 4, 4) of ``bind_skeleton``'s joints, posed by ``skeleton``'s world matrices (F, B, 4, 4).

    Without ``bind_skeleton`` (or when it is ``skeleton``) this is
    :func:`skin_matrices` of ``skeleton``'s own bind pose. With another
    skeleton driving the bones, joint j follows bone :func:`joint_map` (j):
    ``M_j = W_bone(t) · bind_j⁻¹``, so the mesh keeps the shape it was bound
    in when the two rest poses agree; a joint with no such bone moves rigidly
    with ``skeleton``'s root. Returns
    ``(matrices, unmapped joint names)``.
    """
    world = np.asarray(world, dtype=np.float64)
    if bind_skeleton is None or bind_skeleton is skeleton:
        return skin_matrices(world, bind_matrices(skeleton)), []
    bones, unmapped = joint_map(bind_skeleton, skeleton)
    matrices = skin_matrices(world[:, np.maximum(bones, 0)], bind_matrices(bind_skeleton))
    if unmapped:
        root = skin_matrices(world[:, ROOT:ROOT + 1], bind_matrices(skeleton)[ROOT:ROOT + 1])
        matrices[:, bones < 0] = root
    return matrices, unmapped


@dataclass(frozen=True, eq=False)
class Skin:
    """All meshes of a model as one vertex set, ready to skin every frame.

    ``positions``: (V, 3) float64 bind-pose positions. ``triangles``: (T, 3)
    int64 into them. ``colors``: (V, 3) float64 RGB in 0..1, white where a
    mesh has no vertex colours. ``joints``: (V, 3) int64, the joint (position
    in the bind skeleton) of each influence. ``weights``: (V, 3) float64,
    :func:`normalized_weights`: summing to 1, or all 0 for a vertex that
    stays at rest. ``joint_count``: J, the number of bind-skeleton joints the
    matrices given to :func:`skin_vertices` must have. ``unweighted``: how
    many vertices had no weight and stay at rest (counted so that the
    caller can tell the user). ``rest``: (V,) bool, those vertices, or
    None when there are none. ``groups``: (V,) int64, the same number for
    vertices at the same bind position with the same joints and weights
    (the copies triangle strips make), which :func:`vertex_normals` gives
    one normal so that the lighting shows no seams between strips.
    ``sums``: their :func:`corner_sums`, made once.
    """

    positions: np.ndarray
    triangles: np.ndarray
    colors: np.ndarray
    joints: np.ndarray
    weights: np.ndarray
    joint_count: int
    unweighted: int = 0
    rest: np.ndarray | None = None
    groups: np.ndarray | None = None
    sums: object = None

    @property
    def closed(self) -> bool:
        """Whether the surface is closed and consistently wound: every edge a triangle runs along
        from point a to point b, another runs along from b to a (points are :attr:`groups`, so the
        copies of a point count as one). Such a surface, or several, seen from outside never shows
        a triangle's back."""
        tri = self.groups[self.triangles]                                         # (T, 3)
        edges = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])   # directed, (3T, 2)
        edges = edges[edges[:, 0] != edges[:, 1]]                                 # degenerate triangles' edges
        if len(edges) == 0:
            return False
        forward = np.unique(edges, axis=0, return_counts=True)
        backward = np.unique(edges[:, ::-1], axis=0, return_counts=True)
        return all(np.array_equal(f, b) for f, b in zip(forward, backward))

    def normals(self, positions: np.ndarray) -> np.ndarray:
        """:func:`vertex_normals` (..., V, 3) of skinned ``positions`` (..., V, 3) of this skin."""
        return vertex_normals(positions, self.triangles, self.groups, sums=self.sums)

    @property
    def vertex_count(self) -> int:
        return len(self.positions)

    @classmethod
    def from_meshes(cls, meshes, joint_count: int) -> Skin:
        """Join ``meshes`` (objects with the attributes of ``preview.model.read.ModelMesh``) into one Skin.

        ``joint_count``: joints of the skeleton they are bound to; a joint
        index outside 0..joint_count-1 raises ValueError (the reader should
        never let one through). Slots with joint -1 or weight 0 count for
        nothing; a mesh without weights stays at rest as a whole.
        """
        positions, triangles, colors, joints, weights = [], [], [], [], []
        offset = 0
        for m in meshes:
            p = np.asarray(m.positions, dtype=np.float64).reshape(-1, 3)
            n = len(p)
            t = np.asarray(m.triangles, dtype=np.int64).reshape(-1, 3)
            if t.size and (t.min() < 0 or t.max() >= n):
                raise ValueError(f"a mesh's triangles index vertices outside 0..{n - 1}")
            c = np.ones((n, 3)) if m.colors is None else np.asarray(m.colors, dtype=np.float64).reshape(n, -1)[:, :3]
            if m.joints is None or m.weights is None:
                j, w = np.zeros((n, 3), dtype=np.int64), np.zeros((n, 3))
            else:
                j = np.asarray(m.joints, dtype=np.int64).reshape(n, 3)
                w = np.asarray(m.weights, dtype=np.float64).reshape(n, 3)
            positions.append(p)
            triangles.append(t + offset)
            colors.append(c)
            joints.append(j)
            weights.append(w)
            offset += n
        if not positions:
            raise ValueError("the model has no meshes")
        joints_all, weights_all, none = normalized_weights(np.concatenate(joints), np.concatenate(weights))
        if np.any(joints_all >= joint_count):
            raise ValueError(f"a vertex is bound to joint {int(joints_all.max())}; "
                             f"the skeleton has {joint_count} joints")
        positions_all = np.concatenate(positions)
        key = np.column_stack([positions_all, joints_all, weights_all])
        _, groups = np.unique(key, axis=0, return_inverse=True)
        groups = groups.reshape(-1).astype(np.int64)
        triangles_all = np.concatenate(triangles)
        return cls(positions=positions_all, triangles=triangles_all,
                   colors=np.clip(np.nan_to_num(np.concatenate(colors), nan=1.0), 0.0, 1.0),
                   joints=joints_all, weights=weights_all, joint_count=int(joint_count),
                   unweighted=int(none.sum()), rest=none if none.any() else None, groups=groups,
                   sums=corner_sums(triangles_all, groups))


def skin_vertices(skin: Skin, matrices: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Skinned positions: (..., V, 3) float64 from skin matrices (..., J, 4, 4) (or (..., J, 3, 4)).

    The three influences' matrices are blended first (Σ w_k M_{j_k}, one 3×4
    matrix per vertex) and applied once; a vertex at rest (:attr:`Skin.rest`)
    keeps its bind position. ``out``: where to write, (..., V, 3).
    """
    m = np.asarray(matrices)[..., :3, :]
    if m.shape[-3] != skin.joint_count:
        raise ValueError(f"need matrices for {skin.joint_count} joints, got {m.shape[-3]}")
    blended = np.einsum("vk,...vkij->...vij", skin.weights, m[..., skin.joints, :, :])   # (..., V, 3, 4)
    result = np.einsum("...vij,vj->...vi", blended[..., :3], skin.positions, out=out)
    result += blended[..., 3]
    if skin.rest is not None:
        result[..., skin.rest, :] = skin.positions[skin.rest]       # their weights are 0: the blend gave 0
    return result


def corner_sums(triangles: np.ndarray, groups: np.ndarray | None = None, count: int | None = None):
    """The sparse (G, T) matrix that adds each triangle's vector to its three corners' groups.

    ``groups``: (V,) as for :func:`vertex_normals` (default: each vertex its
    own, ``count`` of them). Made once per mesh: a frame's normals are then
    one sparse product.
    """
    from scipy.sparse import csr_matrix

    tri = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    if groups is None:
        groups = np.arange(count if count is not None else int(tri.max(initial=-1)) + 1)
    groups = np.asarray(groups, dtype=np.int64)
    rows = groups[tri].ravel()
    cols = np.repeat(np.arange(len(tri)), 3)
    return csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(int(groups.max(initial=-1)) + 1, len(tri)))


def vertex_normals(positions: np.ndarray, triangles: np.ndarray, groups: np.ndarray | None = None, *,
                   sums=None) -> np.ndarray:
    """Unit vertex normals (..., V, 3): the area-weighted mean of the normals of the triangles around each vertex.

    ``positions``: (..., V, 3); ``triangles``: (T, 3), counter-clockwise seen
    from the front. A triangle's cross product is twice its area along its
    normal, so summing cross products weights by area. ``groups``: (V,)
    int, vertices with the same number share one normal (the copies of a
    point that triangle strips store once per strip: :attr:`Skin.groups`);
    default each its own. ``sums``: :func:`corner_sums` of these triangles
    and groups, if already made. A vertex no triangle with an area touches
    gets (0, 0, 0).
    """
    p = np.asarray(positions, dtype=np.float64)
    lead, (v_count, _) = p.shape[:-2], p.shape[-2:]
    flat = p.reshape(-1, v_count, 3)                         # (F, V, 3)
    tri = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    if groups is None:
        groups = np.arange(v_count)
    if sums is None:
        sums = corner_sums(tri, groups)
    corner = flat[:, tri]                                     # (F, T, 3 corners, 3)
    u, v = corner[:, :, 1] - corner[:, :, 0], corner[:, :, 2] - corner[:, :, 0]
    face = np.empty_like(u)                                   # u × v, written out: np.cross is slower here
    face[..., 0] = u[..., 1] * v[..., 2] - u[..., 2] * v[..., 1]
    face[..., 1] = u[..., 2] * v[..., 0] - u[..., 0] * v[..., 2]
    face[..., 2] = u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    frames, t_count = face.shape[:2]
    summed = np.asarray(sums @ face.transpose(1, 0, 2).reshape(t_count, frames * 3))     # (G, F·3)
    summed = summed.reshape(-1, frames, 3).transpose(1, 0, 2)                             # (F, G, 3)
    length = np.linalg.norm(summed, axis=2, keepdims=True)
    summed = np.divide(summed, length, out=np.zeros_like(summed), where=length > 0)
    return summed[:, np.asarray(groups, dtype=np.int64)].reshape(*lead, v_count, 3)


def skinned_bounds(skin: Skin, matrices: np.ndarray) -> np.ndarray:
    """Per-frame axis-aligned bounds of the skinned mesh: (F, 2, 3), lowest then highest corner.

    ``matrices``: (F, J, 4, 4). Skins a few frames at a time, so memory stays
    bounded by :data:`CHUNK_VERTICES`, not by the motion's length.
    """
    matrices = np.asarray(matrices)
    frames = len(matrices)
    out = np.empty((frames, 2, 3))
    step = max(1, CHUNK_VERTICES // max(skin.vertex_count, 1))
    for start in range(0, frames, step):
        p = skin_vertices(skin, matrices[start:start + step])
        out[start:start + step, 0] = p.min(axis=1)
        out[start:start + step, 1] = p.max(axis=1)
    return out


def box_corners(bounds: np.ndarray) -> np.ndarray:
    """The 8 corners (F, 8, 3) of boxes given as (F, 2, 3) lowest and highest corners."""
    bounds = np.asarray(bounds)
    pick = (np.arange(8)[:, None] >> np.arange(3)[None, :]) & 1          # (8, 3): low/high per axis
    return np.stack([bounds[:, pick[:, axis], axis] for axis in range(3)], axis=-1)
