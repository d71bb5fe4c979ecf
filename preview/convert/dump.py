"""The numbers of ``info`` and ``dump``: Motion ──sample──▶ rows, a JSON document or CSV.

Floats are rounded to 10 significant digits for JSON (float32 data has 7–9),
NaN/inf become null. :mod:`preview.convert.dump` writes the same bytes one
channel at a time; ``skeleton_text`` lays a skeleton document out one bone per line.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable, Iterable

from preview.mot.layout import FPS
from preview.mot.motion import Motion


def _finite_or_none(x: float):
    return x if math.isfinite(x) else None


def _rounded(values, digits: int = 10) -> list:
    """Floats for JSON to ``digits`` significant digits (float32 data has 7–9); NaN/inf become null."""
    return [_finite_or_none(float(f"{float(v):.{digits}g}")) for v in values]


def curve_table(motion: Motion) -> list[dict]:
    """One row per curve, as ``info`` shows it."""
    from preview.posing.sample import default_frames, sample_curve

    frames = default_frames(motion)
    rows = []
    for curve in motion.curves:
        row = {"bone": curve.bone, "code": curve.code, "family": curve.family,
               "channel": curve.channel_name, "keys": curve.keys}
        if curve.channel is not None:
            sampled = sample_curve(curve, frames)
            row.update(first_frame=int(curve.frames[0]), last_frame=int(curve.frames[-1]),
                       min=_finite_or_none(float(sampled.min())), max=_finite_or_none(float(sampled.max())))
            if curve.offset is not None:
                row["offset"] = curve.offset
        else:
            row["data"] = curve.data
        rows.append(row)
    return rows


def dump_document(motion: Motion, skeleton=None, source: str | None = None, warn=None) -> dict:
    """The ``dump`` JSON: one value per frame 0 … frame_count − 1 for each known curve.

    Shape (stable, documented in the README)::

        {"frame_count", "loop", "fps",
         "channels": [{"bone", "channel", "family", "code", "values"}],
         "unknown": [{"bone", "code", "keys"}],
         "joints": [{"name", "index", "positions"}]}   # only with a skeleton

    ``warn`` (a callable of one string) gets the posing's warnings; default :func:`preview.log.warn`.
    """
    if warn is None:
        from preview.log import warn
    from preview.posing.sample import sample_channels

    channels = sample_channels(motion)
    doc = {
        "frame_count": motion.frame_count, "loop": motion.loop, "fps": FPS,
        "channels": [
            {"bone": curve.bone, "channel": curve.channel_name, "family": curve.family,
             "code": curve.code, "values": _rounded(channels.values[:, c])}
            for c, curve in enumerate(channels.curves)],
        "unknown": [{"bone": c.bone, "code": c.code, "keys": c.keys} for c in motion.unknown],
    }
    if skeleton is not None:
        from preview.posing.posed import pose_motion

        positions = pose_motion(motion, skeleton, channels=channels, warn=warn, source=source, drawable=False)
        doc["joints"] = [
            {"name": name, "index": _index_or_none(skeleton, b),
             "positions": [_rounded(p) for p in positions[:, b]]}
            for b, name in enumerate(skeleton.names)]
    return doc


def _index_or_none(skeleton, b: int):
    from preview.skeletons.limits import NO_INDEX

    index = int(skeleton.indices[b])
    return None if index == NO_INDEX else index


def write_document_csv(doc: dict, out) -> None:
    """One row per frame, one column per channel (``bone<i>.<channel>``), then joint x/y/z columns."""
    columns = [(f"bone{ch['bone']}.{ch['channel']}", ch["values"]) for ch in doc["channels"]]
    for joint in doc.get("joints", []):
        for axis in range(3):
            columns.append((f"{joint['name']}.{'xyz'[axis]}", [p[axis] for p in joint["positions"]]))
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["frame"] + [name for name, _ in columns])
    for f in range(max(doc["frame_count"], 1)):
        writer.writerow([f] + ["" if col[f] is None else repr(col[f]) for _, col in columns])


def skeleton_text(doc: dict) -> str:
    """A skeleton file's JSON with one bone per line, as the bundled skeletons are written."""
    head = {k: v for k, v in doc.items() if k != "bones"}
    lines = json.dumps(head, ensure_ascii=False)[:-1] + ', "bones": [\n'
    lines += ",\n".join("  " + json.dumps(bone, ensure_ascii=False) for bone in doc["bones"])
    return lines + "\n]}\n"


