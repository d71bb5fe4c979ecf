"""The frame loop: one GL context, one scene, and the layers drawn in it, frame by frame.

    View (planned from what is framed) + layers ──Renderer.render(frame)──▶ pictures (H, W, 3) uint8

A renderer is its view and its :class:`Layer` s. The view is planned before
any GL work from the points the pictures must frame
(:func:`preview.view.plan.frame_points`, or :func:`~preview.view.plan.plan_view`
for a figure's joints), whatever draws them: bad input is a RenderError with no
context made. Then :class:`Renderer` makes the context and the scene (background,
camera, key light), asks its subclass for the layers (:meth:`Renderer._layers`:
:class:`preview.render.stick.FigureRenderer` a stick figure and the floor,
:class:`preview.render.mesh.MeshRenderer` a skinned mesh, the floor and the figure
drawn over it), and draws frame 0, so that uploads and shader compilation happen
before the first real frame; any failure on the way closes what was made.

A frame (:meth:`Renderer._draw`): every layer writes the frame's vertices
into its arrays (numpy), then, the context current, into its GL buffers; the
camera moves if it follows; the scene is drawn in one pass (the static
layers' meshes, the floor, drawn once while the camera stands still); then
every layer sees the picture (the first pass made its buffers; an overlay draws
a pass of its own over it). The framed points may be a
:class:`~preview.view.figure.JointSource`, read one chunk of frames at a time
(``self.positions[frame]`` is a :class:`~preview.view.figure.JointFrames`
then), so a renderer holds O(F) numbers of a long motion, not its joints.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Sequence
from typing import Protocol

import numpy as np

from preview.errors import RenderError
from preview.render.antialias import smooth_edges, smooth_frames
from preview.render.compat import program_count, unmipped_texture, vertex_buffer
from preview.render.platform import GLContext, load_pyrender
from preview.view import camera as cam
from preview.view.figure import frames_of, points_shape
from preview.view.options import RenderOptions, antialias_mode
from preview.view.plan import AMBIENT, KEY_LIGHT, View, key_light_axes, pinned_view, to_linear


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


class Layer(Protocol):
    """One thing the frames draw, in a :class:`Renderer`'s scene: a stick figure, a skinned mesh, the
    floor, a figure drawn over the rest. Made with the scene (and whatever else it needs) by
    :meth:`Renderer._layers`; the renderer calls the three methods once a frame, in order."""

    #: The pyrender meshes it added to the scene.
    meshes: Sequence
    #: Whether they look the same in every frame (the floor): a camera that stands still draws them once.
    static: bool

    def update(self, frame: int) -> None:
        """Write frame ``frame``'s vertices and colours into the layer's arrays (numpy, no GL)."""

    def upload(self) -> None:
        """Send them to their GL buffers (the context is current; before the first pass, nothing)."""

    def drawn(self, pixels: np.ndarray) -> None:
        """The scene's pass drew ``pixels`` (H, W, 3) uint8, the context still current: find the
        buffers the first pass made, or draw a pass of the layer's own over the picture."""


class VertexBuffers:
    """Primitives whose vertex arrays a frame rewrites in place, and the GL buffers that hold them.

    ``arrays``: (primitive, its interleaved vertex array) pairs, the array laid
    out as pyrender uploads it (:data:`preview.view.figure.VERTEX`, or with
    texture coordinates). pyrender makes the buffers in the first pass; from
    then on :meth:`upload` rewrites them with ``glBufferSubData``: no GL
    object is made after the first frame.
    """

    def __init__(self, arrays):
        self._floats = [(primitive, array.view(np.float32).reshape(-1)) for primitive, array in arrays]
        self._vbos: list[int] | None = None

    def upload(self) -> None:
        if self._vbos is None:
            return
        from OpenGL import GL
        for vbo, (_, floats) in zip(self._vbos, self._floats):
            GL.glBindBuffer(GL.GL_ARRAY_BUFFER, vbo)
            GL.glBufferSubData(GL.GL_ARRAY_BUFFER, 0, floats.nbytes, floats)
            GL.glBindBuffer(GL.GL_ARRAY_BUFFER, 0)

    def found(self) -> None:
        """After a pass has drawn the primitives: look their buffers up (once)."""
        if self._vbos is None:
            self._vbos = [vertex_buffer(primitive, floats.nbytes, textured=primitive.texcoord_0 is not None)
                             for primitive, floats in self._floats]


