"""Every reach into pyrender's and PyOpenGL's private names, in one module.

    pyrender / PyOpenGL internals ──the functions here──▶ platform (the GL context), drawlist (the replay),
                                                          base, stick and mesh (uploads, program counts)

pyrender and PyOpenGL are tools, not foundations this package owns. Where a
preview needs more than their public API (a shader-cache mend, a colour-only
read-back, a replayed forward pass, in-place vertex uploads), the touch is a
function here, named with what it relies on. :data:`CONTRACT` lists each
private name and what depends on it; :func:`broken_contract` checks them on
the installed versions (``tests/test_compat.py`` runs it on a real renderer),
and :func:`check_classes` runs its class-level half whenever pyrender is
loaded, so an upstream release that moves a name is one line naming it, not an
AttributeError deep in a frame.

Checked against pyrender2 0.2.2 with PyOpenGL 3.1.10 and 4.0.0 (the lock and
the newest allowed, ``./tasks test --latest``).
"""

from __future__ import annotations

import ctypes
import functools
import inspect
import sys
import types

import numpy as np

from preview.errors import RenderError

#: Versions every touch below was checked against.
CHECKED = "pyrender2 0.2.2 with PyOpenGL 3.1.10 and 4.0.0"

#: Each private name this module relies on: (owner, name, what relies on it). "Renderer" is
#: ``pyrender.Renderer``, "Texture" ``pyrender.Texture``; "texture module" and "shader_program module"
#: the modules defining Texture and ShaderProgramCache. Names in :data:`INSTANCE_NAMES` are set on
#: instances (a Renderer after a render, a Primitive or Texture once uploaded, the ShaderProgram a
#: primitive is drawn with, an initialised OSMesaPlatform); the others are attributes of the class
#: or module, checked whenever pyrender is loaded.
CONTRACT: tuple[tuple[str, str, str], ...] = (
    ("Renderer", "_configure_main_framebuffer", "the single-sampled framebuffer put in its place"),
    ("Renderer", "_read_main_framebuffer", "the colour-only read-back put in its place; the replay's read-back"),
    ("Renderer", "_delete_main_framebuffer", "freeing the single-sampled framebuffer"),
    ("Renderer", "_get_primitive_program", "the replay's program per primitive"),
    ("Renderer", "_get_camera_matrices", "the replay's view and projection"),
    ("Renderer", "_sorted_mesh_nodes", "the replay's drawing order"),
    ("Renderer", "_main_fb", "the single-sampled framebuffer (read-back, backdrop)"),
    ("Renderer", "_main_fb_ms", "the framebuffer pyrender draws into (replay, read-back)"),
    ("Renderer", "_main_cb", "the single-sampled framebuffer's colour buffer"),
    ("Renderer", "_main_cb_ms", "the multisampled colour buffer"),
    ("Renderer", "_main_db", "the single-sampled framebuffer's depth buffer"),
    ("Renderer", "_main_db_ms", "the multisampled depth buffer"),
    ("Renderer", "_main_fb_dims", "the framebuffer's size (read-back, backdrop)"),
    ("Renderer", "_program_cache", "counting the GL programs a renderer keeps"),
    ("ShaderProgram", "_program_id", "the replay's GL program names"),
    ("Primitive", "_vaid", "the replay's vertex arrays"),
    ("Primitive", "_buffers", "in-place vertex uploads (the first buffer holds the interleaved vertices)"),
    ("Texture", "_texid", "the replay's texture bindings"),
    ("Texture", "_add_to_context", "uploading the floor's texture without mipmaps"),
    ("texture module", "glGenerateMipmap", "uploading the floor's texture without mipmaps"),
    ("shader_program module", "OpenGL", "the shader-cache mend (ShaderProgramCache keys on "
                                        "OpenGL.contextdata.getContext())"),
    ("OSMesaPlatform", "_context", "telling that OSMesaCreateContextAttribs made no context"),
    ("EGLPlatform", "_egl_display", "releasing one EGL context while others on the device live"),
    ("EGLPlatform", "_egl_context", "releasing one EGL context while others on the device live"),
)
#: The names of :data:`CONTRACT` that only instances hold.
INSTANCE_NAMES = frozenset({"_main_fb", "_main_fb_ms", "_main_cb", "_main_cb_ms", "_main_db", "_main_db_ms",
                            "_main_fb_dims", "_program_cache", "_program_id", "_vaid", "_buffers", "_texid",
                            "_context", "_egl_display", "_egl_context"})


def _owners(pyrender) -> dict[str, object]:
    return {"Renderer": pyrender.Renderer, "Texture": pyrender.Texture,
            "texture module": sys.modules[pyrender.Texture.__module__],
            "shader_program module": pyrender.shader_program}


