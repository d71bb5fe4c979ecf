"""The stick-figure renderer, the fast path: one primitive for the figure, rewritten in place per frame.

    Figure (world positions (F, B, 3) or joint chunks) ──FigureRenderer.render(frame)──▶ pixels (H, W, 3) uint8

:class:`StickLayer` is the figure as a layer (:class:`preview.render.base.Layer`),
what :class:`FigureRenderer` draws over the floor and :class:`preview.render.mesh.MeshRenderer`
draws over a mesh. See :mod:`preview.render` for how a frame is drawn and why.
"""

from __future__ import annotations

import numpy as np

from preview.render.base import Floor, Renderer, VertexBuffers, _primitive
from preview.view.figure import StickFigure, as_figure
from preview.view.options import RenderOptions
from preview.view.plan import SHADOW_COLOR, plan_view, shade, shadow_lift, to_linear


class StickLayer:
    """A stick figure (joints, bones and any shadow of :class:`~preview.view.figure.StickFigure`) as one
    primitive in ``scene``, its vertex array rewritten each frame and lit in numpy towards ``light`` (3,):
    the joints once (they do not turn), the bones every frame from their base colours; the shadow is
    unlit. ``visible``: whether the scene's own pass draws it."""

    static = False

    def __init__(self, pyrender, scene, figure: StickFigure, light: np.ndarray, *, visible: bool = True):
        self.figure = figure
        self.light = light
        v = figure.vertices
        lit = v["color"][:, :3]
        self._bone_base = lit[figure.bone_vertices].astype(np.float64)
        shade(v["normal"][figure.joint_vertices], lit[figure.joint_vertices].astype(np.float64), light,
              out=lit[figure.joint_vertices])
        self._bone_normals = v["normal"][figure.bone_vertices]
        self._bone_colors = lit[figure.bone_vertices]
        self._shade_bones()
        self.primitive = _primitive(pyrender, v, figure.faces)
        self.mesh = pyrender.Mesh([self.primitive], is_visible=visible)
        scene.add(self.mesh)
        self.meshes = (self.mesh,)
        self._vertex_buffers = VertexBuffers([(self.primitive, v)])    # what goes to GL; shares memory with v

    def _shade_bones(self):
        shade(self._bone_normals, self._bone_base, self.light, out=self._bone_colors)

    def update(self, frame: int) -> None:
        self.figure.update(frame)
        self._shade_bones()

    def upload(self) -> None:
        self._vertex_buffers.upload()

    def drawn(self, pixels: np.ndarray) -> None:
        self._vertex_buffers.found()        # the first pass put the primitive in the context


class FigureRenderer(Renderer):
    """Renders one motion's stick figure frame by frame, with one GL context and one scene.

    ``FigureRenderer(figure, options=…)`` with a :class:`~preview.view.figure.Figure`, or
    ``FigureRenderer(positions, parents, colors, radii, options)``:
    ``positions``: (F, B, 3) world joint positions, metres, Y up (or a
    :class:`~preview.view.figure.JointSource`, read a chunk at a time). ``parents``:
    (B,) int, -1 for roots, parents before children. ``colors``: (B, 3) in
    0..1 per bone (joint b and the bone from its parent to b). ``radii``:
    (B,) joint radii in metres, NaN for the default (scaled to the figure).
    ``options``: :class:`RenderOptions`. ``summary``: the figure's
    :func:`~preview.view.plan.view_summary` for these options, if made already;
    ``pin``: a recorded view to draw under (:class:`~preview.render.base.Renderer`).

    Raises RenderError before any GL work for bad sizes or input, and when no
    GL context can be made. Use as a context manager, or call :meth:`close`.
    """

    def __init__(self, positions, parents=None, colors=None, radii=None, options: RenderOptions | None = None, *,
                 summary=None, pin: dict | None = None):
        options = options if options is not None else RenderOptions()
        figure = as_figure(positions, parents, colors, radii)
        fitted = plan_view(figure, options=options, summary=summary)   # bad input refused before any GL
        self.parents = np.asarray(figure.parents, dtype=np.int64)
        self.colors = np.clip(np.asarray(figure.colors, dtype=np.float64).reshape(len(self.parents), 3), 0.0, 1.0)
        super().__init__(fitted, figure.positions, options, pin=pin)

    def _layers(self):
        pyrender, view, options = self._pyrender, self.view, self.options
        shadow_y = view.ground_y + shadow_lift(view) if (options.ground and options.shadow) else None
        self.figure = StickFigure(self.positions, self.parents, to_linear(self.colors), view.radii,
                                  sphere_subdivisions=view.sphere_subdivisions,
                                  roll_reference=-view.poses[0, :3, 2], shadow_y=shadow_y,
                                  shadow_color=SHADOW_COLOR)
        return [StickLayer(pyrender, self.scene, self.figure, view.light),
                Floor(pyrender, self.scene, view)]       # the flat shader shows the texture's colours as they are
