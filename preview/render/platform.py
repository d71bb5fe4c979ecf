"""GL platform loading and the pyrender patches: the only module that decides which GL a process gets.

    backend name ──PLATFORMS[name]──▶ Platform ──load_pyrender──▶ pyrender ──_Context──▶ offscreen GL context

pyrender, and with it PyOpenGL, is imported lazily by :func:`load_pyrender`,
because ``PYOPENGL_PLATFORM`` has to be set before the first import of OpenGL
and the backend is an option of the call. Each backend is a :class:`Platform`
(as pyrender's own ``platforms/`` package has one class per backend): what
system libraries it loads, what installs them, how its pyrender module is
imported and how an offscreen context is made; :data:`PLATFORMS` holds one
per name in :data:`BACKENDS`.

:func:`apply_shader_cache_fix` patches pyrender once when rendering starts;
without it memory grows without bound under OSMesa. :class:`_Context` replaces
two methods of its one ``pyrender.Renderer`` (a single-sampled framebuffer,
colour-only read-back), and :func:`_vertex_buffer` checks the buffer layout
that in-place vertex updates rely on.
"""

from __future__ import annotations

import ctypes
import functools
import os
import sys
import types

import numpy as np

from ..errors import RenderError
from .drawlist import DrawList


class Platform:
    """One GL backend, as the renderers need it. A subclass provides:

    ``name``: the ``PYOPENGL_PLATFORM`` value and :attr:`RenderOptions.backend` name;
    ``libraries``: the shared libraries it loads, by PyOpenGL's short names
    (``libNAME.so*``), a tuple of alternatives per library;
    ``install_hint``: what a Debian/Ubuntu system installs to get them;
    :meth:`import_modules`: import pyrender's module for it (raising ImportError,
    OSError, AttributeError or RuntimeError when it cannot);
    :meth:`offscreen`: a pyrender platform object for a ``width`` × ``height``
    offscreen context, not yet initialised;
    :meth:`check_context`: raise if ``init_context`` left no usable context.
    """

    name: str = ""
    libraries: tuple[tuple[str, ...], ...] = ()
    install_hint: str = ""

    def import_modules(self) -> None:
        raise NotImplementedError

    def offscreen(self, width: int, height: int):
        raise NotImplementedError

    def check_context(self, platform) -> None:
        """Nothing to check by default."""


class OSMesa(Platform):
    """Mesa's off-screen renderer (software, llvmpipe): no display, no GPU."""

    name = "osmesa"
    libraries = (("OSMesa",),)
    install_hint = "apt-get install libosmesa6"

    def import_modules(self) -> None:
        import pyrender.platforms.osmesa  # noqa: F401
        from OpenGL import osmesa
        osmesa.OSMesaCreateContextAttribs  # noqa: B018  (PyOpenGL < 3.1.9 lacks it)

    def offscreen(self, width: int, height: int):
        from pyrender.platforms.osmesa import OSMesaPlatform
        return OSMesaPlatform(width, height)

    def check_context(self, platform) -> None:
        if not platform._context:
            raise RuntimeError("OSMesaCreateContextAttribs returned no context")


class EGL(Platform):
    """EGL on a device (``EGL_DEVICE_ID``, default 0): a GPU, or Mesa's llvmpipe.

    GL's entry points come from glvnd's libOpenGL, or libGL if that is missing.
    The install hint names the glvnd loader, Mesa's EGL vendor library, the
    llvmpipe driver, and the GL dispatch library.
    """

    name = "egl"
    libraries = (("EGL",), ("OpenGL", "GL"))
    install_hint = "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0"

    def import_modules(self) -> None:
        import pyrender.platforms.egl  # noqa: F401  (loads libEGL)

    def offscreen(self, width: int, height: int):
        from pyrender.platforms import egl
        device = egl.get_device_by_index(int(os.environ.get("EGL_DEVICE_ID", "0")))
        return egl.EGLPlatform(width, height, device=device)


#: Each backend by name.
PLATFORMS: dict[str, Platform] = {p.name: p for p in (OSMesa(), EGL())}
BACKENDS = tuple(PLATFORMS)
#: What a Debian/Ubuntu system needs for each backend.
INSTALL_HINT = {name: p.install_hint for name, p in PLATFORMS.items()}
#: The shared libraries each backend loads, by PyOpenGL's short names (libNAME.so*).
LIBRARIES = {name: p.libraries for name, p in PLATFORMS.items()}

# --------------------------------------------------------------------------- loading


