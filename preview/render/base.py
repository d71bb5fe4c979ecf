"""The renderer base class: input checks, view, scene, frame loop, context manager.

    Figure (positions (F, B, 3) or joint chunks, parents, colours, radii) + RenderOptions
          ──Renderer──▶ pictures (H, W, 3) uint8

What a subclass provides (:class:`_Renderer` calls them in this order):

* ``_start()``: make the GL context (after pyrender is loaded, before the
  scene exists) and set ``self._gl_renderer`` to the ``pyrender.Renderer``
  drawing into it (:attr:`_Renderer.program_count` reads it);
* ``_build()``: add what is drawn to ``self.scene`` (camera and key light are
  already in it; :meth:`_Renderer._add_ground` adds the floor and lists it
  in ``self._static_meshes``, which ``render`` hands to the context: what a
  camera that stands still draws once);
* ``render(frame)``: the picture of one frame, (H, W, 3) uint8, top row
  first, a new array; it starts with :meth:`_Renderer._check_frame` and
  places a moving camera with :meth:`_Renderer._place_camera`; ``frames()``
  may be overridden to overlap work between frames (the stick figure's does);
* ``_stop()``: free the context; called once, by :meth:`_Renderer.close`.

The figure comes as a :class:`~preview.view.figure.Figure` (or its four arrays);
its positions may be a :class:`~preview.view.figure.JointSource`, read one chunk
of frames at a time (``self.positions[frame]`` is a
:class:`~preview.view.figure.JointFrames` then), so a renderer holds O(F) numbers
of a long motion, not its joints. The constructor plans the view before any GL work (bad input is a
RenderError with no context made), then starts, builds and draws frame 0 so
that uploads and shader compilation happen before the first real frame; any
failure on the way closes what was made.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator

import numpy as np

from preview.errors import RenderError
from preview.render.compat import program_count, unmipped_texture
from preview.render.platform import load_pyrender
from preview.view.figure import as_figure, frames_of
from preview.view.options import RenderOptions
from preview.view.plan import AMBIENT, KEY_LIGHT, View, key_light_axes, pinned_view, plan_view, to_linear


def _material(pyrender):
    # Vertex colours carry the colour; the material only has to pass them through
    # (and, for NodeRenderer's PBR shader, be a rough dielectric: no metal, little gloss).
    return pyrender.MetallicRoughnessMaterial(baseColorFactor=(1.0, 1.0, 1.0, 1.0), metallicFactor=0.0,
                                              roughnessFactor=0.9)


def _primitive(pyrender, vertices, faces):
    """A pyrender primitive over a VERTEX array (positions, normals, colours) and its triangles."""
    return pyrender.Primitive(positions=vertices["position"], normals=vertices["normal"],
                              color_0=vertices["color"], indices=faces, material=_material(pyrender))


def _scene(pyrender, view: View, options: RenderOptions):
    """Scene with background, camera and lights; returns (scene, camera node).

    The lights only matter to :class:`NodeRenderer`, which lets pyrender's PBR
    shader light each pixel; their strengths are chosen so that it matches
    :func:`shade` (the shader divides diffuse light by pi and keeps 96 % of it).
    """
    bg = tuple(float(c) for c in options.background) + (1.0,)
    scene = pyrender.Scene(bg_color=bg, ambient_light=np.full(3, AMBIENT))
    camera = pyrender.PerspectiveCamera(yfov=view.yfov, aspectRatio=view.width / view.height,
                                        znear=view.znear, zfar=view.zfar)
    camera_node = scene.add(camera, pose=view.poses[0])
    light_pose = np.eye(4)
    light_pose[:3, :3] = key_light_axes(options.azimuth, options.elevation)
    scene.add(pyrender.DirectionalLight(color=np.ones(3), intensity=KEY_LIGHT * math.pi / 0.96), pose=light_pose)
    return scene, camera_node


class _Renderer:
    """What both renderers share: input checks, view, scene, frame loop, context manager."""

    def __init__(self, positions, parents=None, colors=None, radii=None, options: RenderOptions | None = None, *,
                 summary=None, pin: dict | None = None):
        self.options = options = options if options is not None else RenderOptions()
        figure = as_figure(positions, parents, colors, radii)
        # Refuses bad input before any GL; ``summary``: the figure's reductions if made already.
        self.fitted_view = plan_view(figure, options=options, summary=summary)
        # ``pin``: a view recorded before (view.view_record), drawn under instead of the fitted one.
        self.view = self.fitted_view if pin is None else pinned_view(self.fitted_view, pin, options)
        self.positions = frames_of(figure.positions)         # positions[frame] -> (B, 3)
        self.parents = np.asarray(figure.parents, dtype=np.int64)
        self.colors = np.clip(np.asarray(figure.colors, dtype=np.float64).reshape(len(self.parents), 3), 0.0, 1.0)
        self.frame_count = figure.frame_count
        self._closed = True
        self._static_meshes: list = []     # what never moves (the floor): drawn once while the camera stands
        self._pyrender = load_pyrender(options.backend)
        self._start()
        self._closed = False
        try:
            self.scene, self._camera_node = _scene(self._pyrender, self.view, options)
            self._build()
            self.render(0)  # uploads everything and compiles the programs now, not in the first frame
        except BaseException:
            self.close()
            raise

    @property
    def program_count(self) -> int:
        """GL programs compiled so far; constant after the first frame."""
        return program_count(self._gl_renderer)

    def _check_frame(self, frame: int) -> int:
        if self._closed:
            raise RenderError("the renderer is closed")
        frame = int(frame)
        if not 0 <= frame < self.frame_count:
            raise IndexError(f"frame {frame} out of range 0..{self.frame_count - 1}")
        return frame

    def _place_camera(self, frame: int):
        if len(self.view.poses) > 1:
            self.scene.set_pose(self._camera_node, self.view.poses[frame])

    def _add_ground(self, gain: float, linear: bool = False):
        """Add the floor, its texture's colours multiplied by ``gain`` (linear light), and the
        plain floor beyond it, in display colours or, with ``linear``, linear ones times ``gain``."""
        ground, pyrender = self.view.ground, self._pyrender
        if ground is None:
            return
        # Bilinear without mipmaps: trilinear filtering costs llvmpipe about 2 ms a frame at
        # 480 x 480 and changes little at these sizes. The texture (2 x 2 tiles) repeats.
        from OpenGL import GL
        sampler = pyrender.Sampler(magFilter=GL.GL_LINEAR, minFilter=GL.GL_LINEAR)
        texture = unmipped_texture(pyrender, source=ground.texture, source_channels="RGB", sampler=sampler)
        material = _material(pyrender)
        material.baseColorTexture = texture
        rgba = np.ones((4, 4))
        rgba[:, :3] = gain
        v = ground.vertices
        primitive = pyrender.Primitive(positions=v["position"], normals=v["normal"], texcoord_0=ground.uv,
                                       color_0=rgba, indices=ground.faces, material=material)
        primitives = [primitive]
        if self.view.horizon is not None:
            ring, faces = self.view.horizon
            ring = ring.copy()
            if linear:
                ring["color"][:, :3] = to_linear(ring["color"][:, :3]) * gain
            primitives.append(_primitive(pyrender, ring, faces))
        mesh = pyrender.Mesh(primitives)
        self.scene.add(mesh)
        self._static_meshes.append(mesh)

    def frames(self, indices: Iterable[int] | None = None) -> Iterator[np.ndarray]:
        """Pictures (H, W, 3) uint8 of ``indices`` (default: every frame, in order)."""
        for frame in range(self.frame_count) if indices is None else indices:
            yield self.render(frame)

    def close(self):
        """Free the GL context. Safe to call more than once."""
        if not self._closed:
            self._closed = True
            self._stop()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001  (interpreter shutdown: GL may be gone already)
            pass
