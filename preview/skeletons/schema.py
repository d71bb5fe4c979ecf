"""Our skeleton JSON format: decoding, the schema check, index maps, and building the Skeleton.

    JSON bytes ──decode──▶ plain values ──parse_skeleton──▶ Skeleton

The format is described by ``preview/skeletons/skeleton.schema.json``. Every problem is a
:class:`SkeletonError` carrying the JSON path of the offending value
(``$.bones[3].translation[1]``).
"""

from __future__ import annotations

import difflib
import functools
import importlib.resources
import json
import math
import os
import re
from typing import TYPE_CHECKING

import numpy as np

from preview.errors import SkeletonError
from preview.files.jsonwords import describe, inline_refs, kind_of, number_words
from preview.mot.layout import MAX_MOT_INDEX, ROOT_INDEX
from preview.skeletons.limits import MAX_BONES, MAX_REST, NO_INDEX, parents_first, read_limited
from preview.skeletons.skeleton import (
    NAMELESS,
    REST_FIELDS,
    SIDE_COLORS,
    UP_AXES,
    Skeleton,
    _frozen,
    guess_side,
    mirror_sides,
)

if TYPE_CHECKING:
    import jsonschema

def load_index_map(path) -> dict:
    """Read an index map file: a JSON object ``{"bone name": index, ...}`` (index −1..127 or null).

    Only the JSON is checked here; :func:`with_index_map` checks it against a
    skeleton. Raises :class:`SkeletonError` naming the file.
    """
    name = os.fspath(path)
    obj = _decode_json(read_limited(name), name)
    if not isinstance(obj, dict):
        raise SkeletonError(f'expected an object {{"bone name": index, ...}}, found {kind_of(obj)}', file=name,
                            path="$")
    return obj


def with_index_map(obj: dict, mapping: dict, *, file: str | None = None, skeleton_file: str | None = None) -> dict:
    """A copy of skeleton file dict ``obj`` whose bones take their ``.mot`` index from ``mapping``.

    ``mapping``: ``{"bone name": index}`` with each index an integer −1..127
    or None; bones it leaves out get no index. ``file`` names the map in
    errors, ``skeleton_file`` the skeleton. Raises :class:`SkeletonError` (at
    the map's JSON path) for a name no bone has, an index out of range or
    given twice.
    """
    def fail(message: str, key: str | None):
        raise SkeletonError(message, file=file or "index map", path="$" if key is None else f"$[{json.dumps(key)}]")

    if not isinstance(mapping, dict):
        fail(f'expected an object {{"bone name": index, ...}}, found {kind_of(mapping)}', None)
    bones = obj.get("bones") if isinstance(obj, dict) else None
    if not isinstance(bones, list):
        return obj  # parse_skeleton reports what is wrong with the skeleton itself
    names = [b.get("name") for b in bones if isinstance(b, dict)]
    holder: dict[int, str] = {}
    for key, value in mapping.items():
        if key not in names:
            close = closest_name(str(key), [n for n in names if isinstance(n, str)])
            hint = f"; did you mean {close!r}?" if close else ""
            fail(f"no bone named {key!r} in {skeleton_file or 'the skeleton'}{hint}", key)
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, int) or not ROOT_INDEX <= value <= MAX_MOT_INDEX:
            fail(f"expected an integer {ROOT_INDEX}..{MAX_MOT_INDEX} or null, found {kind_of(value)}", key)
        if value in holder:
            fail(f"index {value} is also given to {holder[value]!r}", key)
        holder[value] = key
    out = dict(obj)
    out["bones"] = []
    for bone in bones:
        bone = dict(bone) if isinstance(bone, dict) else bone
        if isinstance(bone, dict):
            bone.pop("index", None)
            name = bone.get("name")
            if isinstance(name, str) and mapping.get(name) is not None:
                bone["index"] = mapping[name]
        out["bones"].append(bone)
    return out


def _bare(name: str) -> str:
    """A bone name without its namespace (``mixamorig:Hips`` -> ``hips``, ``Armature|Spine`` -> ``spine``)."""
    return re.split(r"[:|]", name)[-1].strip().lower()


def closest_name(name: str, names: list[str]) -> str | None:
    """The bone name a user probably meant by ``name``, or None.

    Tools prefix names with a namespace (Mixamo's ``mixamorig:``, FBX
    ``Armature|``) that maps written by hand leave out, so a name equal to
    another up to case and namespace comes first, then the closest spelling
    (difflib), with and without namespaces.
    """
    bare = _bare(name)
    for candidate in names:
        if _bare(candidate) == bare:
            return candidate
    close = difflib.get_close_matches(name, names, n=1)
    if close:
        return close[0]
    by_bare = {}
    for candidate in names:
        by_bare.setdefault(_bare(candidate), candidate)
    close = difflib.get_close_matches(bare, list(by_bare), n=1)
    return by_bare[close[0]] if close else None