def _message(owner: str, name: str, why: str) -> str:
    return (f"pyrender/PyOpenGL changed: {owner} has no {name} any more, which {why} relies on "
            f"(checked against {CHECKED})")


def check_classes(pyrender: types.ModuleType) -> None:
    """The part of :data:`CONTRACT` that pyrender's classes and modules hold before any context:
    RenderError naming the first missing name (the installed release is not one this was checked
    against). Also that ShaderProgramCache still keys on ``OpenGL.contextdata.getContext``."""
    owners = _owners(pyrender)
    for owner, name, why in CONTRACT:
        holder = owners.get(owner)
        if holder is None or name in INSTANCE_NAMES:
            continue
        if not hasattr(holder, name):
            raise RenderError(_message(owner, name, why))
    source = inspect.getsource(pyrender.shader_program.ShaderProgramCache.get_program)
    if "OpenGL.contextdata.getContext()" not in source:
        raise RenderError(_message("ShaderProgramCache.get_program", "OpenGL.contextdata.getContext() key",
                                   "the shader-cache mend"))


def broken_contract(renderer, primitive, texture, platform=None) -> list[str]:
    """Every name of :data:`CONTRACT` missing on these objects (a ``pyrender.Renderer`` after a
    render, one of its scene's primitives and textures, uploaded, and optionally the pyrender
    platform of the context, OSMesa or EGL); one message each, naming the upstream change. Empty
    when all hold."""
    import pyrender
    from pyrender.constants import ProgramFlags

    try:
        program = renderer._get_primitive_program(primitive, pyrender.RenderFlags.FLAT, ProgramFlags.USE_MATERIAL)
    except AttributeError:      # reported below: the renderer's or the primitive's names
        program = None
    kind = type(platform).__name__ if platform is not None else None
    holders = {**_owners(pyrender), "Renderer": renderer, "Primitive": primitive, "Texture": texture,
               "ShaderProgram": program, kind: platform}
    problems = []
    for owner, name, why in CONTRACT:
        holder = holders.get(owner)
        if owner.endswith("Platform") and owner != kind:
            continue
        if holder is None or not hasattr(holder, name):
            problems.append(_message(owner, name, why))
    return problems


# --------------------------------------------------------------------------- error checks


def plain_error_checks() -> None:
    """Keep PyOpenGL's ``glGetError`` checks (its public ``OpenGL.ERROR_DEBUG_OUTPUT`` flag, read
    when its configuration is first imported; 3.1 has no such flag and always checks so).

    PyOpenGL 4.0 reads errors from a ``GL_KHR_debug`` callback by default: a Python function that
    the driver calls during a GL call. A Ctrl-C landing in it is printed and dropped by ctypes
    ("Exception ignored on calling ctypes callback function"), where it should stop the run, and
    the driver is put into synchronous debug output. Errors are raised the same either way.
    """
    import OpenGL
    if "OpenGL._configflags" not in sys.modules:
        OpenGL.ERROR_DEBUG_OUTPUT = False


# --------------------------------------------------------------------------- the shader cache


def context_key_is_stable(get_context) -> bool:
    """Whether two calls of ``get_context`` (PyOpenGL's ``contextdata.getContext``, a context
    current) give keys that find each other in a dict, as ShaderProgramCache needs.

    PyOpenGL 3.1.x under OSMesa returns a new ctypes pointer object on every call: equal hashes,
    unequal ``==``, so every lookup misses and every primitive of every frame compiles and keeps a
    new program (memory grows by megabytes a frame). PyOpenGL 4.0's pointers compare equal; EGL
    has always returned an int.
    """
    first, second = get_context(), get_context()
    return {(first,): True}.get((second,), False)


def _context_key(original):
    def key():
        ctx = original()
        if isinstance(ctx, int):
            return ctx
        return ctypes.cast(ctx, ctypes.c_void_p).value   # same context, same integer
    key.stable_context_key = True
    return key


def shader_cache_mended(pyrender: types.ModuleType) -> bool:
    """Whether :func:`mend_shader_cache` has been applied to this pyrender."""
    current = getattr(getattr(pyrender.shader_program.OpenGL, "contextdata", None), "getContext", None)
    return getattr(current, "stable_context_key", False)


def mend_shader_cache(pyrender: types.ModuleType) -> bool:
    """Make pyrender's shader-program cache hit again where PyOpenGL's context key misses (see
    :func:`context_key_is_stable`); a GL context must be current. Idempotent; True when the mend
    is (now) in place, False where the key was stable and nothing was touched.

    Relies on ``pyrender.shader_program`` reaching ``getContext`` through its module-level name
    ``OpenGL`` and nothing else: that name is replaced by a namespace holding only a
    ``contextdata.getContext`` that returns the context's integer address.
    """
    if shader_cache_mended(pyrender):
        return True
    import OpenGL.contextdata
    if context_key_is_stable(OpenGL.contextdata.getContext):
        return False
    pyrender.shader_program.OpenGL = types.SimpleNamespace(
        contextdata=types.SimpleNamespace(getContext=_context_key(OpenGL.contextdata.getContext)))
    return True


