"""A library import has no process-wide side effects: importing preview and every module of it, and
encoding an MP4 and a WebP through ffmpeg, replaces nothing in any other module (imageio-ffmpeg's
``subprocess`` stays the real one: the ffmpeg process is ours); and no module of preview keeps
state through ``global`` (a cache is a ``functools.cache`` on a function)."""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys

import pytest

from conftest import ROOT

#: Run in a fresh interpreter. "learn": import every module of preview and print what else that
#: imported. "check": import those first (and pyrender, for the osmesa platform), note every name of
#: every module and of every class they define, import every module of preview, encode, note again,
#: and print what changed.
PROBE = r"""
import importlib, json, pkgutil, sys, types

def every_module():
    import preview
    for found in pkgutil.walk_packages(preview.__path__, "preview."):
        importlib.import_module(found.name)

if sys.argv[1] == "learn":
    before = set(sys.modules)
    every_module()
    print(json.dumps([n for n in sys.modules if n not in before and not n.startswith("preview")]))
    sys.exit()

for name in [*json.loads(sys.argv[2]), "pyrender", "imageio_ffmpeg._io"]:
    try:
        importlib.import_module(name)
    except ImportError:
        pass                                   # a module of a C extension's own making

def names():
    seen = {}
    for name, module in list(sys.modules.items()):
        if name.startswith("preview") or name in ("__main__", "__mp_main__") or \
                not isinstance(module, types.ModuleType):
            continue
        values = dict(vars(module))
        seen[name] = {k: v for k, v in values.items() if not isinstance(v, types.ModuleType)}
        for k, v in values.items():
            if isinstance(v, type) and v.__module__ == name:
                seen[f"{name}.{k}"] = dict(vars(v))
    return seen

def home(value):
    # Where a value comes from: a function's or class's module, else its type's.
    found = getattr(value, "__module__", None) if isinstance(value, (type, types.FunctionType)) else None
    return (found or type(value).__module__ or "").split(".")[0]

def changed(before, after):
    # A name taken away, or bound to a value from another package: a patch. A library's own lazy
    # state (tempfile's name sequence, concurrent.futures' executors) comes from itself or is plain data.
    found = []
    for owner, old in before.items():
        new = after.get(owner, {})
        for key in set(old) | set(new):
            if key in old and key not in new:
                found.append(f"{owner}.{key} (gone)")
            elif (key not in old or new[key] is not old[key]) and home(new[key]) not in (owner.split(".")[0],
                                                                                          "builtins"):
                found.append(f"{owner}.{key} = {new[key]!r:.80} (from {home(new[key])})")
    return sorted(found)

import subprocess
import imageio_ffmpeg._io
import numpy as np

before = names()
every_module()
imported = names()
from preview.output.registry import open_writer, write_frames
frames = [np.full((32, 32, 3), 40 * i, np.uint8) for i in range(4)]
for kind in ("mp4", "webp"):
    write_frames(frames, open_writer(f"{sys.argv[3]}/a.{kind}", kind, fps=30, loop=True), background=False)
encoded = names()
print(json.dumps({"import": changed(before, imported), "encode": changed(imported, encoded),
                  "real subprocess": imageio_ffmpeg._io.subprocess is subprocess}))
"""


def probe(*args: str) -> str:
    env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
    env["PYOPENGL_PLATFORM"] = "osmesa"      # pyrender imported before preview: the platform it needs
    proc = subprocess.run([sys.executable, "-c", PROBE, *args], capture_output=True, text=True, cwd=ROOT,
                          env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.strip().splitlines()[-1]


@pytest.mark.slow            # two fresh interpreters, each importing every module
def test_importing_every_module_and_encoding_patch_no_other_module(tmp_path):
    learned = probe("learn")
    result = json.loads(probe("check", learned, str(tmp_path)))
    assert result["import"] == [], f"importing preview's modules changed: {result['import']}"
    assert result["encode"] == [], f"encoding an MP4 and a WebP changed: {result['encode']}"
    assert result["real subprocess"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.mp4", "a.webp"]


def test_no_module_keeps_state_through_global():
    found = [f"{path.relative_to(ROOT)}:{node.lineno}: global {', '.join(node.names)}"
             for path in sorted((ROOT / "preview").rglob("*.py"))
             for node in ast.walk(ast.parse(path.read_text("utf-8"))) if isinstance(node, ast.Global)]
    assert not found, "module state kept through global (a cache is a functools.cache):\n" + "\n".join(found)
