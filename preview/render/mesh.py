"""Render a skinned mesh to pixels, with the stick figure's camera, light, ground and shadow.

    Skin + skin matrices (F, J, 4, 4) ──MeshRenderer.render(frame)──▶ pixels (H, W, 3) uint8

A model's meshes are drawn the way :class:`preview.render.stick.FigureRenderer`
draws the stick figure, and share its GL context, camera fitting, ground,
shadow and lighting (one directional key light plus ambient, computed per
vertex in numpy, drawn with pyrender's flat shader):

* all meshes are one pyrender primitive; a frame skins the vertices on the
  CPU (:func:`preview.posing.skin.skin_vertices`), recomputes their normals from the
  skinned triangles, lights them, and rewrites the primitive's vertex buffer
  in place with ``glBufferSubData``. Copies of one point (triangle strips
  store a point once per strip) share a normal, so strips show no seams.
  The shadow is the same triangles flattened onto the floor, a second
  primitive of the same pyrender mesh, drawn from above only for a closed
  mesh and from both sides for an open one (whose triangles facing up
  leave cracks where it bends);
* the camera is fitted to a cheap bound of the skinned mesh: the corners of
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
  X-ray: a second pass draws only the figure over a key colour, and its
  pixels replace the mesh picture's. Without antialiasing the key's pixels
  are exact; with it, the figure's edges keep a trace of the key colour.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from preview.errors import RenderError
from preview.posing.skin import Skin, box_corners, skin_vertices, skinned_bounds
from preview.render.base import _material
from preview.render.compat import unmipped_texture, vertex_buffer
from preview.render.stick import FigureRenderer
from preview.view.figure import VERTEX, Figure, StickFigure
from preview.view.options import MODEL_AZIMUTH, RenderOptions
from preview.view.plan import SHADOW_COLOR, plan_view, shade, shadow_lift, to_linear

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


class MeshRenderer(FigureRenderer):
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
        self._figure_input = figure = None if figure is None else Figure(*figure)
        frames = len(matrices)
        bounds = skinned_bounds(skin, matrices)                          # (F, 2, 3)
        anchor = bounds.mean(axis=1) if root is None else np.array(root, dtype=np.float64).reshape(frames, 3)
        anchor[:, 1] = bounds[:, 0, 1]                  # the root's place on the floor, never below the mesh
        points = [anchor[:, None], box_corners(bounds)]
        if figure is not None:
            # The camera keeps the figure's joints in the picture too, but the floor stays under the
            # mesh: a joint below the mesh (a root on the origin, say) counts at the mesh's lowest height.
            joints = np.array(figure.positions, dtype=np.float64).reshape(frames, -1, 3)
            joints[..., 1] = np.maximum(joints[..., 1], bounds[:, None, 0, 1])
            points.append(joints)
        points = np.concatenate(points, axis=1)           # what the camera, floor and clip planes must see
        n = points.shape[1]
        super().__init__(points, np.full(n, -1), np.zeros((n, 3)), np.zeros(n), dataclasses.replace(options, root=0),
                         pin=pin)

    def _build(self):
        pyrender, view, options, skin = self._pyrender, self.view, self.options, self.skin
        self.vertices = v = np.zeros(skin.vertex_count, dtype=VERTEX)
        self._base = to_linear(np.asarray(MESH_COLOR) * skin.colors)                # (V, 3) linear light
        for part in self.textures:          # the image carries the colour: the clay tint is left out
            self._base[part.first:part.stop] = to_linear(skin.colors[part.first:part.stop])
        v["color"][:, 3] = 1.0
        self._lit = v["color"][:, :3]
        faces = skin.triangles.astype(np.uint32)
        self._shadow = None
        if options.ground and options.shadow:
            self._shadow = np.zeros(skin.vertex_count, dtype=VERTEX)
            self._shadow["position"][:, 1] = view.ground_y + shadow_lift(view)
            self._shadow["normal"] = (0.0, 1.0, 0.0)
            self._shadow["color"] = (*SHADOW_COLOR, 1.0)
        self._skinned = np.empty((skin.vertex_count, 3))
        self._update_mesh(0)
        # The shadow is the same triangles flattened. A closed mesh's triangles that face up already
        # cover its whole outline, so its shadow is drawn from above only, at half the cost; an open
        # mesh's are not enough (the upper half of a bent open tube leaves hairline cracks where it
        # bends), so its shadow is drawn from both sides, as the mesh itself is.
        material = _material(pyrender)
        material.doubleSided = self.two_sided
        textured = np.zeros(len(faces), bool)
        for part in self.textures:
            textured[part.corner:part.corner_stop] = True
        primitives, buffers = [], []
        if not textured.all():
            primitives.append(pyrender.Primitive(positions=v["position"], normals=v["normal"], color_0=v["color"],
                                                 indices=faces[~textured], material=material))
            buffers.append(v)
        self._parts = []
        for part in self.textures:
            primitive, buffer = self._textured_primitive(part, faces)
            primitives.append(primitive)
            buffers.append(buffer)
        if self._shadow is not None:
            w = self._shadow
            flat = _material(pyrender)
            flat.doubleSided = self.two_sided
            primitives.append(pyrender.Primitive(positions=w["position"], normals=w["normal"], color_0=w["color"],
                                                 indices=faces, material=flat))
            buffers.append(w)
        self._mesh = pyrender.Mesh(primitives)
        self.scene.add(self._mesh)
        before = set(self.scene.meshes)
        self._add_ground(1.0)
        self._ground_meshes = [m for m in self.scene.meshes if m not in before]
        self._uploads = [(primitive, b.view(np.float32).reshape(-1)) for primitive, b in zip(primitives, buffers)]
        self._vbos = None
        self._overlay = None if self._figure_input is None else _Overlay(self, *self._figure_input)

    def _textured_primitive(self, part: TexturedPart, faces: np.ndarray):
        """A part's primitive: its own vertex buffer (rewritten each frame from the skin's) and its texture,
        sampled bilinearly and repeating."""
        from OpenGL import GL

        pyrender = self._pyrender
        buffer = np.zeros(part.stop - part.first, dtype=TEXTURED_VERTEX)
        # pyrender puts the image's first row at t = 1 (it flips the rows for GL), so a UV's v, which runs
        # down from the top row, is t = 1 − v.
        buffer["uv"] = np.column_stack([part.uvs[:, 0], 1.0 - np.asarray(part.uvs[:, 1], dtype=np.float64)])
        self._parts.append((part, buffer))
        self._copy_part(part, buffer)
        sampler = pyrender.Sampler(magFilter=GL.GL_LINEAR, minFilter=GL.GL_LINEAR, wrapS=GL.GL_REPEAT,
                                   wrapT=GL.GL_REPEAT)
        material = _material(pyrender)
        material.doubleSided = self.two_sided
        material.baseColorTexture = unmipped_texture(pyrender, source=np.ascontiguousarray(part.image),
                                                     source_channels="RGBA", sampler=sampler)
        indices = (faces[part.corner:part.corner_stop] - part.first).astype(np.uint32)
        return pyrender.Primitive(positions=buffer["position"], normals=buffer["normal"], texcoord_0=buffer["uv"],
                                  color_0=buffer["color"], indices=indices, material=material), buffer

    def _copy_part(self, part: TexturedPart, buffer: np.ndarray):
        for field in ("position", "normal", "color"):
            buffer[field] = self.vertices[field][part.first:part.stop]

    def _update_mesh(self, frame: int):
        p = skin_vertices(self.skin, self.matrices[frame], out=self._skinned)
        n = self.skin.normals(p)
        self.vertices["position"] = p
        self.vertices["normal"] = n
        shade(n, self._base, self.view.light, out=self._lit)
        for part, buffer in getattr(self, "_parts", ()):
            self._copy_part(part, buffer)
        if self._shadow is not None:
            self._shadow["position"][:, 0::2] = p[:, 0::2]

    def _draw(self, frame: int):
        """Frame ``frame`` as GL drew it (the overlay included), and where its edges can be: the box of
        the points the camera fits (:meth:`FigureRenderer._edge_box`); :meth:`render` and :meth:`frames`
        smooth it as they do the stick figure's."""
        frame = self._check_frame(frame)
        self._update_mesh(frame)
        self._gl.platform.make_current()
        if self._vbos is not None:
            for vbo, (_, floats) in zip(self._vbos, self._uploads):
                _upload(vbo, floats)
        if self._overlay is not None:
            self._overlay.update(frame)
        self._place_camera(frame)
        pixels = self._gl.render(self.scene, self._static_meshes)
        if self._vbos is None:        # the first render put the primitives in the context
            self._vbos = [vertex_buffer(primitive, floats.nbytes, textured=primitive.texcoord_0 is not None)
                          for primitive, floats in self._uploads]
        if self._overlay is not None:
            self._overlay.draw_over(pixels)
        return pixels, (self._edge_box(frame) if self._smooth else None)


