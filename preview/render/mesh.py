"""Render a skinned mesh to pixels, with the stick figure's camera, light, ground and shadow.

    Skin + skin matrices (F, J, 4, 4) ──MeshRenderer.render(frame)──▶ pixels (H, W, 3) uint8

A model's meshes are a layer (:class:`SkinnedMesh`) of the frame loop that
draws the stick figure (:class:`preview.render.base.Renderer`), with the same
GL context, ground, shadow and lighting (one directional key light plus
ambient, computed per vertex in numpy, drawn with pyrender's flat shader):

* all meshes are one pyrender primitive; a frame skins the vertices on the
  CPU (:func:`preview.posing.skin.skin_vertices`), recomputes their normals from the
  skinned triangles, lights them, and rewrites the primitive's vertex buffer
  in place with ``glBufferSubData``. Copies of one point (triangle strips
  store a point once per strip) share a normal, so strips show no seams.
  The shadow is the same triangles flattened onto the floor, a second
  primitive of the same pyrender mesh, drawn from above only for a closed
  mesh and from both sides for an open one (whose triangles facing up
  leave cracks where it bends);
* the camera is fitted to a cheap bound of the skinned mesh (:func:`framed_points`,
  planned by :func:`preview.view.plan.frame_points`): the corners of
  each frame's axis-aligned box of all skinned vertices (skinned once for
  the whole motion, a few frames at a time). That can frame the mesh a
  little wider than its vertices would, never tighter; the floor sits under
  the lowest vertex of any frame. With a stick figure on top, the camera
  also keeps its joints in the picture;
* colour: :data:`MESH_COLOR` multiplied by the mesh's vertex colours (white
  where it has none); a :class:`TexturedPart` (the meshes of a texture index given an
  image) is its own primitive, the image times its vertex colours. An open mesh (a tube's end, a
  single-sided plane of hair or cloth) is drawn from both sides, so it shows
  its far side instead of a hole; a back face is lit as its front is. A
  closed one (:attr:`preview.posing.skin.Skin.closed`) never shows a back face, so
  back faces are culled: the same picture, about a fifth faster on llvmpipe;
* with a stick figure given (``--bones``), it is drawn over the mesh as an
  X-ray (:class:`Overlay` of the stick figure's own layer,
  :class:`preview.render.stick.StickLayer`): a second pass draws only the figure
  over a key colour, and its pixels replace the mesh picture's. Without antialiasing the key's pixels
  are exact; with it, the figure's edges keep a trace of the key colour.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from preview.errors import RenderError
from preview.posing.skin import Skin, box_corners, skin_vertices, skinned_bounds
from preview.render.base import Floor, Renderer, VertexBuffers, _material
from preview.render.compat import unmipped_texture
from preview.render.stick import StickLayer
from preview.view.figure import VERTEX, Figure, StickFigure
from preview.view.options import MODEL_AZIMUTH, RenderOptions
from preview.view.plan import SHADOW_COLOR, frame_points, plan_view, shade, shadow_lift, to_linear

#: Display RGB of a mesh: a light clay, distinct from the floor and the background.
MESH_COLOR = (0.80, 0.66, 0.50)
#: Background of the figure-only pass; a figure pixel of exactly this colour would be lost.
KEY_COLOR = (1.0, 0.0, 1.0)
#: A textured part's vertex, laid out as pyrender interleaves positions, normals, texture coordinates
#: and colours in one buffer (so a frame rewrites it in place, as it does the untextured vertices).
TEXTURED_VERTEX = np.dtype([("position", "<f4", (3,)), ("normal", "<f4", (3,)), ("uv", "<f4", (2,)),
                            ("color", "<f4", (4,))])


@dataclasses.dataclass(frozen=True)
class TexturedPart:
    """Vertices ``first:stop`` of a skin and triangles ``corner:corner_stop`` (all on those vertices),
    drawn with ``image`` ((H, W, 4) uint8 RGBA, display colours, first row the top) over ``uvs``
    ((stop − first, 2), origin top-left, v down, repeating), times their vertex colours."""

    first: int
    stop: int
    corner: int
    corner_stop: int
    uvs: np.ndarray
    image: np.ndarray


class SkinnedMesh:
    """A skinned mesh as a layer (:class:`preview.render.base.Layer`): its triangles one primitive in
    ``scene`` (a :class:`TexturedPart` its own), skinned, given normals and lit towards ``view.light`` in
    numpy each frame; with ``shadow``, the same triangles flattened onto ``view``'s floor. ``two_sided``:
    draw the back faces too."""

    static = False

    def __init__(self, pyrender, scene, view, skin: Skin, matrices: np.ndarray, *, textures=(),
                 two_sided: bool, shadow: bool):
        self.skin, self.matrices, self.light = skin, matrices, view.light
        self.vertices = v = np.zeros(skin.vertex_count, dtype=VERTEX)
        self._base = to_linear(np.asarray(MESH_COLOR) * skin.colors)                # (V, 3) linear light
        for part in textures:               # the image carries the colour: the clay tint is left out
            self._base[part.first:part.stop] = to_linear(skin.colors[part.first:part.stop])
        v["color"][:, 3] = 1.0
        self._lit = v["color"][:, :3]
        faces = skin.triangles.astype(np.uint32)
        self._shadow = None
        if shadow:
            self._shadow = np.zeros(skin.vertex_count, dtype=VERTEX)
            self._shadow["position"][:, 1] = view.ground_y + shadow_lift(view)
            self._shadow["normal"] = (0.0, 1.0, 0.0)
            self._shadow["color"] = (*SHADOW_COLOR, 1.0)
        self._skinned = np.empty((skin.vertex_count, 3))
        self._parts = []
        self.update(0)
        # The shadow is the same triangles flattened. A closed mesh's triangles that face up already
        # cover its whole outline, so its shadow is drawn from above only, at half the cost; an open
        # mesh's are not enough (the upper half of a bent open tube leaves hairline cracks where it
        # bends), so its shadow is drawn from both sides, as the mesh itself is.
        material = _material(pyrender)
        material.doubleSided = two_sided
        textured = np.zeros(len(faces), bool)
        for part in textures:
            textured[part.corner:part.corner_stop] = True
        primitives, buffers = [], []
        if not textured.all():
            primitives.append(pyrender.Primitive(positions=v["position"], normals=v["normal"], color_0=v["color"],
                                                 indices=faces[~textured], material=material))
            buffers.append(v)
        for part in textures:
            primitive, buffer = self._textured_primitive(pyrender, part, faces, two_sided)
            primitives.append(primitive)
            buffers.append(buffer)
        if self._shadow is not None:
            w = self._shadow
            flat = _material(pyrender)
            flat.doubleSided = two_sided
            primitives.append(pyrender.Primitive(positions=w["position"], normals=w["normal"], color_0=w["color"],
                                                 indices=faces, material=flat))
            buffers.append(w)
        self.mesh = pyrender.Mesh(primitives)
        scene.add(self.mesh)
        self.meshes = (self.mesh,)
        self._vertex_buffers = VertexBuffers(zip(primitives, buffers))

    def _textured_primitive(self, pyrender, part: TexturedPart, faces: np.ndarray, two_sided: bool):
        """A part's primitive: its own vertex buffer (rewritten each frame from the skin's) and its texture,
        sampled bilinearly and repeating."""
        from OpenGL import GL

        buffer = np.zeros(part.stop - part.first, dtype=TEXTURED_VERTEX)
        # pyrender puts the image's first row at t = 1 (it flips the rows for GL), so a UV's v, which runs
        # down from the top row, is t = 1 − v.
        buffer["uv"] = np.column_stack([part.uvs[:, 0], 1.0 - np.asarray(part.uvs[:, 1], dtype=np.float64)])
        self._parts.append((part, buffer))
        self._copy_part(part, buffer)
        sampler = pyrender.Sampler(magFilter=GL.GL_LINEAR, minFilter=GL.GL_LINEAR, wrapS=GL.GL_REPEAT,
                                   wrapT=GL.GL_REPEAT)
        material = _material(pyrender)
        material.doubleSided = two_sided
        material.baseColorTexture = unmipped_texture(pyrender, source=np.ascontiguousarray(part.image),
                                                     source_channels="RGBA", sampler=sampler)
        indices = (faces[part.corner:part.corner_stop] - part.first).astype(np.uint32)
        return pyrender.Primitive(positions=buffer["position"], normals=buffer["normal"], texcoord_0=buffer["uv"],
                                  color_0=buffer["color"], indices=indices, material=material), buffer

    def _copy_part(self, part: TexturedPart, buffer: np.ndarray):
        for field in ("position", "normal", "color"):
            buffer[field] = self.vertices[field][part.first:part.stop]

    def update(self, frame: int) -> None:
        p = skin_vertices(self.skin, self.matrices[frame], out=self._skinned)
        n = self.skin.normals(p)
        self.vertices["position"] = p
        self.vertices["normal"] = n
        shade(n, self._base, self.light, out=self._lit)
        for part, buffer in self._parts:
            self._copy_part(part, buffer)
        if self._shadow is not None:
            self._shadow["position"][:, 0::2] = p[:, 0::2]

    def upload(self) -> None:
        self._vertex_buffers.upload()

    def drawn(self, pixels: np.ndarray) -> None:
        self._vertex_buffers.found()        # the first pass put the primitives in the context


class Overlay:
    """A layer drawn over the picture of all the others, as an X-ray: ``layer`` (its meshes hidden in
    the scene's own pass) is drawn in a second pass of ``gl`` (a
    :class:`~preview.render.platform.GLContext`) over :data:`KEY_COLOR`, and its pixels (everything not
    the key colour) replace the picture's."""

    static = False

    def __init__(self, layer, scene, gl):
        self.layer, self.scene, self.gl = layer, scene, gl
        self.meshes = layer.meshes
        self._key = np.round(np.asarray(KEY_COLOR) * 255).astype(np.uint8)

    def update(self, frame: int) -> None:
        self.layer.update(frame)

    def upload(self) -> None:
        self.layer.upload()

    def drawn(self, pixels: np.ndarray) -> None:
        scene, own = self.scene, set(self.meshes)
        hidden = [mesh for mesh in scene.meshes if mesh not in own and mesh.is_visible]
        background = scene.bg_color.copy()
        for mesh in hidden:
            mesh.is_visible = False
        for mesh in own:
            mesh.is_visible = True
        scene.bg_color = (*KEY_COLOR, 1.0)
        try:
            picture = self.gl.render(scene)
        finally:
            scene.bg_color = background
            for mesh in own:
                mesh.is_visible = False
            for mesh in hidden:
                mesh.is_visible = True
        self.layer.drawn(picture)
        # Channel by channel: np.any over a trailing axis of 3 is several times slower at these sizes.
        key = self._key
        mask = (picture[..., 0] != key[0]) | (picture[..., 1] != key[1]) | (picture[..., 2] != key[2])
        np.copyto(pixels, picture, where=mask[..., None])


