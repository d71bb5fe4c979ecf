"""Stick-figure geometry: joints as spheres, bones as tapered octahedra (the floor: :mod:`preview.view.ground`).

    Figure (world positions (F, B, 3) or joint chunks, parents, colours, radii)
          ──StickFigure.update(frame)──▶ vertices (N,) VERTEX

Pure numpy (plus trimesh to make the two templates): no GL. Every mesh here is
a record array of :data:`VERTEX`, the interleaved layout pyrender uploads for a
primitive with positions, normals and vertex colours, so the renderer can hand
the array to the GL buffer as it is.

A frame's geometry is one broadcast product of template vertices with
per-instance 3×3 transforms, written into arrays allocated once; nothing per
frame loops over bones in Python or allocates memory that grows with the
length of the motion.

Units are metres, Y up, like the positions that come in.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import NamedTuple, Protocol

import numpy as np
import trimesh

#: One interleaved vertex as pyrender lays it out in its vertex buffer
#: (position, normal, RGBA colour; float32 each).
VERTEX = np.dtype([("position", "<f4", (3,)), ("normal", "<f4", (3,)), ("color", "<f4", (4,))])

#: Default joint radius as a fraction of the figure's size (its largest
#: per-frame bounding-box diagonal): about 3.4 cm on a 1.7 m humanoid.
JOINT_RADIUS_OF_SIZE = 0.018
#: A joint sphere is never wider than this fraction of the longest bone that
#: touches it, so fingers and toes do not turn into overlapping blobs.
JOINT_RADIUS_OF_BONE = 0.35
#: Half-width of a bone at its waist, relative to the radius of its child joint.
BONE_WIDTH_OF_RADIUS = 1.0
#: ... and never more than this fraction of the bone's length, which also
#: collapses zero-length bones (end or socket bones sitting on their parent) to nothing.
BONE_WIDTH_OF_LENGTH = 0.22
#: Where the octahedron is widest, as a fraction of the way from parent to child
#: (Blender's octahedral bone uses 0.1; a little further reads better when the
#: width does not grow with the length).
BONE_WAIST = 0.15
#: Bones shorter than this (metres) count as zero-length.
MIN_BONE_LENGTH = 1e-6


class JointSource(Protocol):
    """Joint positions made on demand, a few frames at a time (:class:`preview.posing.posed.PosedMotion`)."""

    frame_count: int
    joint_count: int
    chunk_frames: int         # frames a chunk holds: what :class:`JointFrames` asks for at once

    def chunk(self, first: int, stop: int) -> np.ndarray:
        """(stop − first, joint_count, 3) float64 world positions of frames first … stop − 1."""


class Figure(NamedTuple):
    """What a stick figure shows: one value in place of four parallel arrays.

    ``positions``: (F, D, 3) float64 world joint positions, metres, Y up, or
    a :class:`JointSource` that makes them a chunk of frames at a time (so a
    long motion is never held). ``parents``: (D,) int, −1 for a root,
    parents first. ``colors``: (D, 3) display RGB in 0..1. ``radii``: (D,)
    joint radii, metres, NaN (or None for all) for the default.
    """

    positions: object
    parents: np.ndarray
    colors: np.ndarray
    radii: np.ndarray | None = None

    @property
    def frame_count(self) -> int:
        return points_shape(self.positions)[0]

    @property
    def joint_count(self) -> int:
        return len(self.parents)

    def chunks(self, frames: int | None = None) -> Iterator[tuple[int, np.ndarray]]:
        """:func:`chunks_of` the figure's positions."""
        return chunks_of(self.positions, frames)


def points_shape(points) -> tuple[int, ...]:
    """The shape of world points per frame, (F, N, 3) when well formed: an array's own, or a
    :class:`JointSource`'s frame and joint counts."""
    return (int(points.frame_count), int(points.joint_count), 3) if hasattr(points, "chunk") else np.shape(points)


