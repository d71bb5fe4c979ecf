"""Golden frame sets: the expected pictures of a motion and the settings that made them.

A golden directory holds ``golden.json`` and one PNG per frame::

    {"format": 1,
     "motion": "wolf_trot.mot", "skeleton": "wolf.json",
     "render": {"size": [160, 160], "azimuth": 0.0, "elevation": 15.0, "distance": null,
                "zoom": 1.0, "follow": false, "ground": true, "backend": "osmesa",
                "horizon": true, "antialias": "fxaa"},
     "frames": [{"time": 0.0, "file": "frame_0000.png", "joints": [[x, y, z], ...]}, ...],
     "bones": ["pelvis", ...], "skeleton_sha256": "…",
     "view": {"camera": {"follow": false, "positions": [[x, y, z]], ...}, "light": [...],
              "joints": {"radii": [...], ...}, "ground": {"height": ..., ...}},
     "renderer": {"vendor": "Mesa/X.org", "renderer": "llvmpipe (LLVM 15.0.6, 256 bits)",
                  "version": "4.5 (Core Profile) Mesa 22.3.6", "mesa": "22.3.6"}}

``render`` and each frame's ``time`` (motion frame, fractions allowed) are
what a check renders with, so a check cannot silently use other settings.
``view`` is the view the frames were drawn under (camera, light, joint
radii, floor: :func:`preview.view.plan.view_record`); a check draws under
it, so a changed bone changes only the pixels around it. ``bones`` and each
frame's ``joints`` let a check name the bones that moved; sets without them
(older ones) are still read.
"""

from __future__ import annotations

import contextlib
import difflib
import functools
import importlib.resources
import json
import math
import os
import re
import warnings
from dataclasses import asdict

import numpy as np

from preview.errors import PreviewError

GOLDEN_FILE = "golden.json"
FORMAT = 1


class GoldenError(PreviewError):
    """A golden directory is missing or broken."""


def render_settings(options) -> dict:
    """The JSON-able part of a RenderOptions that changes the picture."""
    d = asdict(options)
    d["size"] = list(d["size"])
    if "background" in d and d["background"] is not None:
        d["background"] = list(d["background"])
    return d


#: Picture settings added after golden sets were first written, with the value
#: that draws the picture as it was before: a golden.json without the key was
#: made that way, so it keeps being checked that way.
SETTINGS_BEFORE = {"antialias": "none", "horizon": False, "follow": False}


def options_from_settings(settings: dict):
    from preview.view.options import RenderOptions

    known = RenderOptions.__dataclass_fields__
    values = dict(SETTINGS_BEFORE)
    values.update({k: (tuple(v) if isinstance(v, list) else v) for k, v in settings.items() if k in known})
    return RenderOptions(**values)


def save_golden(directory: str, frames: list[np.ndarray], times, options, *, motion: str = "",
                skeleton: str = "", view: dict | None = None, renderer: dict | None = None,
                extra: dict | None = None, frame_details: list[dict] | None = None) -> list[str]:
    """Write a golden set: PNGs and golden.json in a new directory beside ``directory``, which then
    replaces it in one rename (:func:`preview.files.atomic.atomic_output`).

    Interrupted, or on a full disk, the earlier set is left whole and nothing
    of the new one stays. Files in the directory that are not frames of the
    earlier set (a README, say) are carried over. Returns the PNG paths written.

    ``view``: the skeleton's ``--up`` / ``--scale`` when given (they change the
    picture), kept as ``"skeleton_view"``. ``renderer``: the GL strings of what
    drew them (:func:`preview.checks.glinfo.gl_info`), kept as ``"renderer"``.
    ``extra``: more top-level keys (``"model"``: what ``--model`` drew).
    ``frame_details``: more keys for each frame's entry (``"joints"``: the drawn bones there).
    """
    from PIL import Image

    from preview.files.atomic import atomic_output, carry_over

    old_frames = _frame_files(directory)
    entries, names = [], []
    try:
        with atomic_output(directory, directory=True) as staging:
            carry_over(directory, staging, lambda entry: entry.name in old_frames)
            for i, (frame, time) in enumerate(zip(frames, times)):
                name = f"frame_{i:04d}.png"
                Image.fromarray(np.asarray(frame, np.uint8)).save(os.path.join(staging, name), format="PNG")
                entries.append({"time": float(time), "file": name, **(frame_details[i] if frame_details else {})})
                names.append(name)
            meta = {"format": FORMAT, "motion": os.path.basename(motion), "skeleton": os.path.basename(skeleton),
                    "render": render_settings(options), "frames": entries, **(extra or {})}
            if view:
                meta["skeleton_view"] = view
            if renderer:
                meta["renderer"] = renderer
            with open(os.path.join(staging, GOLDEN_FILE), "w") as fh:
                json.dump(meta, fh, indent=2)
                fh.write("\n")
    except OSError as exc:
        from preview.files.oserror import describe

        raise GoldenError(f"cannot write the golden set: {describe(exc)}; the earlier set is unchanged",
                          file=directory) from None
    return [os.path.join(directory, name) for name in names]