class _Overlay:
    """The stick figure drawn over the mesh: its own primitive in the same scene, hidden but in the
    second pass, whose pixels (everything not the key colour) replace the mesh picture's."""

    def __init__(self, owner: MeshRenderer, positions, parents, colors, radii):
        self.owner = owner
        pyrender, options = owner._pyrender, owner.options
        # The figure's own plan gives its joint sizes and sphere detail, as FigureRenderer would draw it.
        own = plan_view(Figure(positions, parents, colors, radii), options=dataclasses.replace(options, follow=False))
        fig = self.figure = StickFigure(positions, parents, to_linear(np.clip(colors, 0.0, 1.0)), own.radii,
                                        sphere_subdivisions=own.sphere_subdivisions,
                                        roll_reference=-owner.view.poses[0, :3, 2])
        v = fig.vertices
        light = owner.view.light
        lit = v["color"][:, :3]
        self._bone_base = lit[fig.bone_vertices].astype(np.float64)
        shade(v["normal"][fig.joint_vertices], lit[fig.joint_vertices].astype(np.float64), light,
              out=lit[fig.joint_vertices])
        self._bone_normals = v["normal"][fig.bone_vertices]
        self._bone_colors = lit[fig.bone_vertices]
        self._primitive = pyrender.Primitive(positions=v["position"], normals=v["normal"], color_0=v["color"],
                                             indices=fig.faces, material=_material(pyrender))
        self._mesh = pyrender.Mesh([self._primitive], is_visible=False)
        owner.scene.add(self._mesh)
        self._floats = v.view(np.float32).reshape(-1)
        self._vbo = None
        self._key = np.round(np.asarray(KEY_COLOR) * 255).astype(np.uint8)

    def update(self, frame: int):
        self.figure.update(frame)
        shade(self._bone_normals, self._bone_base, self.owner.view.light, out=self._bone_colors)
        if self._vbo is not None:
            _upload(self._vbo, self._floats)

    def draw_over(self, pixels: np.ndarray):
        owner = self.owner
        scene = owner.scene
        hidden = [owner._mesh, *owner._ground_meshes]
        background = scene.bg_color.copy()
        for mesh in hidden:
            mesh.is_visible = False
        self._mesh.is_visible = True
        scene.bg_color = (*KEY_COLOR, 1.0)
        try:
            figure = owner._gl.render(scene)
        finally:
            scene.bg_color = background
            self._mesh.is_visible = False
            for mesh in hidden:
                mesh.is_visible = True
        if self._vbo is None:
            self._vbo = vertex_buffer(self._primitive, self._floats.nbytes)
        # Channel by channel: np.any over a trailing axis of 3 is several times slower at these sizes.
        key = self._key
        mask = (figure[..., 0] != key[0]) | (figure[..., 1] != key[1]) | (figure[..., 2] != key[2])
        np.copyto(pixels, figure, where=mask[..., None])


def _upload(vbo: int, floats: np.ndarray):
    from OpenGL import GL
    GL.glBindBuffer(GL.GL_ARRAY_BUFFER, vbo)
    GL.glBufferSubData(GL.GL_ARRAY_BUFFER, 0, floats.nbytes, floats)
    GL.glBindBuffer(GL.GL_ARRAY_BUFFER, 0)