class MeshRenderer(Renderer):
    """Renders a skinned mesh frame by frame, with one GL context and one scene.

    ``skin``: a :class:`preview.posing.skin.Skin` (V vertices, model units, Y up).
    ``matrices``: (F, J, 4, 4) skin matrices of its J joints per frame
    (:func:`preview.posing.skin.posed_skin_matrices`). ``options``:
    :class:`~preview.view.options.RenderOptions` (default: seen from
    :data:`~preview.view.options.MODEL_AZIMUTH`); ``follow`` tracks ``root``.
    ``root``: (F, 3) the point a following camera tracks (the skeleton's
    root joint); default the middle of each frame's box.
    ``figure``: a :class:`~preview.view.figure.Figure` (positions (F, D, 3),
    parents, colours, radii) to draw over the mesh (as
    :func:`preview.render.motion.drawn_figure` gives it), or None.
    ``two_sided``: draw the triangles' back faces too; default: only for
    a mesh that is not closed. ``pin``: a view recorded before
    (:func:`preview.view.plan.view_record`) to draw under instead of the fitted one.
    ``textures``: :class:`TexturedPart` s drawn with their image times their
    vertex colours (lit as the rest; not :data:`MESH_COLOR`), each a primitive of its own.

    Raises RenderError before any GL work for bad input; use as a context
    manager, or call :meth:`close`.
    """

    def __init__(self, skin: Skin, matrices, options: RenderOptions | None = None, *, root=None, figure=None,
                 two_sided: bool | None = None, pin: dict | None = None, textures=()):
        options = options if options is not None else RenderOptions(azimuth=MODEL_AZIMUTH)
        matrices = np.asarray(matrices, dtype=np.float64)
        if matrices.ndim != 4 or matrices.shape[1:] != (skin.joint_count, 4, 4) or len(matrices) == 0:
            raise RenderError(f"skin matrices must be (F, {skin.joint_count}, 4, 4) with F >= 1, "
                              f"got {matrices.shape}")
        if not np.isfinite(matrices).all():
            raise RenderError("skin matrices contain NaN or infinity")
        self.skin, self.matrices = skin, matrices
        self.textures = tuple(textures)
        for part in self.textures:
            if not (0 <= part.first < part.stop <= skin.vertex_count and len(part.uvs) == part.stop - part.first):
                raise RenderError(f"a textured part's vertices {part.first}:{part.stop} and {len(part.uvs)} UVs "
                                  f"do not fit the skin's {skin.vertex_count} vertices")
        self.two_sided = (not skin.closed) if two_sided is None else bool(two_sided)
        #: The :class:`~preview.view.figure.Figure` drawn over the mesh, or None.
        self.overlaid = figure = None if figure is None else Figure(*figure)
        points = framed_points(skin, matrices, root, None if figure is None else figure.positions)
        options = dataclasses.replace(options, root=0)       # a following camera tracks the first point, the root
        fitted = frame_points(points, np.zeros(points.shape[1]), options)   # bad input refused before any GL
        super().__init__(fitted, points, options, pin=pin)

    def _layers(self):
        pyrender, view, options, scene = self._pyrender, self.view, self.options, self.scene
        layers = [SkinnedMesh(pyrender, scene, view, self.skin, self.matrices, textures=self.textures,
                              two_sided=self.two_sided, shadow=options.ground and options.shadow),
                  Floor(pyrender, scene, view)]
        if self.overlaid is not None:
            figure = self.overlaid
            # The figure's own plan gives its joint sizes and sphere detail, as FigureRenderer would draw it.
            own = plan_view(figure, options=dataclasses.replace(options, follow=False))
            drawn = StickFigure(figure.positions, figure.parents, to_linear(np.clip(figure.colors, 0.0, 1.0)),
                                own.radii, sphere_subdivisions=own.sphere_subdivisions,
                                roll_reference=-view.poses[0, :3, 2])
            layers.append(Overlay(StickLayer(pyrender, scene, drawn, view.light, visible=False), scene, self._gl))
        return layers


