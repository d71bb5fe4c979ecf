"""Render a stick figure to pixels, headless (OSMesa or EGL, through pyrender).

    world positions (F, B, 3) ──FigureRenderer.render(frame)──▶ pixels (H, W, 3) uint8

The only package that touches GL, one module per step:

    points to frame + RenderOptions (view.options) ──view.plan.frame_points──▶ View ──base.Renderer, a frame
        loop over layers──▶ pixels. Layers: stick.StickLayer, mesh.SkinnedMesh, base.Floor, mesh.Overlay (a
        layer drawn over the rest); renderers: stick.FigureRenderer (figure, floor), mesh.MeshRenderer (mesh,
        floor, figure over it); platform: load_pyrender, loaded_backend, the GL context; compat: every touch
        of pyrender's and PyOpenGL's private names; drawlist: the replayed pass; antialias, labels: pixels
        after drawing; motion: a motion (or a model's) rendered, for the CLI and library users

pyrender, and with it PyOpenGL, is imported lazily by :func:`~preview.render.platform.load_pyrender`,
because ``PYOPENGL_PLATFORM`` has to be set before the first import of OpenGL
and the backend is an option of the call. This package's ``__init__`` imports nothing.

How a frame is drawn (:class:`FigureRenderer`, the fast path):

* the whole figure (joints, bones, shadow) is one pyrender primitive and the
  ground another. A frame rewrites the figure's vertex buffer in place with
  ``glBufferSubData`` from :class:`preview.view.figure.StickFigure`'s preallocated
  vertex array: no GL object is made after the first frame, and what pyrender
  does per frame is per primitive, so it does not grow with the bone count;
* lighting (one directional key light from the camera side plus ambient) is
  computed per vertex in numpy and drawn with pyrender's flat shader. On
  llvmpipe pyrender's PBR fragment shader costs about 25 ms a frame at 480²
  once a floor covers half the picture; per-vertex Lambert is exact on the
  flat-shaded bones and floor and looks the same on joints a few pixels wide;
* only the colour buffer is read back (pyrender also reads depth and converts
  it to metres on the CPU);
* after a scene's first frame, pyrender's pass is replayed
  (:class:`~preview.render.drawlist.DrawList`): the same uniforms, state and
  draws, looked up once, only what changed set again — 4 wrapped GL calls a
  frame instead of about 60, the same pixels;
* one GL context, one renderer, one scene for all frames.

The straightforward way (one scene node per joint and per bone, node poses
set each frame, pyrender's lights and its stock offscreen renderer) is
``bench/node_renderer.py``: the benchmark's baseline and a cross-check of the
fast path's pictures.

Where PyOpenGL's context key misses pyrender's shader-program cache (3.1.x
under OSMesa), :func:`preview.render.compat.mend_shader_cache` mends it when a
context is made; without it memory grows without bound.
"""
