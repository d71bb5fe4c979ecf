"""GL platform loading and the GL context: the only module that decides which GL a process gets.

    backend name ──PLATFORMS[name]──▶ Platform ──load_pyrender──▶ pyrender ──GLContext──▶ offscreen GL context

pyrender, and with it PyOpenGL, is imported lazily by :func:`load_pyrender`,
because ``PYOPENGL_PLATFORM`` has to be set before the first import of OpenGL
and the backend is an option of the call. Each backend is a :class:`Platform`
(as pyrender's own ``platforms/`` package has one class per backend): what
system libraries it loads, what installs them, how its pyrender module is
imported and how an offscreen context is made; :data:`PLATFORMS` holds one
per name in :data:`BACKENDS`.

The backend a process loaded is recorded by :func:`load_pyrender` as it loads
it (:func:`loaded_backend`), not inferred from PyOpenGL's classes: PyOpenGL 4
serves EGL and GLX from one class. Whatever reaches into pyrender's or
PyOpenGL's private names lives in :mod:`preview.render.compat`.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
import types

import numpy as np

from preview.errors import RenderError
from preview.render import compat
from preview.render.drawlist import DrawList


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
    :meth:`check_context`: raise if ``init_context`` left no usable context;
    :meth:`release`: free a context made by :meth:`offscreen` (pyrender's ``delete_context`` by default).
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

    def release(self, platform) -> None:
        platform.delete_context()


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
        if not compat.osmesa_has_context(platform):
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
        self.live += 1
        return egl.EGLPlatform(width, height, device=device)

    #: Contexts made by :meth:`offscreen` and not yet released: they share the device's display.
    live = 0

    def release(self, platform) -> None:
        """Destroy the context; terminate the display only with the last one (pyrender's
        ``delete_context`` terminates it at once, and with it every other context on the device)."""
        self.live -= 1
        compat.egl_release(platform, terminate=self.live == 0)


#: Each backend by name.
PLATFORMS: dict[str, Platform] = {p.name: p for p in (OSMesa(), EGL())}
BACKENDS = tuple(PLATFORMS)
#: What a Debian/Ubuntu system needs for each backend.
INSTALL_HINT = {name: p.install_hint for name, p in PLATFORMS.items()}
#: The shared libraries each backend loads, by PyOpenGL's short names (libNAME.so*).
LIBRARIES = {name: p.libraries for name, p in PLATFORMS.items()}

# --------------------------------------------------------------------------- loading


class _Loaded:
    """What :func:`load_pyrender` loaded in this process (a forked child inherits it)."""

    #: The backend, None before the first load.
    backend: str | None = None


_LOADED = _Loaded()


def loaded_backend() -> str | None:
    """Which backend PyOpenGL has loaded in this process (``"osmesa"``, ``"egl"``, ...), None if not yet.

    :func:`load_pyrender` records the one it loads. Where OpenGL was imported before it, by
    something else, PyOpenGL's own record answers: the platform plugin it matched and loaded
    (``OpenGL.plugins.PlatformPlugin``, whose ``name`` is the key it matched: ``"egl"`` for
    ``PYOPENGL_PLATFORM=egl`` on 3.1 and 4.0 alike, though 4.0 serves it from its ``linux`` class).
    """
    if _LOADED.backend is not None:
        return _LOADED.backend
    if "OpenGL.platform" not in sys.modules:
        return None
    from OpenGL.plugins import PlatformPlugin
    names = [plugin.name for plugin in PlatformPlugin.all() if plugin.loaded]
    return names[0] if names else "unknown"


def load_pyrender(backend: str = "osmesa") -> types.ModuleType:
    """Import pyrender for ``backend`` and return it.

    PyOpenGL picks its platform once per process, from ``PYOPENGL_PLATFORM``
    at its first import. So: an already-set variable is kept if it names this
    backend and overridden otherwise (the option is what the caller asked
    for); if PyOpenGL is already loaded for another platform, the process
    cannot switch and this raises RenderError. A missing system library also
    raises RenderError, with the package to install, and so does a pyrender
    that lacks a name :mod:`preview.render.compat` relies on.
    """
    if backend not in BACKENDS:
        raise RenderError(f"unknown backend {backend!r}, expected one of {', '.join(BACKENDS)}")
    active = loaded_backend()
    if active is not None and active != backend:
        raise RenderError(f"OpenGL is already loaded for {active} in this process; "
                          f"the {backend} backend needs a new process")
    if os.environ.get("PYOPENGL_PLATFORM") != backend:
        os.environ["PYOPENGL_PLATFORM"] = backend
    compat.plain_error_checks()
    _probe_libraries(backend)
    _LOADED.backend = backend     # OpenGL.platform is loaded now, for this backend
    try:
        import pyrender
        PLATFORMS[backend].import_modules()
    except (ImportError, OSError, AttributeError, RuntimeError) as exc:
        raise _library_error(backend, exc) from None
    compat.check_classes(pyrender)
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


# --------------------------------------------------------------------------- GL context


def gl_failure(backend: str, exc: BaseException) -> RenderError:
    return RenderError(f"cannot create a {backend} GL context ({type(exc).__name__}: {exc}); "
                       f"check the drivers: {INSTALL_HINT[backend]}")


class GLContext:
    """One GL context (OSMesa or EGL) and one pyrender Renderer drawing into it.

    Always draws into an offscreen framebuffer (EGL has no other), which
    pyrender makes 4× multisampled; with ``multisample=False`` a
    single-sampled one is made instead, at about half the cost of a frame.
    """

    def __init__(self, pyrender, backend: str, width: int, height: int, *, multisample: bool):
        self.pyrender = pyrender
        self.backend = backend
        self.renderer = self.platform = None
        try:
            self.platform = PLATFORMS[backend].offscreen(width, height)
            self.platform.init_context()
            PLATFORMS[backend].check_context(self.platform)
            self.platform.make_current()
            self.renderer = pyrender.Renderer(width, height)
        except Exception as exc:  # noqa: BLE001  (any failure here means: no usable GL)
            if self.platform is not None:
                with contextlib.suppress(Exception):     # what was made of it, if anything
                    PLATFORMS[backend].release(self.platform)
            raise gl_failure(backend, exc) from None
        self.flags = pyrender.RenderFlags.FLAT | pyrender.RenderFlags.OFFSCREEN
        # With this context current: where PyOpenGL's context key misses, pyrender's program cache
        # is mended before its first lookup (memory would grow by megabytes a frame).
        self.mended_shader_cache = compat.mend_shader_cache(pyrender)
        compat.fit_renderer(self.renderer, np.empty((height, width, 3), dtype=np.uint8), multisample=multisample)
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
            PLATFORMS[self.backend].release(self.platform)
            self.renderer = None
