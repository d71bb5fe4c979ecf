"""Which GL implementation draws the pictures, so that golden sets can say what made them.

    backend ──gl_info──▶ {"vendor", "renderer", "version", "mesa"} ──renderer_key──▶ a folder name ("llvmpipe")

Two renderers do not draw the same pixels: llvmpipe and a GPU driver shade
and rasterize differently, and the differences are far beyond what a check
absorbs. ``check --update`` records :func:`gl_info` in ``golden.json``
(``"renderer"``); a check on another renderer says so in its verdict
(:func:`renderer_note`); with ``--golden-per-renderer`` each renderer keeps
its own set in a subfolder named by :func:`renderer_key`
(:func:`renderer_golden_dir`).
"""

from __future__ import annotations

import functools
import os
import re

from preview.errors import PreviewError


def parse_gl_strings(vendor: str, renderer: str, version: str) -> dict:
    """The record kept in golden.json: the three GL strings and the Mesa version in GL_VERSION (or None).

    ``"4.5 (Compatibility Profile) Mesa 22.3.6"`` → ``"mesa": "22.3.6"``.
    """
    mesa = re.search(r"\bMesa (\d+(?:\.\d+)*(?:[-~.]\w+)*)", version)
    return {"vendor": vendor, "renderer": renderer, "version": version, "mesa": mesa.group(1) if mesa else None}


def gl_info(backend: str = "osmesa") -> dict:
    """GL_VENDOR, GL_RENDERER, GL_VERSION of ``backend`` on this machine (and the Mesa version), once per process.

    A 16×16 context is made and dropped for the question; RenderError when
    no context can be made (as rendering would raise), asked again next time.
    """
    return dict(_asked(backend))


@functools.cache
def _asked(backend: str) -> dict:
    from preview.render.platform import GLContext, load_pyrender

    pyrender = load_pyrender(backend)
    context = GLContext(pyrender, backend, 16, 16, multisample=False)
    try:
        from OpenGL import GL

        context.platform.make_current()
        strings = [GL.glGetString(name) for name in (GL.GL_VENDOR, GL.GL_RENDERER, GL.GL_VERSION)]
    finally:
        context.close()
    return parse_gl_strings(*(s.decode("utf-8", "replace") if s else "" for s in strings))


def renderer_key(info: dict) -> str:
    """A folder name for a renderer: GL_RENDERER without its parenthesised details, lower case, dashed.

    ``"llvmpipe (LLVM 15.0.6, 256 bits)"`` → ``"llvmpipe"``; ``"NVIDIA H100 80GB HBM3/PCIe/SSE2"`` →
    ``"nvidia-h100-80gb-hbm3-pcie-sse2"``. The LLVM and Mesa versions are left out on purpose: their
    small differences are what a check's tolerance absorbs.
    """
    name = re.sub(r"\([^)]*\)", " ", str(info.get("renderer") or "unknown"))
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-") or "unknown"


def renderer_note(golden: dict | None, current: dict) -> str | None:
    """A sentence when the golden set was made by another renderer (or Mesa version); None when the same
    or when the set does not say."""
    if not isinstance(golden, dict):
        return None
    if renderer_key(golden) != renderer_key(current) or golden.get("vendor") != current.get("vendor"):
        return (f"the golden set was made by another renderer ({golden.get('vendor')}: {golden.get('renderer')}; "
                f"this check ran on {current['vendor']}: {current['renderer']}); differences may come from the "
                "renderer: keep a set per renderer (--golden-per-renderer)")
    if golden.get("version") != current.get("version"):
        return (f"the golden set was made with {golden.get('version')}, this check with {current['version']} "
                f"({current['renderer']})")
    return None


def renderer_golden_dir(root: str, backend: str | None = None) -> str:
    """The golden set under ``root`` for this machine's renderer: ``root/<renderer_key>``.

    ``backend``: the backend an ``--update`` renders with. For a check
    (``None``), each subfolder's own backend (from its golden.json) is asked
    for its renderer, and the subfolder of the matching name is the set;
    GoldenError names the sets there are when none matches.
    """
    from preview.checks.golden import GOLDEN_FILE, GoldenError, load_meta

    if backend is not None:
        return os.path.join(root, renderer_key(gl_info(backend)))
    found = []
    for name in sorted(os.listdir(root)) if os.path.isdir(root) else []:
        if not os.path.isfile(os.path.join(root, name, GOLDEN_FILE)):
            continue
        meta = load_meta(os.path.join(root, name))
        found.append(name)
        try:
            if renderer_key(gl_info(meta["render"].get("backend", "osmesa"))) == name:
                return os.path.join(root, name)
        except PreviewError:
            continue    # that backend cannot run here, so that set is not this machine's
    here = renderer_key(gl_info("osmesa"))
    sets = ", ".join(found) if found else "none"
    plain = " (this folder is itself a golden set: leave out --golden-per-renderer to check it)" \
        if os.path.isfile(os.path.join(root, GOLDEN_FILE)) else ""
    raise GoldenError(f"no golden set for this machine's renderer ({here}) here; sets for: {sets} "
                      f"(create one with --update --golden-per-renderer){plain}", file=root)