def chunks_of(points, frames: int | None = None) -> Iterator[tuple[int, np.ndarray]]:
    """``(first frame, points (n, N, 3))`` of ``points`` ((F, N, 3) or a :class:`JointSource`) over every
    frame in order, ``frames`` frames each (default: the source's own chunk size, or a bounded number of
    point-frames of an array)."""
    count, width = points_shape(points)[:2]
    if frames is None:
        frames = points.chunk_frames if hasattr(points, "chunk") else max(1, CHUNK_JOINTS // max(width, 1))
    for first in range(0, count, frames):
        stop = min(first + frames, count)
        yield first, (points.chunk(first, stop) if hasattr(points, "chunk") else
                      np.asarray(points[first:stop], dtype=np.float64))


def as_figure(positions, parents=None, colors=None, radii=None) -> Figure:
    """``positions`` when it is a :class:`Figure` already, else the four arrays as one."""
    if isinstance(positions, Figure):
        return positions
    if not hasattr(positions, "chunk"):
        positions = np.asarray(positions, dtype=np.float64)
    return Figure(positions, np.asarray(parents), colors, radii)


#: Joint-frames of an array figure reduced at once (as :data:`preview.posing.pose.POSE_CHUNK_JOINTS`).
CHUNK_JOINTS = 2**18


class JointFrames:
    """Frame-by-frame access to a :class:`JointSource`: ``frames[f]`` is frame f's (D, 3) positions.

    Holds the one chunk the last frame asked for came from, so a renderer walking the frames in order
    makes each chunk once; a frame elsewhere (a contact sheet's, a GIF palette's samples) makes its chunk.
    """

    def __init__(self, source: JointSource):
        self.source = source
        self.shape = (int(source.frame_count), int(source.joint_count), 3)
        self._first, self._chunk = 0, np.zeros((0, self.shape[1], 3))

    def __len__(self) -> int:
        return self.shape[0]

    def __getitem__(self, frame) -> np.ndarray:
        frame = int(frame)
        if frame < 0:
            frame += self.shape[0]
        if not 0 <= frame < self.shape[0]:
            raise IndexError(f"frame {frame} out of range 0..{self.shape[0] - 1}")
        if not self._first <= frame < self._first + len(self._chunk):
            step = max(1, int(self.source.chunk_frames))
            self._first = frame - frame % step
            self._chunk = self.source.chunk(self._first, min(self._first + step, self.shape[0]))
        return self._chunk[frame - self._first]


def frames_of(positions):
    """What a renderer indexes by frame: the (F, D, 3) array itself, or :class:`JointFrames` of a source."""
    return JointFrames(positions) if hasattr(positions, "chunk") else np.asarray(positions, dtype=np.float64)


def sphere_template(subdivisions: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A unit icosphere: ``(vertices (V, 3), normals (V, 3), faces (T, 3))``.

    Smooth shading: the normal of a vertex is its position. Subdivisions 0/1/2
    give 20/80/320 triangles; 1 is round enough up to a radius of about
    20 pixels, more than a joint gets in a 480-pixel picture.
    """
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    vertices = np.asarray(sphere.vertices, dtype=np.float64)
    normals = vertices / np.linalg.norm(vertices, axis=1, keepdims=True)
    return vertices, normals, np.asarray(sphere.faces, dtype=np.uint32)


def bone_template(waist: float = BONE_WAIST) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A flat-shaded octahedral bone: ``(vertices (24, 3), normals (24, 3), faces (8, 3))``.

    Head at the origin, tail at ``(0, 1, 0)``, a square waist of half-width 1
    at ``y = waist``. Each face has its own three vertices so that its normal
    is the face normal (facets read better than smooth shading on 8 faces).
    """
    corners = np.array([
        [0.0, 0.0, 0.0],                                      # head
        [1.0, waist, 0.0], [0.0, waist, -1.0], [-1.0, waist, 0.0], [0.0, waist, 1.0],  # waist
        [0.0, 1.0, 0.0],                                      # tail
    ])
    ring = [1, 2, 3, 4]
    faces = []
    for i, a in enumerate(ring):
        b = ring[(i + 1) % 4]
        faces.append([0, a, b])   # head cap, outward winding
        faces.append([5, b, a])   # tail cap
    mesh = trimesh.Trimesh(corners, np.array(faces), process=False)
    mesh.fix_normals()      # consistent outward winding, whatever the list above says
    mesh.unmerge_vertices()  # in place: face k now owns vertices 3k, 3k+1, 3k+2
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces_out = np.asarray(mesh.faces, dtype=np.uint32)
    normals = np.repeat(np.asarray(mesh.face_normals, dtype=np.float64), 3, axis=0)
    return vertices, normals, faces_out


def figure_size(positions: np.ndarray) -> float:
    """The figure's size in metres: its largest per-frame bounding-box diagonal.

    ``positions``: (F, B, 3). Walking across the room does not make the figure
    "bigger"; crouching and stretching are taken at their largest.
    """
    extent = positions.max(axis=1) - positions.min(axis=1)    # (F, 3)
    size = float(np.linalg.norm(extent, axis=1).max())
    return size if size > 0 else 1.0


def bone_lengths(positions: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """Median length over frames of the bone ending at each joint: (B,) metres, 0 for roots."""
    parents = np.asarray(parents)
    has_parent = parents >= 0
    lengths = np.zeros(len(parents))
    child, parent = np.flatnonzero(has_parent), parents[has_parent]
    # A block of frames at a time: the (F, B, 3) segments of a long motion at once would be as large
    # as the positions themselves, three times over with the norm's temporaries.
    per_frame = np.empty((len(positions), len(child)))
    step = max(1, 2**18 // max(len(child), 1))
    for first in range(0, len(positions), step):
        block = positions[first:first + step]
        per_frame[first:first + step] = np.linalg.norm(block[:, child] - block[:, parent], axis=-1)
    lengths[has_parent] = np.median(per_frame, axis=0)
    return lengths


def default_radii(positions: np.ndarray, parents: np.ndarray, radii: np.ndarray | None = None) -> np.ndarray:
    """Joint radii (B,) in metres: ``radii`` where given and finite, else a default.

    The default is :data:`JOINT_RADIUS_OF_SIZE` of :func:`figure_size`, capped
    at :data:`JOINT_RADIUS_OF_BONE` of the longest bone touching the joint (its
    own or one of its children's); a joint that no bone touches is not capped.
    """
    if radii is not None and np.isfinite(np.asarray(radii, dtype=np.float64)).all():
        return np.array(radii, dtype=np.float64).reshape(len(parents))        # nothing to default
    return radii_from(bone_lengths(positions, parents), figure_size(positions), parents, radii)


def radii_from(lengths: np.ndarray, size: float, parents: np.ndarray, radii: np.ndarray | None = None) -> np.ndarray:
    """:func:`default_radii` from its two reductions of the motion: ``lengths`` (B,) of
    :func:`bone_lengths` and ``size``, :func:`figure_size`."""
    parents = np.asarray(parents)
    n = len(parents)
    lengths = np.asarray(lengths, dtype=np.float64)
    local = lengths.copy()
    has_parent = parents >= 0
    np.maximum.at(local, parents[has_parent], lengths[has_parent])   # a parent sees its children's bones
    alone = ~has_parent
    alone[parents[has_parent]] = False
    local[alone] = np.inf
    default = np.minimum(JOINT_RADIUS_OF_SIZE * size, JOINT_RADIUS_OF_BONE * local)
    if radii is None:
        return default
    radii = np.asarray(radii, dtype=np.float64).reshape(n)
    return np.where(np.isfinite(radii), radii, default)


def bone_transforms(head: np.ndarray, tail: np.ndarray, width: np.ndarray, roll_reference=(0.0, 0.0, -1.0),
                    out: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per-bone linear maps from :func:`bone_template` space to the world.

    ``head``, ``tail``: (K, 3) metres; ``width``: (K,) waist half-width,
    metres (narrowed to :data:`BONE_WIDTH_OF_LENGTH` of the bone's length).
    Returns ``(transform, normal_transform)``, both (K, 3, 3): a template
    point q goes to ``head + transform @ q``, a template normal n to the
    direction of ``normal_transform @ n``. The template's +Y maps onto the bone;
    its +X is turned perpendicular to both the bone and ``roll_reference``
    (bones along the reference turn towards world +Y or +X instead), so the
    roll is a function of the pose alone and does not flicker. ``out``: two
    (K, 3, 3) arrays to write into.
    """
    axis = np.asarray(tail, dtype=np.float64) - head
    length = np.linalg.norm(axis, axis=1)                            # (K,)
    zero = length < MIN_BONE_LENGTH
    safe_length = np.where(zero, 1.0, length)[:, None]
    y = axis / safe_length
    y[zero] = (0.0, 1.0, 0.0)
    ref = np.asarray(roll_reference, dtype=np.float64)
    ref = ref / np.linalg.norm(ref)
    x = np.cross(y, ref)
    xn = np.linalg.norm(x, axis=1)
    weak = xn < 1e-3
    if weak.any():
        fallback = np.array([0.0, 1.0, 0.0]) if abs(ref[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
        x[weak] = np.cross(y[weak], fallback)
        xn[weak] = np.linalg.norm(x[weak], axis=1)
    x /= xn[:, None]
    z = np.cross(x, y)
    w = np.minimum(np.asarray(width, dtype=np.float64), BONE_WIDTH_OF_LENGTH * length)[:, None]  # 0 if zero-length
    t, nt = out if out is not None else (np.empty((len(y), 3, 3)), np.empty((len(y), 3, 3)))
    # Columns are the scaled local axes. The normal map is the inverse
    # transpose, which for orthogonal axes is the axes divided by the scales
    # (only its direction matters; the caller normalises).
    t[:, :, 0] = x * w
    t[:, :, 1] = axis
    t[:, :, 2] = z * w
    safe_w = np.where(w > 0, w, 1.0)
    nt[:, :, 0] = x / safe_w
    nt[:, :, 1] = y / safe_length
    nt[:, :, 2] = z / safe_w
    return t, nt


class StickFigure:
    """Triangle geometry of a stick figure, rebuilt in place for one frame at a time.

    Parameters
    ----------
    positions : (F, B, 3) float, or a :class:`JointSource` or :class:`JointFrames`
        World joint positions, metres, Y up; a source is read a chunk at a time
        (:class:`JointFrames`), and then ``radii`` must be given in full.
    parents : (B,) int
        Parent of each joint, -1 for a root; parents come before children.
    colors : (B, 3) float in 0..1
        Colour of joint b and of the bone from its parent to b. Written as
        they are into the vertex colours (a renderer that lights in linear
        space converts before).
    radii : (B,) float or None
        Joint radius in metres, NaN for the default (:func:`default_radii`).
        A bone's waist half-width follows the radius of its child joint.
    sphere_subdivisions : int
        Icosphere level of the joints (:func:`sphere_template`).
    roll_reference : (3,) float
        World direction the octahedra turn a waist corner towards (the
        camera's viewing direction is a good choice): fixes each bone's roll
        about its own axis so facets do not flicker from frame to frame.
    shadow_y : float or None
        If given, the figure is also drawn flattened onto the plane
        ``y = shadow_y`` in ``shadow_color`` (RGB): a shadow from a light
        straight above, which shows when feet touch the ground.

    Attributes
    ----------
    vertices : (N,) VERTEX
        Joints, then bones, then (if any) the shadow; rewritten by :meth:`update`.
    faces : (T, 3) uint32
        Triangles into ``vertices``; fixed.
    joint_vertices, bone_vertices, shadow_vertices : slice
        Which rows of ``vertices`` belong to what.
    """

    def __init__(self, positions, parents, colors, radii=None, *, sphere_subdivisions: int = 1,
                 roll_reference=(0.0, 0.0, -1.0), shadow_y: float | None = None,
                 shadow_color=(0.42, 0.42, 0.44)):
        if hasattr(positions, "chunk"):
            positions = JointFrames(positions)
        elif not isinstance(positions, JointFrames):
            positions = np.ascontiguousarray(positions, dtype=np.float64)
        parents = np.asarray(parents, dtype=np.int64)
        if len(positions.shape) != 3 or positions.shape[2] != 3 or positions.shape[1] != len(parents):
            raise ValueError(f"positions must be (F, {len(parents)}, 3), got {positions.shape}")
        if isinstance(positions, JointFrames) and (radii is None or not np.isfinite(radii).all()):
            raise ValueError("a figure read a chunk at a time needs every joint's radius (view planning gives them)")
        colors = np.asarray(colors, dtype=np.float64).reshape(len(parents), 3)
        self.positions = positions
        self.parents = parents
        self.frame_count, self.joint_count = positions.shape[:2]

        self.radii = default_radii(positions, parents, radii)                     # (B,)
        self.bones = np.flatnonzero(parents >= 0)                                  # child joint of each bone (K,)
        self._bone_parents = parents[self.bones]
        self._bone_width = BONE_WIDTH_OF_RADIUS * self.radii[self.bones]          # (K,)

        self._roll_reference = np.asarray(roll_reference, dtype=np.float64)

        s_v, s_n, s_f = sphere_template(sphere_subdivisions)
        b_v, b_n, b_f = bone_template()
        self._bone_template = b_v.astype(np.float32)
        self._bone_template_normals = b_n.astype(np.float32)
        self.vertices_per_joint, self.vertices_per_bone = len(s_v), len(b_v)

        B, K = self.joint_count, len(self.bones)
        nj, nb = B * len(s_v), K * len(b_v)
        ns = (nj + nb) if shadow_y is not None else 0
        self.joint_vertices = slice(0, nj)
        self.bone_vertices = slice(nj, nj + nb)
        self.shadow_vertices = slice(nj + nb, nj + nb + ns)
        self.shadow_y = shadow_y

        self.vertices = np.zeros(nj + nb + ns, dtype=VERTEX)
        v = self.vertices
        # Views shaped per instance; update() writes through them.
        self._joint_pos = v["position"][self.joint_vertices].reshape(B, len(s_v), 3)
        self._bone_pos = v["position"][self.bone_vertices].reshape(K, len(b_v), 3)
        self._bone_nrm = v["normal"][self.bone_vertices].reshape(K, len(b_v), 3)
        # reshape copies silently when it cannot make a view; a copy would never reach the GL buffer.
        assert all(np.shares_memory(view, v) or view.size == 0
                   for view in (self._joint_pos, self._bone_pos, self._bone_nrm))

        # What never changes: sphere offsets and normals, all colours, shadow normals.
        self._joint_offsets = (self.radii[:, None, None] * s_v[None]).astype(np.float32)   # (B, Vs, 3)
        v["normal"][self.joint_vertices] = np.broadcast_to(s_n, (B, len(s_v), 3)).reshape(-1, 3)
        rgba = np.concatenate([np.clip(colors, 0.0, 1.0), np.ones((B, 1))], axis=1)
        v["color"][self.joint_vertices] = np.repeat(rgba, len(s_v), axis=0)
        v["color"][self.bone_vertices] = np.repeat(rgba[self.bones], len(b_v), axis=0)
        if ns:
            v["normal"][self.shadow_vertices] = (0.0, 1.0, 0.0)
            v["color"][self.shadow_vertices] = (*shadow_color, 1.0)

        joint_faces = (np.arange(B, dtype=np.uint32)[:, None, None] * len(s_v) + s_f[None]).reshape(-1, 3)
        bone_faces = (nj + np.arange(K, dtype=np.uint32)[:, None, None] * len(b_v) + b_f[None]).reshape(-1, 3)
        faces = [joint_faces, bone_faces]
        if ns:
            faces.append(np.concatenate([joint_faces, bone_faces]) + np.uint32(nj + nb))
        self.faces = np.concatenate(faces).astype(np.uint32)

        # Scratch space for the per-bone transforms, reused every frame.
        self._transform = np.zeros((K, 3, 3), dtype=np.float32)
        self._normal_transform = np.zeros((K, 3, 3), dtype=np.float32)
        self.update(0)

    def update(self, frame: int) -> np.ndarray:
        """Write frame ``frame``'s geometry into :attr:`vertices` and return it.

        Cost grows with the number of bones only; all bones at once in a few
        numpy calls.
        """
        if not 0 <= frame < self.frame_count:
            raise IndexError(f"frame {frame} out of range 0..{self.frame_count - 1}")
        p = self.positions[frame]                                   # (B, 3)
        np.add(self._joint_offsets, p[:, None, :], out=self._joint_pos, casting="same_kind")

        if len(self.bones):
            head = p[self._bone_parents]                            # (K, 3)
            t, nt = bone_transforms(head, p[self.bones], self._bone_width, self._roll_reference,
                                    out=(self._transform, self._normal_transform))
            # (K, 3, 3) @ (3, V) -> (K, 3, V), written transposed into the (K, V, 3) views.
            np.matmul(t, self._bone_template.T, out=self._bone_pos.transpose(0, 2, 1))
            np.add(self._bone_pos, head[:, None, :], out=self._bone_pos, casting="same_kind")
            np.matmul(nt, self._bone_template_normals.T, out=self._bone_nrm.transpose(0, 2, 1))
            self._bone_nrm /= np.linalg.norm(self._bone_nrm, axis=2, keepdims=True)

        if self.shadow_y is not None:
            v = self.vertices
            figure = v["position"][: self.bone_vertices.stop]
            shadow = v["position"][self.shadow_vertices]
            shadow[:, 0::2] = figure[:, 0::2]
            shadow[:, 1] = self.shadow_y
        return self.vertices