def _frame_files(directory: str) -> set[str]:
    """The file names an existing set uses for frames: those its golden.json names, and any
    ``frame_NNNN.png`` (so a set whose golden.json is broken is still replaced cleanly)."""
    if not os.path.isdir(directory):
        return set()
    names = {n for n in os.listdir(directory) if re.fullmatch(r"frame_\d+\.png", n)}
    try:
        names |= {os.path.basename(str(e["file"])) for e in load_meta(directory)["frames"]}
    except GoldenError:
        pass
    return names | {GOLDEN_FILE}


def load_meta(directory: str) -> dict:
    """Read and check ``golden.json`` against ``golden.schema.json``; GoldenError names the JSON path."""
    path = os.path.join(directory, GOLDEN_FILE)
    if not os.path.isdir(directory):
        raise GoldenError("no golden set here (create one with --update)", file=directory)
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_META_BYTES + 1)
    except FileNotFoundError:
        raise GoldenError(f"no {GOLDEN_FILE} (create the golden set with --update)", file=directory) from None
    except OSError as exc:
        raise GoldenError(f"cannot read: {exc.strerror or exc}", file=path) from None
    if len(data) > MAX_META_BYTES:
        raise GoldenError(f"larger than {MAX_META_BYTES // 2**20} MiB; is this a golden set?", file=path)
    try:
        meta = json.loads(data.decode("utf-8-sig"))
    except UnicodeDecodeError as exc:
        raise GoldenError(f"not UTF-8 text: byte 0x{data[exc.start]:02x} at offset {exc.start}", file=path) from None
    except json.JSONDecodeError as exc:
        raise GoldenError(f"invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}", file=path) from None
    except (ValueError, RecursionError) as exc:  # a huge integer, nesting too deep
        raise GoldenError(f"invalid JSON: {str(exc)[:100]}", file=path) from None
    check_meta(meta, path)
    return meta


#: golden.json holds a few settings and one line per frame; anything far larger is not one.
MAX_META_BYTES = 16 * 2**20


@functools.lru_cache(maxsize=1)
def _validator():
    import jsonschema

    from preview.files.jsonwords import inline_refs

    schema = json.loads((importlib.resources.files(__package__) / "golden.schema.json").read_text("utf-8"))
    return jsonschema.Draft202012Validator(inline_refs(schema, schema.get("$defs", {})))