def program_count(renderer) -> int:
    """Number of GL programs a ``pyrender.Renderer`` has compiled and keeps (``_program_cache``'s dict)."""
    return len(renderer._program_cache._program_cache)


def primitive_program(renderer, primitive, flags, program_flags) -> int:
    """The GL name of the program ``renderer`` draws ``primitive`` with under ``flags``: what
    ``Renderer._forward_pass`` looks up (``_get_primitive_program``), as a number (``_program_id``)."""
    return int(renderer._get_primitive_program(primitive, flags, program_flags)._program_id)


def camera_matrices(renderer, scene):
    """View and projection matrices of ``scene``'s main camera as pyrender's pass computes them."""
    return renderer._get_camera_matrices(scene)


def sorted_mesh_nodes(renderer, scene) -> list:
    """``scene``'s mesh nodes in the order pyrender's pass draws them."""
    return list(renderer._sorted_mesh_nodes(scene))


def texture_id(texture) -> int:
    """The GL name of an uploaded ``pyrender.Texture``."""
    return int(texture._texid)


def vertex_array(primitive) -> int:
    """The GL vertex array object of an uploaded ``pyrender.Primitive``."""
    return int(primitive._vaid)


def vertex_buffer(primitive, nbytes: int, *, textured: bool = False) -> int:
    """The GL name of ``primitive``'s interleaved vertex buffer, checked against what we write.

    pyrender (0.1.45 and pyrender2) puts a primitive's positions, normals, (``textured``) texture
    coordinates and colours, interleaved in that order, in its first buffer object (``_buffers[0]``);
    if that ever changes this fails loudly instead of drawing garbage.
    """
    from OpenGL import GL
    from pyrender.constants import BufFlags
    expected = BufFlags.POSITION | BufFlags.NORMAL | BufFlags.COLOR_0 | (BufFlags.TEXCOORD_0 if textured else 0)
    buffers = getattr(primitive, "_buffers", None)
    if primitive.buf_flags != expected or not buffers:
        raise RenderError("this pyrender lays out vertex buffers differently; cannot update them in place")
    vbo = int(buffers[0])
    GL.glBindBuffer(GL.GL_ARRAY_BUFFER, vbo)
    size = int(GL.glGetBufferParameteriv(GL.GL_ARRAY_BUFFER, GL.GL_BUFFER_SIZE))
    GL.glBindBuffer(GL.GL_ARRAY_BUFFER, 0)
    if size != nbytes:
        raise RenderError(f"pyrender's vertex buffer is {size} bytes, expected {nbytes}; cannot update it in place")
    return vbo


def egl_release(platform, *, terminate: bool) -> None:
    """pyrender's ``EGLPlatform.delete_context``, with ``eglTerminate`` only when ``terminate``:
    every context on a device shares its display, and terminating it while another renderer's
    context lives breaks that one's next ``eglMakeCurrent``. Relies on the platform's
    ``_egl_display`` and ``_egl_context``."""
    from OpenGL.EGL import eglDestroyContext, eglTerminate
    display = platform._egl_display
    if display is None:
        return
    if platform._egl_context is not None:
        eglDestroyContext(display, platform._egl_context)
        platform._egl_context = None
    if terminate:
        eglTerminate(display)
    platform._egl_display = None


def osmesa_has_context(platform) -> bool:
    """Whether pyrender's OSMesaPlatform got a context from ``init_context`` (its ``_context``)."""
    return bool(platform._context)


# --------------------------------------------------------------------------- textures


def unmipped_texture(pyrender, **kwargs):
    """A ``pyrender.Texture`` (same arguments) uploaded without mipmaps, for a sampler that never
    reads them (``minFilter`` GL_LINEAR or GL_NEAREST; refused otherwise).

    pyrender's upload (``Texture._add_to_context``) always calls ``glGenerateMipmap``: under
    llvmpipe about 65 ms of CPU for the floor's texture, in every renderer a command or a test
    makes, for levels a linear sampler never reads. The texture with its base level alone samples
    the same: the pictures are identical. Relies on the texture module calling its module-level
    name ``glGenerateMipmap``, which is made a no-op during the upload.
    """
    from OpenGL import GL

    sampler = kwargs.get("sampler")
    if sampler is None or sampler.minFilter not in (GL.GL_LINEAR, GL.GL_NEAREST):
        raise ValueError("an unmipped texture needs a sampler that reads no mipmaps")
    return _unmipped_class(pyrender)(**kwargs)