class Floor:
    """The floor, a static layer: the view's checker (its texture's colours times ``gain``, linear
    light) and the plain floor beyond it to the horizon, in display colours or, with ``linear``,
    linear ones times ``gain``. No mesh when the view has no ground."""

    static = True

    def __init__(self, pyrender, scene, view: View, gain: float = 1.0, *, linear: bool = False):
        self.meshes: tuple = ()
        ground = view.ground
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
        if view.horizon is not None:
            ring, faces = view.horizon
            ring = ring.copy()
            if linear:
                ring["color"][:, :3] = to_linear(ring["color"][:, :3]) * gain
            primitives.append(_primitive(pyrender, ring, faces))
        mesh = pyrender.Mesh(primitives)
        scene.add(mesh)
        self.meshes = (mesh,)

    def update(self, frame: int) -> None:
        pass

    def upload(self) -> None:
        pass

    def drawn(self, pixels: np.ndarray) -> None:
        pass


class Renderer:
    """Pictures of one planned view, frame by frame: one GL context, one scene and its :class:`Layer` s.

    ``fitted_view``: the :class:`~preview.view.plan.View` planned for
    ``points``, the (F, N, 3) world points it frames (or a
    :class:`~preview.view.figure.JointSource`), which stay the renderer's
    ``positions`` (where the edges of a frame can be, for smoothing). ``pin``:
    a view recorded before (:func:`preview.view.plan.view_record`), drawn under
    instead of the fitted one. A subclass plans the view and gives
    :meth:`_layers`; use as a context manager, or call :meth:`close`.
    """

    #: Whether frames are smoothed in numpy after GL drew them (``antialias="fxaa"``).
    _smooth = False

    def __init__(self, fitted_view: View, points, options: RenderOptions, *, pin: dict | None = None):
        self.options = options
        self.fitted_view = fitted_view
        self.view = fitted_view if pin is None else pinned_view(fitted_view, pin, options)
        self.positions = frames_of(points)          # positions[frame] -> (N, 3)
        self.frame_count = points_shape(points)[0]
        self.layers: list[Layer] = []
        self._closed = True
        self._static_meshes: list = []     # what never moves (the floor): drawn once while the camera stands
        self._pyrender = load_pyrender(options.backend)
        self._start()
        self._closed = False
        try:
            self.scene, self._camera_node = _scene(self._pyrender, self.view, options)
            self.layers = self._layers()
            self._static_meshes = [mesh for layer in self.layers if layer.static for mesh in layer.meshes]
            self.render(0)  # uploads everything and compiles the programs now, not in the first frame
        except BaseException:
            self.close()
            raise

    def _start(self):
        """Make the GL context (pyrender is loaded, the scene not made yet) and the pyrender
        ``Renderer`` drawing into it, ``self._gl_renderer`` (:attr:`program_count` reads it)."""
        options, view = self.options, self.view
        mode = antialias_mode(options.antialias)
        self._gl = GLContext(self._pyrender, options.backend, view.width, view.height, multisample=mode == "msaa")
        self._smooth = mode == "fxaa"
        self._gl_renderer = self._gl.renderer

    def _stop(self):
        """Free the context; called once, by :meth:`close`."""
        self._gl.close()

    def _layers(self) -> list[Layer]:
        """Add what is drawn to ``self.scene`` (camera and key light are in it already), as layers."""
        raise NotImplementedError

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

    def render(self, frame: int) -> np.ndarray:
        """Picture of frame ``frame``: (H, W, 3) uint8, top row first."""
        pixels, box = self._draw(frame)
        return smooth_edges(pixels, box, out=pixels) if self._smooth else pixels    # a new array each frame

    def frames(self, indices: Iterable[int] | None = None) -> Iterator[np.ndarray]:
        """Pictures (H, W, 3) uint8 of ``indices`` (default: every frame, in order); the same
        pictures as :meth:`render`, with each frame's smoothing done while the next is drawn."""
        if not self._smooth:
            for frame in range(self.frame_count) if indices is None else indices:
                yield self.render(frame)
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
        for layer in self.layers:
            layer.update(frame)
        self._gl.platform.make_current()
        for layer in self.layers:
            layer.upload()
        self._place_camera(frame)
        pixels = self._gl.render(self.scene, self._static_meshes)
        for layer in self.layers:
            layer.drawn(pixels)
        return pixels, (self._edge_box(frame) if self._smooth else None)

    def _edge_box(self, frame: int):
        """Where frame ``frame`` can have hard edges: around the framed points (as large as the view
        draws them) and their shadow."""
        view = self.view
        points = self.positions[frame]
        if view.ground_y is not None and self.options.shadow:
            shadow = points.copy()
            shadow[:, 1] = view.ground_y
            points = np.concatenate([points, shadow])
        pose = view.poses[frame if len(view.poses) > 1 else 0]
        return cam.screen_box(points, pose, yfov=view.yfov, size=(view.width, view.height),
                              pad=float(view.radii.max(initial=0.0)), margin=4)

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