def check_meta(meta, path: str) -> None:
    """Raise GoldenError at the JSON path of the first value ``golden.schema.json`` refuses, or of a
    number that is not finite (Python's json reads NaN and Infinity)."""
    from jsonschema.exceptions import best_match

    from preview.files.jsonwords import describe, kind_of

    errors = list(_validator().iter_errors(meta))
    if errors:
        error = best_match([min(errors, key=lambda e: [(0, p) if isinstance(p, int) else (1, p)
                                                       for p in e.absolute_path])])
        if error.validator == "const":
            message = f"expected {json.dumps(error.validator_value)}, found {kind_of(error.instance)}"
        else:
            message = describe(error)
        if error.validator == "const" and error.json_path == "$.format":
            message = f"expected a golden set of format {FORMAT}, found {kind_of(error.instance)}"
        raise GoldenError(message, file=path, where=error.json_path)
    from preview.view.options import RenderOptions

    known = list(RenderOptions.__dataclass_fields__)
    for key in meta["render"]:
        if key not in known:
            close = difflib.get_close_matches(key, known, n=1)
            hint = f"did you mean {close[0]!r}?" if close else "expected one of " + ", ".join(known)
            raise GoldenError(f"unknown render setting {key!r}; {hint}", file=path, where=f"$.render.{key}")
    # Each frame's joints are many (a long motion's thousands): _check_view checks them with numpy.
    walked = {**meta, "frames": [{k: v for k, v in e.items() if k != "joints"} for e in meta["frames"]]}
    for where, value in _numbers(walked, "$"):
        if not math.isfinite(value):
            raise GoldenError(f"expected a finite number, found {json.dumps(value)}", file=path, where=where)
    _check_view(meta, path)
    _check_values(meta, path)


def _check_recorded_view(view: dict, frames: int, path: str) -> None:
    """A recorded view a renderer can draw under: a camera position per frame or one, a rotation,
    clip planes in order, a floor that is not inside out."""
    camera = view["camera"]
    count = len(camera["positions"])
    wanted = frames if camera["follow"] else 1
    if count != wanted:
        how = f"one per frame ({frames})" if camera["follow"] else "one (the camera stood still)"
        raise GoldenError(f"expected {how} camera position, found {count}", file=path, where="$.view.camera.positions")
    axes = np.asarray(camera["orientation"], dtype=np.float64)
    if not np.allclose(axes @ axes.T, np.eye(3), atol=1e-6) or np.linalg.det(axes) < 0:
        raise GoldenError("expected a rotation (orthonormal rows, determinant 1)", file=path,
                          where="$.view.camera.orientation")
    if not camera["zfar"] > camera["znear"]:
        raise GoldenError(f"expected a far plane beyond the near one ({camera['znear']:g}), found "
                          f"{camera['zfar']:g}", file=path, where="$.view.camera.zfar")
    ground = view.get("ground")
    if ground is not None:
        if not all(a < b for a, b in zip(ground["from"], ground["to"])):
            raise GoldenError("expected each of the floor's far corner's x, z beyond its near one's", file=path,
                              where="$.view.ground.to")
        if ground.get("horizon") is not None and not ground["horizon"] >= 0:
            raise GoldenError(f"expected a distance at least 0, found {ground['horizon']:g}", file=path,
                              where="$.view.ground.horizon")


def _check_view(meta: dict, path: str) -> None:
    """What the schema cannot say of a recorded view and the bones' joints: that the counts agree."""
    frames = len(meta["frames"])
    view = meta.get("view")
    if view is not None:
        _check_recorded_view(view, frames, path)
    bones = meta.get("bones")
    joints = [entry.get("joints") for entry in meta["frames"]]
    for i, entry in enumerate(joints):
        if entry is None:
            continue
        if bones is None or len(entry) != len(bones):
            expected = "no joints without \"bones\"" if bones is None else f"{len(bones)} joints, one per bone"
            raise GoldenError(f"expected {expected}, found {len(entry)}", file=path, where=f"$.frames[{i}].joints")
        try:
            points = np.array(entry, dtype=np.float64)
        except (TypeError, ValueError):
            points = None
        if points is None or points.shape != (len(bones), 3) or not np.isfinite(points).all():
            raise GoldenError("expected [x, y, z] of finite numbers for each bone", file=path,
                              where=f"$.frames[{i}].joints")


