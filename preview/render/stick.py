"""The stick-figure renderer, the fast path: one primitive for the figure, rewritten in place per frame.

    Figure (world positions (F, B, 3) or joint chunks) ──FigureRenderer.render(frame)──▶ pixels (H, W, 3) uint8

See :mod:`preview.render` for how a frame is drawn and why.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator

import numpy as np

from preview.render.antialias import smooth_edges, smooth_frames
from preview.render.base import _primitive, _Renderer
from preview.render.compat import vertex_buffer
from preview.render.platform import GLContext
from preview.view import camera as cam
from preview.view.figure import StickFigure
from preview.view.options import antialias_mode
from preview.view.plan import SHADOW_COLOR, shade, shadow_lift, to_linear


class FigureRenderer(_Renderer):
    """Renders one motion's stick figure frame by frame, with one GL context and one scene.

    ``FigureRenderer(figure, options=…)`` with a :class:`~preview.view.figure.Figure`, or
    ``FigureRenderer(positions, parents, colors, radii, options)``:
    ``positions``: (F, B, 3) world joint positions, metres, Y up (or a
    :class:`~preview.view.figure.JointSource`, read a chunk at a time). ``parents``:
    (B,) int, -1 for roots, parents before children. ``colors``: (B, 3) in
    0..1 per bone (joint b and the bone from its parent to b). ``radii``:
    (B,) joint radii in metres, NaN for the default (scaled to the figure).
    ``options``: :class:`RenderOptions`.

    Raises RenderError before any GL work for bad sizes or input, and when no
    GL context can be made. Use as a context manager, or call :meth:`close`.
    """

    def _start(self):
        options, view = self.options, self.view
        mode = antialias_mode(options.antialias)
        self._gl = GLContext(self._pyrender, options.backend, view.width, view.height, multisample=mode == "msaa")
        self._smooth = mode == "fxaa"
        self._gl_renderer = self._gl.renderer

    def _stop(self):
        self._gl.close()

    def _build(self):
        pyrender, view, options = self._pyrender, self.view, self.options
        shadow_y = view.ground_y + shadow_lift(view) if (options.ground and options.shadow) else None
        fig = self.figure = StickFigure(self.positions, self.parents, to_linear(self.colors), view.radii,
                                        sphere_subdivisions=view.sphere_subdivisions,
                                        roll_reference=-view.poses[0, :3, 2], shadow_y=shadow_y,
                                        shadow_color=SHADOW_COLOR)
        v = fig.vertices
        # Colours of what does not turn (joints; the shadow is unlit) are final now;
        # the bones' are lit again every frame from their base colours.
        lit = v["color"][:, :3]
        self._bone_base = lit[fig.bone_vertices].astype(np.float64)
        shade(v["normal"][fig.joint_vertices], lit[fig.joint_vertices].astype(np.float64), view.light,
              out=lit[fig.joint_vertices])
        self._bone_normals = v["normal"][fig.bone_vertices]
        self._bone_colors = lit[fig.bone_vertices]
        self._shade_bones()
        self._primitive = _primitive(pyrender, v, fig.faces)
        self.scene.add(pyrender.Mesh([self._primitive]))
        self._add_ground(1.0)        # the flat shader shows the texture's colours as they are
        self._vbo = None
        self._vertex_floats = v.view(np.float32).reshape(-1)      # what goes to GL; shares memory with v

    def _shade_bones(self):
        shade(self._bone_normals, self._bone_base, self.view.light, out=self._bone_colors)

    def render(self, frame: int) -> np.ndarray:
        """Picture of frame ``frame``: (H, W, 3) uint8, top row first."""
        pixels, box = self._draw(frame)
        return smooth_edges(pixels, box, out=pixels) if self._smooth else pixels    # a new array each frame

    def frames(self, indices: Iterable[int] | None = None) -> Iterator[np.ndarray]:
        """Pictures (H, W, 3) uint8 of ``indices`` (default: every frame, in order); the same
        pictures as :meth:`render`, with each frame's smoothing done while the next is drawn."""
        if not self._smooth:
            yield from super().frames(indices)
            return
        yield from smooth_frames(self.drawn(indices))

    def drawn(self, indices: Iterable[int] | None = None) -> Iterator[tuple[np.ndarray, tuple | None]]:
        """Pictures of ``indices`` (default: every frame, in order) as GL drew them, each with the box
        its edges can be in, for :func:`smooth_edges` to smooth elsewhere (:mod:`preview.output.process`);
        the box is None when this renderer does not smooth. Each picture is a new array."""
        for frame in range(self.frame_count) if indices is None else indices:
            yield self._draw(frame)

    def _draw(self, frame: int):
        """Frame ``frame`` as GL drew it, and where its edges can be: ((H, W, 3) uint8, box or None)."""
        frame = self._check_frame(frame)
        self.figure.update(frame)
        self._shade_bones()
        self._gl.platform.make_current()
        if self._vbo is not None:
            from OpenGL import GL
            GL.glBindBuffer(GL.GL_ARRAY_BUFFER, self._vbo)
            GL.glBufferSubData(GL.GL_ARRAY_BUFFER, 0, self._vertex_floats.nbytes, self._vertex_floats)
            GL.glBindBuffer(GL.GL_ARRAY_BUFFER, 0)
        self._place_camera(frame)
        pixels = self._gl.render(self.scene, self._static_meshes)
        if self._vbo is None:        # the first render put the primitive in the context
            self._vbo = vertex_buffer(self._primitive, self._vertex_floats.nbytes)
        return pixels, (self._edge_box(frame) if self._smooth else None)

    def _edge_box(self, frame: int):
        """Where frame ``frame`` can have hard edges: around the figure's joints and their shadow."""
        view = self.view
        points = self.positions[frame]
        if view.ground_y is not None and self.options.shadow:
            shadow = points.copy()
            shadow[:, 1] = view.ground_y
            points = np.concatenate([points, shadow])
        pose = view.poses[frame if len(view.poses) > 1 else 0]
        return cam.screen_box(points, pose, yfov=view.yfov, size=(view.width, view.height),
                              pad=float(view.radii.max(initial=0.0)), margin=4)
