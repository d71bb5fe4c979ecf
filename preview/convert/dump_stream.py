"""``dump`` written as it is computed, one channel (or one block of frames) at a time.

    Motion ──sample one curve──▶ its values ──JSON text──▶ stdout   (then the next curve)

:func:`preview.convert.dump.dump_document` builds the whole document first: for a
2 kB file that claims 65 534 frames of 252 curves that is 16 million Python
floats (hundreds of MiB) before the first byte is printed. The writers here
print the same bytes — :func:`write_json` exactly what ``json.dump`` of that
document prints, with ``indent=1`` or compact separators, and
:func:`write_csv` what :func:`preview.convert.dump.write_csv` prints — while holding one
channel's values (JSON) or :data:`CSV_BLOCK` frames (CSV) at a time. The
joint positions with ``--skeleton`` are posed once, (F, B, 3), bounded by
:data:`preview.posing.posed.MAX_JOINT_FRAMES`.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable, Iterable

from preview.mot.layout import FPS
from preview.mot.motion import Motion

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