def _decode_json(data: bytes, file: str):
    """Bytes -> plain JSON values, every failure a SkeletonError with a line and column."""
    from preview.files.sniff import looks_like

    kind = looks_like(data)
    if kind is not None and kind != "a JSON file":
        raise SkeletonError(f"this is {kind}, not a skeleton (a .json, .bvh, .glb/.gltf/.vrm or a game model)",
                            file=file)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise SkeletonError(f"not UTF-8 text: byte 0x{data[exc.start]:02x} at offset {exc.start}",
                            file=file) from None
    try:
        return json.loads(text, parse_int=_parse_int, object_pairs_hook=_unique_keys)
    except json.JSONDecodeError as exc:
        raise SkeletonError(f"invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}",
                            file=file) from None
    except _DuplicateKey as exc:
        raise SkeletonError(str(exc), file=file) from None
    except RecursionError:
        raise SkeletonError("invalid JSON: arrays or objects nested too deeply", file=file) from None


def _parse_int(digits: str):
    # Python refuses to turn more than 4300 digits into an int (a ValueError
    # with no position). No field needs big integers: longer ones become
    # floats (inf when huge), which the checks below then reject with a path.
    return int(digits) if len(digits) <= 18 else float(digits)


class _DuplicateKey(ValueError):
    pass


def _unique_keys(pairs: list) -> dict:
    # JSON readers disagree on which of two equal keys wins; refuse instead.
    obj = dict(pairs)
    if len(obj) != len(pairs):
        seen = set()
        key = next(k for k, _ in pairs if k in seen or seen.add(k))
        where = f" (in the object named {obj['name']!r})" if isinstance(obj.get("name"), str) else ""
        raise _DuplicateKey(f"key {key!r} appears twice in one object{where}")
    return obj