# --------------------------------------------------------------------------
# Streamed: the same bytes, one channel at a time



#: Frames per block of CSV rows.
CSV_BLOCK = 1024


def _values(curve, frames) -> list:
    from preview.convert.dump import _rounded
    from preview.posing.sample import sample_curve

    return _rounded(sample_curve(curve, frames))


def _positions(motion: Motion, skeleton, source, warn):
    from preview.posing.posed import pose_motion

    return pose_motion(motion, skeleton, warn=warn, source=source, drawable=False)


def _items(motion: Motion, skeleton, source, warn) -> Iterable[tuple[str, object]]:
    """The document's top-level keys and values in order; lists are generators of their entries."""
    from preview.convert.dump import _index_or_none
    from preview.posing.sample import default_frames

    frames = default_frames(motion)
    curves = motion.known
    yield "frame_count", motion.frame_count
    yield "loop", motion.loop
    yield "fps", FPS
    yield "channels", ({"bone": c.bone, "channel": c.channel_name, "family": c.family, "code": c.code,
                        "values": _values(c, frames)} for c in curves)
    yield "unknown", ({"bone": c.bone, "code": c.code, "keys": c.keys} for c in motion.unknown)
    if skeleton is not None:
        from preview.convert.dump import _rounded

        positions = _positions(motion, skeleton, source, warn)   # reports posing problems as dump_document does
        yield "joints", ({"name": name, "index": _index_or_none(skeleton, b),
                          "positions": [_rounded(p) for p in positions[:, b]]}
                         for b, name in enumerate(skeleton.names))


def write_json(motion: Motion, out, skeleton=None, *, source: str | None = None, compact: bool = False,
               warn: Callable[[str], None] | None = None) -> None:
    """Print the ``dump`` document to ``out`` as ``json.dump(doc, out, indent=1)`` would (or with
    ``separators=(",", ":")`` when ``compact``), one list entry at a time."""
    dumps = (lambda v: json.dumps(v, separators=(",", ":"))) if compact else (lambda v: json.dumps(v, indent=1))
    first = True
    out.write("{" if compact else "{\n")
    for key, value in _items(motion, skeleton, source, warn):
        lead = ("" if first else ",") if compact else ("" if first else ",\n") + " "
        out.write(f"{lead}{json.dumps(key)}:" + ("" if compact else " "))
        first = False
        if not hasattr(value, "__next__"):
            out.write(dumps(value))
            continue
        empty = True
        for entry in value:
            text = dumps(entry)
            if compact:
                out.write(("[" if empty else ",") + text)
            else:   # entries of a top-level list sit two levels deep: indent each of their lines by 2
                out.write(("[\n" if empty else ",\n") + "  " + text.replace("\n", "\n  "))
            empty = False
        out.write("[]" if empty else ("]" if compact else "\n ]"))
    out.write("}" if compact else "\n}")


def write_csv(motion: Motion, out, skeleton=None, *, source: str | None = None,
              warn: Callable[[str], None] | None = None) -> None:
    """Print ``dump --csv`` to ``out``: one row per frame, :data:`CSV_BLOCK` frames at a time."""
    from preview.convert.dump import _rounded
    from preview.posing.sample import default_frames

    curves = motion.known
    names = [f"bone{c.bone}.{c.channel_name}" for c in curves]
    positions = None
    if skeleton is not None:
        positions = _positions(motion, skeleton, source, warn)
        names += [f"{name}.{axis}" for name in skeleton.names for axis in "xyz"]
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["frame"] + names)
    frames = default_frames(motion)
    for first in range(0, len(frames), CSV_BLOCK):
        block = frames[first:first + CSV_BLOCK]
        columns = [_values(c, block) for c in curves]
        if positions is not None:
            part = positions[first:first + CSV_BLOCK]
            columns += [_rounded(part[:, b, axis]) for b in range(part.shape[1]) for axis in range(3)]
        for i in range(len(block)):
            writer.writerow([first + i] + ["" if col[i] is None else repr(col[i]) for col in columns])