def _active_platform() -> str | None:
    """Which platform PyOpenGL has loaded in this process (``"osmesa"``, ``"egl"``, ...), None if not yet."""
    platform = sys.modules.get("OpenGL.platform")
    if platform is None or getattr(platform, "PLATFORM", None) is None:
        return None
    return type(platform.PLATFORM).__module__.rsplit(".", 1)[-1]    # "OpenGL.platform.osmesa" -> "osmesa"


def load_pyrender(backend: str = "osmesa") -> types.ModuleType:
    """Import pyrender for ``backend`` and return it, with :func:`apply_shader_cache_fix` applied.

    PyOpenGL picks its platform once per process, from ``PYOPENGL_PLATFORM``
    at its first import. So: an already-set variable is kept if it names this
    backend and overridden otherwise (the option is what the caller asked
    for); if PyOpenGL is already loaded for another platform, the process
    cannot switch and this raises RenderError. A missing system library also
    raises RenderError, with the package to install.
    """
    if backend not in BACKENDS:
        raise RenderError(f"unknown backend {backend!r}, expected one of {', '.join(BACKENDS)}")
    active = _active_platform()
    if active is not None and active != backend:
        raise RenderError(f"OpenGL is already loaded for {active} in this process; "
                          f"the {backend} backend needs a new process")
    if os.environ.get("PYOPENGL_PLATFORM") != backend:
        os.environ["PYOPENGL_PLATFORM"] = backend
    _probe_libraries(backend)
    try:
        import pyrender
        PLATFORMS[backend].import_modules()
    except (ImportError, OSError, AttributeError, RuntimeError) as exc:
        raise _library_error(backend, exc) from None
    apply_shader_cache_fix(pyrender)
    return pyrender

def _probe_libraries(backend: str) -> None:
    """Load ``backend``'s libraries the way PyOpenGL will, so a missing one is
    reported as such and not as whatever PyOpenGL trips over next."""
    from OpenGL.platform import ctypesloader  # OpenGL.platform reads PYOPENGL_PLATFORM now
    for alternatives in LIBRARIES[backend]:
        found = False
        for name in alternatives:
            try:
                # On Linux PyOpenGL's loader returns None when no libNAME.so* loads.
                found = ctypesloader.loadLibrary(ctypes.cdll, name, mode=ctypes.RTLD_GLOBAL) is not None
            except OSError:
                found = False
            if found:
                break
        if not found:
            names = " or ".join(f"lib{name}.so" for name in alternatives)
            raise RenderError(f"cannot load {names}; install it: {INSTALL_HINT[backend]}")


def _library_error(backend: str, exc: BaseException) -> RenderError:
    text = " ".join(str(a) for a in getattr(exc, "args", ()) if a).replace("\n", " ") or type(exc).__name__
    if "OSMesaCreateContextAttribs" in text:
        return RenderError(f"PyOpenGL is too old for OSMesa ({text}); PyOpenGL >= 3.1.9 is needed")
    return RenderError(f"cannot load OpenGL for {backend} ({text}); install: {INSTALL_HINT[backend]}")


def _context_key(original):
    def key():
        ctx = original()
        if isinstance(ctx, int):
            return ctx
        return ctypes.cast(ctx, ctypes.c_void_p).value   # same context, same integer
    key.stable_context_key = True
    return key


def apply_shader_cache_fix(pyrender: types.ModuleType) -> None:
    """Make pyrender's shader-program cache hit again under OSMesa. Idempotent.

    ``pyrender.shader_program.ShaderProgramCache.get_program`` keys its cache
    on ``OpenGL.contextdata.getContext()``. Under OSMesa, PyOpenGL returns a
    new ctypes pointer object for the same context on every call (equal hash,
    unequal ``==``), so every lookup misses and every primitive of every
    frame compiles and keeps a new GL program: memory grows by megabytes per
    frame. The fix hands that module a ``getContext`` that returns the
    context's integer address instead (EGL already returns an int), by
    replacing the module's ``OpenGL`` name with a namespace holding only that
    function; ``getContext`` is the only thing the module reaches through it.
    """
    module = pyrender.shader_program
    current = getattr(getattr(module.OpenGL, "contextdata", None), "getContext", None)
    if getattr(current, "stable_context_key", False):
        return
    import OpenGL.contextdata
    module.OpenGL = types.SimpleNamespace(
        contextdata=types.SimpleNamespace(getContext=_context_key(OpenGL.contextdata.getContext)))