def _check_values(meta: dict, path: str) -> None:
    """Raise GoldenError at the JSON path of a setting the schema lets through but nothing can draw
    with: a render number out of :data:`preview.view.options.RANGES`, an unknown up axis, a scale
    out of range (each named here, in the set, never as a command-line option the user did not give)."""
    from preview.errors import RenderError
    from preview.skeletons.skeleton import SCALE_RANGE, UP_AXES

    try:
        options_from_settings(meta["render"])
    except RenderError as exc:
        raise GoldenError(exc.message, file=path, where=f"$.render.{exc.where}" if exc.where else "$.render") from None
    view = meta.get("skeleton_view")
    if not isinstance(view, dict):
        return
    if view.get("up") is not None and view["up"] not in UP_AXES:
        raise GoldenError(f"expected one of {', '.join(map(repr, UP_AXES))}, found {json.dumps(view['up'])}",
                          file=path, where="$.skeleton_view.up")
    scale = view.get("scale")
    if scale is not None and (isinstance(scale, bool) or not isinstance(scale, (int, float))
                              or not SCALE_RANGE[0] <= scale <= SCALE_RANGE[1]):
        raise GoldenError(f"expected metres per model unit, {SCALE_RANGE[0]:g} to {SCALE_RANGE[1]:g}, found "
                          f"{json.dumps(scale)}", file=path, where="$.skeleton_view.scale")


def _numbers(node, where: str):
    """(JSON path, value) of every float in a decoded document."""
    if isinstance(node, float):
        yield where, node
    elif isinstance(node, dict):
        for key, value in node.items():
            yield from _numbers(value, f"{where}.{key}")
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _numbers(value, f"{where}[{i}]")


def check_frames_present(directory: str, meta: dict) -> None:
    """Before anything is rendered: every frame ``meta`` lists is a file of the set, a PNG of the
    set's size (only each PNG's header is read). GoldenError names the first that is not."""
    try:
        present = set(os.listdir(directory))
    except OSError as exc:
        raise GoldenError(f"cannot list: {exc.strerror or exc}", file=directory) from None
    for i, entry in enumerate(meta["frames"]):
        name = os.path.basename(entry["file"])
        if name not in present:
            raise GoldenError(f"{name} is not in the set", file=os.path.join(directory, GOLDEN_FILE),
                              where=f"$.frames[{i}].file")
    size = options_from_settings(meta["render"]).size
    for entry in meta["frames"]:
        with _frame(directory, entry, size):
            pass


def iter_frames(directory: str, meta: dict):
    """The golden pictures as (H, W, 3) uint8, in the order of ``meta["frames"]``, one at a time."""
    size = options_from_settings(meta["render"]).size
    for entry in meta["frames"]:
        with _frame(directory, entry, size) as image:
            yield np.asarray(image.convert("RGB"))


def load_frames(directory: str, meta: dict) -> list[np.ndarray]:
    """The golden pictures as (H, W, 3) uint8, in the order of ``meta["frames"]`` (:func:`iter_frames`)."""
    return list(iter_frames(directory, meta))


@contextlib.contextmanager
def _frame(directory: str, entry: dict, size: tuple[int, int]):
    """One golden frame opened (its header read, the pixels when used), checked for the set's ``size``."""
    from PIL import Image

    path = os.path.join(directory, os.path.basename(entry["file"]))
    width, height = size
    try:
        with warnings.catch_warnings():
            # Pillow warns between its pixel limit and twice it, and refuses beyond: both mean
            # this PNG is far larger than any picture (at most 8192 × 8192) a set can hold.
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(path) as image:
                if image.size != (width, height):    # a broken set, not a picture that differs
                    raise GoldenError(f"the frame is {image.size[0]}×{image.size[1]}; golden.json says the "
                                      f"set's pictures are {width}×{height}", file=path)
                yield image
    except (Image.DecompressionBombError, Image.DecompressionBombWarning):
        raise GoldenError(f"the PNG claims more pixels than Pillow decodes (over {Image.MAX_IMAGE_PIXELS}); "
                          f"a golden frame is at most 8192×8192", file=path) from None
    except (OSError, ValueError) as exc:
        raise GoldenError(f"cannot read golden frame: {exc}", file=path) from None