def parse_skeleton(obj, *, file: str | None = None) -> Skeleton:
    """Check a decoded skeleton file (plain dicts and lists) and build a :class:`Skeleton`.

    ``file`` only names the source in errors. Raises :class:`SkeletonError`
    with the JSON path of the first problem, in this order: more than
    :data:`MAX_BONES` bones, the schema (types, keys, vector lengths, ranges),
    non-finite numbers, duplicate names, duplicate indices, unknown parents,
    not exactly one root, parent cycles.
    """
    def fail(message: str, path: str):
        raise SkeletonError(message, path=path, file=file)

    if isinstance(obj, dict) and isinstance(obj.get("bones"), list) and len(obj["bones"]) > MAX_BONES:
        # Before the schema, which takes about a minute per million bones.
        fail(f"{len(obj['bones'])} bones; at most {MAX_BONES} are supported", "$.bones")
    try:
        error = _first_schema_error(obj)
    except RecursionError:  # only reachable with Python objects; json.loads stops first
        fail("nested too deeply", "$")
    if error is not None:
        fail(describe(error), error.json_path)

    bones = obj["bones"]
    rest = np.array([[_float(x) for key, default in REST_FIELDS for x in bone.get(key, (default,) * 3)]
                     for bone in bones], dtype=np.float64).reshape(len(bones), 9)
    radii = np.array([_float(bone.get("radius", math.nan)) for bone in bones], dtype=np.float64)
    given_colors = [_color(bone.get("color")) for bone in bones]
    _check_finite(bones, rest, radii, given_colors, fail)

    position: dict[str, int] = {}
    for i, bone in enumerate(bones):
        first = position.setdefault(bone["name"], i)
        if first != i:
            fail(f"duplicate bone name {bone['name']!r} (also $.bones[{first}])", f"$.bones[{i}].name")
    holder: dict[int, int] = {}
    for i, bone in enumerate(bones):
        if bone.get("index") is not None:
            first = holder.setdefault(int(bone["index"]), i)
            if first != i:
                fail(f"index {int(bone['index'])} is also the index of {bones[first]['name']!r} "
                     f"($.bones[{first}])", f"$.bones[{i}].index")

    parent = np.full(len(bones), -1, dtype=np.int64)
    for i, bone in enumerate(bones):
        if bone["parent"] is None:
            continue
        if bone["parent"] not in position:
            close = difflib.get_close_matches(bone["parent"], position, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            fail(f"unknown parent {bone['parent']!r}: no bone has that name{hint}", f"$.bones[{i}].parent")
        parent[i] = position[bone["parent"]]
    roots = np.flatnonzero(parent < 0)
    if len(roots) == 0:
        fail('no root bone: every bone has a parent; exactly one must have "parent": null', "$.bones")
    if len(roots) > 1:
        fail(f"second root bone: {bones[roots[0]]['name']!r} ($.bones[{roots[0]}]) already has "
             f'"parent": null; a skeleton has exactly one root', f"$.bones[{roots[1]}].parent")
    order = parents_first(parent, [b["name"] for b in bones], fail)

    new_position = np.empty(len(bones), dtype=np.int64)
    new_position[order] = np.arange(len(bones))
    parents = np.where(parent[order] < 0, -1, new_position[parent[order]])
    names = [bones[i]["name"] for i in order]
    sides = [bones[i].get("side") or guess_side(bones[i]["name"]) for i in order]
    placement = _placement(obj.get("placement"), fail)
    nameless = [k for k, i in enumerate(order) if not bones[i].get("side") and NAMELESS.fullmatch(names[k])]
    if len(nameless) > 1:
        # Nothing in these names tells a side: the rest pose does, for bones that mirror each other.
        from preview.posing.pose import Pose

        up = UP_AXES.get(obj.get("up", "y"), np.eye(4)) @ (np.eye(4) if placement is None else placement)
        rest_world = Pose(rest[order][None], parents, up).joints()[0]
        for k, side in mirror_sides(rest_world, nameless, parents).items():
            sides[k] = side
    colors = np.array([given_colors[i] or SIDE_COLORS[side] for i, side in zip(order, sides)],
                      dtype=np.float64)
    indices = np.array([NO_INDEX if bones[i].get("index") is None else int(bones[i]["index"])
                        for i in order], dtype=np.int64)
    return Skeleton(name=obj["name"], names=names, parents=_frozen(parents), indices=_frozen(indices),
                    rest=_frozen(rest[order]), colors=_frozen(colors), sides=sides, radii=_frozen(radii[order]),
                    units=obj.get("units"),
                    drawn=_frozen(np.array([bones[i].get("draw", True) for i in order], dtype=bool)),
                    up=obj.get("up", "y"), placement=placement)


def _placement(value, fail) -> np.ndarray | None:
    """The file's ``placement`` (4 rows of 4 numbers, schema-checked) as a frozen (4, 4) array, or None."""
    if value is None:
        return None
    m = np.array([[_float(x) for x in row] for row in value], dtype=np.float64)
    bad = np.argwhere(~np.isfinite(m))
    if len(bad):
        r, c = bad[0]
        fail(f"expected a finite number, found {number_words(float(m[r, c]))}", f"$.placement[{r}][{c}]")
    big = np.argwhere(np.abs(m) > MAX_REST)
    if len(big):
        r, c = big[0]
        fail(f"expected at most ±{MAX_REST:g}, found {number_words(float(m[r, c]))}", f"$.placement[{r}][{c}]")
    if not np.array_equal(m[3], (0.0, 0.0, 0.0, 1.0)):
        fail(f"expected the last row [0, 0, 0, 1] of an affine matrix, found {m[3].tolist()}", "$.placement[3]")
    det = float(np.linalg.det(m[:3, :3]))
    if not abs(det) > 1e-300:
        fail("the matrix is singular (determinant 0): it would collapse the rig", "$.placement")
    return _frozen(m)


def _float(x) -> float:
    # float() raises on ints beyond the float range (possible when a caller
    # passes Python ints, not JSON); inf makes them a non-finite-number error.
    try:
        return float(x)
    except OverflowError:
        return math.inf if x > 0 else -math.inf


def _color(value) -> tuple[float, float, float] | None:
    if value is None:
        return None
    if isinstance(value, str):
        return tuple(int(value[k:k + 2], 16) / 255 for k in (1, 3, 5))
    return tuple(_float(x) for x in value)


def _check_finite(bones, rest, radii, given_colors, fail):
    """Reject NaN and ±Infinity (Python's json accepts both literals, and 1e999 overflows to inf)."""
    colors = np.array([c or (0.0, 0.0, 0.0) for c in given_colors], dtype=np.float64).reshape(-1, 3)
    has_radius = np.array(["radius" in b for b in bones])
    table = np.concatenate([rest, np.where(has_radius, radii, 0.0)[:, None], colors], axis=1)
    bad = np.argwhere(~np.isfinite(table))
    if len(bad) == 0:
        big = np.argwhere(np.abs(rest) > MAX_REST)
        if len(big):
            i, column = big[0]
            fail(f"expected at most ±{MAX_REST:g}, found {number_words(float(rest[i, column]))}",
                 f"$.bones[{i}].{REST_FIELDS[column // 3][0]}[{column % 3}]")
        return
    i, column = bad[0]  # row-major: the first bone in the file with a bad number
    if column < 9:
        path = f"$.bones[{i}].{REST_FIELDS[column // 3][0]}[{column % 3}]"
    elif column == 9:
        path = f"$.bones[{i}].radius"
    else:
        path = f"$.bones[{i}].color[{column - 10}]"
    fail(f"expected a finite number, found {number_words(float(table[i, column]))}", path)


# --------------------------------------------------------------------------
# Schema.


@functools.lru_cache(maxsize=1)
def _validator() -> jsonschema.Draft202012Validator:
    # The schema is part of the package (like a module), read once. jsonschema
    # is imported here: it costs more to import than the rest of the package
    # and commands that never read a skeleton should not pay for it.
    import jsonschema

    text = (importlib.resources.files(__package__) / "skeleton.schema.json").read_text("utf-8")
    schema = json.loads(text)
    return jsonschema.Draft202012Validator(inline_refs(schema, schema["$defs"]))




def _first_schema_error(obj):
    """The schema error earliest in the document, made specific (best_match looks inside anyOf)."""
    from jsonschema.exceptions import best_match

    errors = list(_validator().iter_errors(obj))
    if not errors:
        return None
    first = min(errors, key=lambda e: [(0, p) if isinstance(p, int) else (1, p) for p in e.absolute_path])
    return best_match([first])