def unmipped_texture(pyrender, **kwargs):
    """A ``pyrender.Texture`` (same arguments) uploaded without mipmaps, for a sampler that never
    reads them (``minFilter`` GL_LINEAR or GL_NEAREST; refused otherwise).

    pyrender's upload always calls ``glGenerateMipmap``: under llvmpipe about 65 ms of CPU for
    the floor's texture, in every renderer a command or a test makes (measured over the test
    suite: 252 uploads, 20.7 s of CPU), for levels a linear sampler never reads. The texture
    with its base level alone samples the same: the pictures are identical.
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


def program_count(renderer) -> int:
    """Number of GL programs a ``pyrender.Renderer`` has compiled and keeps."""
    return len(renderer._program_cache._program_cache)


# --------------------------------------------------------------------------- GL context


def _gl_failure(backend: str, exc: BaseException) -> RenderError:
    return RenderError(f"cannot create a {backend} GL context ({type(exc).__name__}: {exc}); "
                       f"check the drivers: {INSTALL_HINT[backend]}")


class _Context:
    """One GL context (OSMesa or EGL) and one pyrender Renderer drawing into it.

    Always draws into an offscreen framebuffer (EGL has no other), which
    pyrender makes 4× multisampled; with ``multisample=False`` a
    single-sampled one is made instead, at about half the cost of a frame.
    """

    def __init__(self, pyrender, backend: str, width: int, height: int, *, multisample: bool):
        self.pyrender = pyrender
        self.renderer = None
        try:
            self.platform = PLATFORMS[backend].offscreen(width, height)
            self.platform.init_context()
            PLATFORMS[backend].check_context(self.platform)
            self.platform.make_current()
            self.renderer = pyrender.Renderer(width, height)
        except Exception as exc:  # noqa: BLE001  (any failure here means: no usable GL)
            raise _gl_failure(backend, exc) from None
        self.flags = pyrender.RenderFlags.FLAT | pyrender.RenderFlags.OFFSCREEN
        # Two methods of this one Renderer instance are replaced (pyrender itself is
        # untouched): the framebuffer it makes, and how it reads it back.
        pixels = np.empty((height, width, 3), dtype=np.uint8)
        renderer = self.renderer
        if not multisample:
            renderer._configure_main_framebuffer = types.MethodType(_single_sampled_framebuffer, renderer)
        renderer._read_main_framebuffer = types.MethodType(_color_reader(pixels, multisample), renderer)
        self._draw_list = None

    def render(self, scene, static=()) -> np.ndarray:
        """Draw ``scene``; the (H, W, 3) uint8 picture, top row first, a new array.

        The first frame of a scene (and the first after its meshes change) is
        pyrender's own pass, which uploads and compiles; later ones replay it
        (:class:`preview.render.drawlist.DrawList`), the same picture.
        ``static``: the scene's meshes that never change (the floor), which a
        camera that stands still draws once (the list's backdrop).
        """
        self.platform.make_current()
        if self._draw_list is not None and self._draw_list.matches(scene):
            return self._draw_list.draw(scene)
        pixels = self.renderer.render(scene, self.flags)
        if self._draw_list is not None:
            self._draw_list.delete()
        self._draw_list = DrawList(self.renderer, scene, self.flags, static)
        return pixels

    def close(self):
        if self.renderer is not None:
            self.platform.make_current()
            if self._draw_list is not None:
                self._draw_list.delete()
            self.renderer.delete()
            self.platform.delete_context()
            self.renderer = None


def _single_sampled_framebuffer(self):
    """Stands in for ``pyrender.Renderer._configure_main_framebuffer``: one
    single-sampled framebuffer, which is also the one pyrender draws into
    (``_main_fb_ms``). Its ``_delete_main_framebuffer`` frees it as it is."""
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

    pyrender's version also resolves and reads the depth buffer and converts
    it to metres with numpy; a preview needs colour only. Reads into ``out``
    (H, W, 3) uint8 and returns a flipped copy (GL's first row is the bottom one).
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

def _vertex_buffer(primitive, nbytes: int) -> int:
    """The GL name of ``primitive``'s interleaved vertex buffer, checked against what we write.

    pyrender (0.1.45 and pyrender2) puts a primitive's positions, normals and
    colours, interleaved, in its first buffer object; if that ever changes this
    fails loudly instead of drawing garbage.
    """
    from OpenGL import GL
    from pyrender.constants import BufFlags
    expected = BufFlags.POSITION | BufFlags.NORMAL | BufFlags.COLOR_0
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