@functools.cache
def _unmipped_class(pyrender):
    module = sys.modules[pyrender.Texture.__module__]

    class UnmippedTexture(pyrender.Texture):
        def _add_to_context(self):
            # pyrender's upload, with the one name it calls for mipmaps made a no-op meanwhile
            # (GL calls are made from this thread only, so nothing else sees the swap).
            generate = module.glGenerateMipmap
            module.glGenerateMipmap = _no_mipmaps
            try:
                super()._add_to_context()
            finally:
                module.glGenerateMipmap = generate

    return UnmippedTexture


def _no_mipmaps(target) -> None:
    pass


# --------------------------------------------------------------------------- the framebuffer


def fit_renderer(renderer, pixels: np.ndarray, *, multisample: bool) -> None:
    """Replace two methods of this one ``pyrender.Renderer`` instance (pyrender itself is
    untouched): without ``multisample`` the framebuffer it makes (``_configure_main_framebuffer``)
    is single-sampled, at about half the cost of a frame; the read-back
    (``_read_main_framebuffer``) reads colour only, into ``pixels`` (H, W, 3) uint8."""
    if not multisample:
        renderer._configure_main_framebuffer = types.MethodType(_single_sampled_framebuffer, renderer)
    renderer._read_main_framebuffer = types.MethodType(_color_reader(pixels, multisample), renderer)


def draw_framebuffer(renderer) -> int:
    """The framebuffer pyrender's pass draws into (multisampled unless :func:`fit_renderer` made it single)."""
    return renderer._main_fb_ms


def single_sampled(renderer) -> bool:
    """Whether the framebuffer drawn into is the single-sampled one read back."""
    return renderer._main_fb_ms == renderer._main_fb


def framebuffer_size(renderer) -> tuple[int, int]:
    """(width, height) of the framebuffer, in pixels."""
    width, height = renderer._main_fb_dims
    return int(width), int(height)


def read_back(renderer, scene, flags) -> np.ndarray:
    """The picture pyrender's pass ends with: its read-back (colour only, after :func:`fit_renderer`)."""
    return renderer._read_main_framebuffer(scene, flags)


def _single_sampled_framebuffer(self):
    """Stands in for ``pyrender.Renderer._configure_main_framebuffer``: one single-sampled
    framebuffer, which is also the one pyrender draws into (``_main_fb_ms``). Its
    ``_delete_main_framebuffer`` frees it as it is."""
    from OpenGL import GL
    size = (self.viewport_width, self.viewport_height)
    if self._main_fb is not None and self._main_fb_dims == size:
        return
    self._delete_main_framebuffer()
    color, depth = GL.glGenRenderbuffers(2)
    GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, color)
    GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, GL.GL_RGBA, *size)
    GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, depth)
    GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, GL.GL_DEPTH_COMPONENT24, *size)
    framebuffer = GL.glGenFramebuffers(1)
    GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, framebuffer)
    GL.glFramebufferRenderbuffer(GL.GL_DRAW_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0, GL.GL_RENDERBUFFER, color)
    GL.glFramebufferRenderbuffer(GL.GL_DRAW_FRAMEBUFFER, GL.GL_DEPTH_ATTACHMENT, GL.GL_RENDERBUFFER, depth)
    self._main_fb = self._main_fb_ms = framebuffer
    self._main_cb = self._main_cb_ms = color
    self._main_db = self._main_db_ms = depth
    self._main_fb_dims = size


def _color_reader(out: np.ndarray, multisample: bool):
    """Stands in for ``pyrender.Renderer._read_main_framebuffer``, reading colour only.

    pyrender's version also resolves and reads the depth buffer and converts it to metres with
    numpy; a preview needs colour only. Reads into ``out`` (H, W, 3) uint8 and returns a flipped
    copy (GL's first row is the bottom one).
    """
    from OpenGL import GL

    def read(self, scene, flags):
        width, height = self._main_fb_dims
        if multisample:
            GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, self._main_fb_ms)
            GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, self._main_fb)
            GL.glBlitFramebuffer(0, 0, width, height, 0, 0, width, height, GL.GL_COLOR_BUFFER_BIT, GL.GL_LINEAR)
        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, self._main_fb)
        GL.glPixelStorei(GL.GL_PACK_ALIGNMENT, 1)   # rows of odd widths are not padded to 4 bytes
        GL.glReadPixels(0, 0, width, height, GL.GL_RGB, GL.GL_UNSIGNED_BYTE, out)
        return out[::-1].copy()

    return read