def framed_points(skin: Skin, matrices: np.ndarray, root=None, joints=None) -> np.ndarray:
    """What the camera, floor and clip planes of a skinned mesh must see: (F, N, 3) world points.

    Per frame: first the point a following camera tracks (``root`` (F, 3), default the middle of
    the frame's box, on the floor: never below the mesh), then the eight corners of the axis-aligned
    box of the skinned vertices (:func:`~preview.posing.skin.skinned_bounds`), then ``joints``
    (F, D, 3) of a figure drawn over it, any below the mesh counted at the mesh's lowest height (so the
    floor stays under the mesh).
    """
    frames = len(matrices)
    bounds = skinned_bounds(skin, matrices)                          # (F, 2, 3)
    anchor = bounds.mean(axis=1) if root is None else np.array(root, dtype=np.float64).reshape(frames, 3)
    anchor[:, 1] = bounds[:, 0, 1]                  # the root's place on the floor, never below the mesh
    points = [anchor[:, None], box_corners(bounds)]
    if joints is not None:
        # The camera keeps the figure's joints in the picture too, but the floor stays under the
        # mesh: a joint below the mesh (a root on the origin, say) counts at the mesh's lowest height.
        joints = np.array(joints, dtype=np.float64).reshape(frames, -1, 3)
        joints[..., 1] = np.maximum(joints[..., 1], bounds[:, None, 0, 1])
        points.append(joints)
    return np.concatenate(points, axis=1)
