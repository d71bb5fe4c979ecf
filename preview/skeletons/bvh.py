"""BVH (Biovision hierarchy) files: the rest-pose bone hierarchy, as a skeleton file, and its motion.

    .bvh text ──parse_bvh──▶ skeleton file dict ──skeleton.parse_skeleton──▶ Skeleton
    .bvh text ──parse_bvh_motion──▶ (skeleton file dict, BvhMotion)   (for preview.convert.encode)

The ``HIERARCHY`` section: each ``ROOT``/``JOINT``'s ``OFFSET`` becomes its
rest translation (in the file's units, often centimetres), with no rest
rotation and unit scale. ``CHANNELS`` lines are checked and kept for the
``MOTION`` section, which only :func:`parse_bvh_motion` reads. An ``End
Site`` becomes a tip bone named ``<parent>_end`` with no ``.mot`` index.

A joint's name is the rest of its line, spaces included (``JOINT Bip01 L
Thigh``), up to a brace. Braces may stand on their own lines or at the end of
a line, and several statements may share a line (some exporters write the
whole hierarchy on one).
Parsing is iterative, so a chain of any depth is fine. Every problem is a
:class:`SkeletonError` naming the line.

Without an index map the root is ``.mot`` bone −1 and the other joints are
numbered 0, 1, … in file order (which is parents-first); joints past index
127, the largest a ``.mot`` can address, get none.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass

import numpy as np

from preview.errors import SkeletonError
from preview.mot.layout import MAX_MOT_INDEX

#: The channel names BVH defines (case as written by most tools; compared case-insensitively).
BVH_CHANNELS = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")
#: Largest index a .mot record can hold (a signed byte).

_BRACES = re.compile(r"([{}])")
_WORDS = re.compile(r"\S+")
# Words that start a statement; "End" only as "End Site".
_KEYWORDS = {"HIERARCHY", "ROOT", "JOINT", "OFFSET", "CHANNELS", "END", "MOTION"}
_ANY_KEYWORD = re.compile(r"\s(?:HIERARCHY|ROOT|JOINT|OFFSET|CHANNELS|END|MOTION)\b", re.IGNORECASE)


@dataclass(eq=False)
class BvhMotion:
    """The ``MOTION`` section: ``values`` (N, C) float64, one row per frame, in file units (rotations in
    degrees); ``channels``: C ``(bone name, channel name)`` in the order of the rows' columns, channel
    names as in :data:`BVH_CHANNELS`; ``frame_time``: seconds per frame."""

    frame_time: float
    values: np.ndarray
    channels: list[tuple[str, str]]


#: Seconds a BVH frame may last (inclusive): 10 000 frames a second to one a minute.
FRAME_TIME_RANGE = (1e-4, 60.0)

def _read_text(path) -> tuple[str, str, str]:
    """(file name, text, skeleton name) of a ``.bvh``, limited to
    :data:`preview.skeletons.limits.MAX_SKELETON_BYTES`."""
    from preview.skeletons.limits import read_limited

    name = os.fspath(path)
    data = read_limited(name)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = data.decode("latin-1")  # old exporters write names in a legacy code page
    return name, text, os.path.splitext(os.path.basename(name))[0] or "skeleton"


def read_bvh(path, *, warn=None) -> dict:
    """Read a ``.bvh`` file's hierarchy as a skeleton file dict (see :func:`parse_bvh`).

    Raises :class:`SkeletonError` naming the file when it cannot be read, is
    larger than :data:`preview.skeletons.limits.MAX_SKELETON_BYTES` or is not a valid hierarchy.
    """
    name, text, stem = _read_text(path)
    return parse_bvh(text, file=name, name=stem, warn=warn)


def read_bvh_motion(path, *, warn=None, numbering: bool = True) -> tuple[dict, BvhMotion]:
    """Read a ``.bvh`` file's hierarchy and motion (see :func:`parse_bvh_motion`)."""
    name, text, stem = _read_text(path)
    return parse_bvh_motion(text, file=name, name=stem, warn=warn, numbering=numbering)


def _statements(text: str):
    """(line number, statement) pairs: non-empty lines, with ``{`` and ``}`` split off as their own
    statements, and a line holding several statements split before each keyword."""
    for number, line in enumerate(text.splitlines(), start=1):
        for part in _BRACES.split(line):
            part = part.strip()
            if part:
                for statement in _split_keywords(part):
                    yield number, statement


def _split_keywords(part: str) -> list[str]:
    """``part`` cut before each keyword after its first word. A ROOT or JOINT name runs to the end
    (the brace), so a name with a keyword in it (``JOINT Foot End``) stays whole; so does the MOTION
    section, which is read as numbers."""
    if not _ANY_KEYWORD.search(part):        # the common case, and every line of numbers
        return [part]
    spans = [m.span() for m in _WORDS.finditer(part)]
    words = [part[a:b].upper() for a, b in spans]
    cuts = []
    for k, word in enumerate(words):
        if k and word in _KEYWORDS and (word != "END" or (k + 1 < len(words) and words[k + 1] == "SITE")):
            cuts.append(spans[k][0])
        if word in ("ROOT", "JOINT", "MOTION"):
            break
    bounds = [0, *cuts, len(part)]
    return [part[a:b].strip() for a, b in zip(bounds, bounds[1:]) if part[a:b].strip()]


def parse_bvh(text: str, *, file: str | None = None, name: str = "skeleton", warn=None) -> dict:
    """The hierarchy of BVH ``text`` as a skeleton file dict: ``{"name", "up", "bones": [...]}``.

    Each bone is ``{"name", "parent", "translation": [x, y, z]}`` (model
    units, relative to the parent) plus ``"index"`` for joints (not end
    sites), numbered as the module docstring says. ``file`` only names the
    source in errors; ``warn`` hears (one line) how many joints get no index.
    """
    return _parse(text, file, name, warn)[0]


def parse_bvh_motion(text: str, *, file: str | None = None, name: str = "skeleton",
                     warn=None, numbering: bool = True) -> tuple[dict, BvhMotion]:
    """The hierarchy (as :func:`parse_bvh`) and the ``MOTION`` section of BVH ``text``.

    The section is ``Frames: N``, ``Frame Time: T`` and N × C numbers, C the
    channels the hierarchy declares, read as numbers however they are laid
    out in lines. Raises :class:`SkeletonError` naming the line or frame of the
    first problem (no MOTION section, a count that does not match, a value
    that is not a finite number). ``numbering``: False when an index map will
    replace the file's numbering, so ``warn`` does not hear about joints past
    index 127.
    """
    def fail(message: str, where: str | None):
        raise SkeletonError(message, file=file, path=where)

    skeleton, channels, motion, line = _parse(text, file, name, warn if numbering else None)
    if motion is None:
        fail("no MOTION section after the hierarchy; expected MOTION, Frames: N and Frame Time: T", f"line {line}")
    # Numbers, joined whatever their layout in lines; where each line's text starts, for errors.
    parts = [(line, motion[0]), *motion[1]]
    rest = " ".join(text for _, text in parts)
    starts = np.cumsum([0] + [len(text) + 1 for _, text in parts[:-1]])
    match = re.match(r"\s*Frames:\s*(\S+)\s+Frame\s+Time:\s*(\S+)", rest, re.IGNORECASE)
    if match is None:
        fail("expected 'Frames: N' and 'Frame Time: T' after MOTION", f"line {line}")
    try:
        count, frame_time = int(match.group(1)), float(match.group(2))
    except ValueError:
        fail(f"expected a whole number of frames and a frame time in seconds, found "
             f"{match.group(1)[:20]!r} and {match.group(2)[:20]!r}", f"line {line}")
    if count < 1 or not (math.isfinite(frame_time) and frame_time > 0):
        fail(f"expected at least 1 frame and a positive frame time, found {count} frames of {frame_time:g} s",
             f"line {line}")
    if not FRAME_TIME_RANGE[0] <= frame_time <= FRAME_TIME_RANGE[1]:
        fail(f"Frame Time {frame_time:g} s: expected {FRAME_TIME_RANGE[0]:g} to {FRAME_TIME_RANGE[1]:g} "
             "seconds a frame", f"line {line}")
    tokens = rest[match.end():].split()
    width = len(channels)

    def line_of(k: int) -> str:
        """``line L`` of number k after the frame time (the last one when k is past them)."""
        spans = [m.start() for m in re.finditer(r"\S+", rest[match.end():])]
        at = match.end() + (spans[min(max(k, 0), len(spans) - 1)] if spans else 0)
        return f"line {parts[int(np.searchsorted(starts, at, side='right')) - 1][0]}"

    if len(tokens) != count * width:
        if width and tokens and len(tokens) % width == 0:
            # A recording cut short (or padded) but made of whole frames: those frames are the motion.
            if warn:
                warn(f"{file + ': ' if file else ''}'Frames: {count}' but the MOTION section holds "
                     f"{len(tokens) // width} frames of {width} channels; using those")
            count = len(tokens) // width
        else:
            # Where the frames stop adding up: the last number of a section cut short, or the first one
            # past the frames that Frames: announces.
            short = len(tokens) < count * width
            where = line_of(len(tokens) - 1 if short else count * width)
            if short:
                detail = (f"the numbers stop in frame {len(tokens) // width} after {len(tokens) % width} of its "
                          f"{width} channels" if width else "no channels")
            else:
                detail = f"numbers go on past the {count} frames announced"
            fail(f"{detail}: {len(tokens)} numbers after the frame time; {count} frames of {width} channels need "
                 f"{count * width}", f"MOTION {where}")
    try:
        values = np.array(tokens, dtype=np.float64).reshape(count, width)
    except ValueError:
        k = next(k for k, t in enumerate(tokens) if not _is_number(t))
        fail(f"expected a number, found {tokens[k][:20]!r}", f"MOTION {line_of(k)}, frame {k // max(width, 1)}")
    bad = np.argwhere(~np.isfinite(values))
    if len(bad):
        fail(f"expected a finite number, found {values[tuple(bad[0])]}",
             f"MOTION {line_of(int(bad[0][0]) * width + int(bad[0][1]))}, frame {bad[0][0]}")
    return skeleton, BvhMotion(frame_time, values, channels)


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _parse(text: str, file, name: str, warn):
    """(skeleton file dict, channels [(bone, channel)], (the MOTION line's rest, the statements after it)
    or None when there is no MOTION, the last line read)."""
    from preview.skeletons.limits import MAX_BONES

    def fail(message: str, line: int | None):
        raise SkeletonError(message, file=file, path=None if line is None else f"line {line}")

    statements = _statements(text)
    first = next(statements, None)
    if first is None:
        fail("empty file; expected a BVH hierarchy starting with HIERARCHY", None)
    if first[1].upper() != "HIERARCHY":
        fail(f"expected HIERARCHY, found {first[1][:40]!r}", first[0])

    bones: list[dict] = []
    lines: dict[str, int] = {}
    # The open joints, innermost last: [bone position, name, line, has offset, is end site].
    stack: list[list] = []
    expect_open: tuple[int, bool] | None = None   # (bone, is end site) waiting for its "{"
    done = False
    last_line = first[0]
    motion = None
    for line, statement in statements:
        last_line = line
        word = statement.split(None, 1)[0].upper()
        if done:
            if word == "MOTION":
                # The rest is numbers, read only by parse_bvh_motion.
                motion = (statement[len("MOTION"):], statements)
                break
            if word == "ROOT":
                fail("a second ROOT; only one hierarchy per file is supported", line)
            fail(f"expected MOTION after the hierarchy, found {statement[:40]!r}", line)
        if expect_open is not None:
            if statement != "{":
                fail(f"expected '{{' to open {bones[expect_open[0]]['name']!r}, found {statement[:40]!r}", line)
            bone = bones[expect_open[0]]
            label = (f"the End Site of {bones[bone['parent_at']]['name']!r}" if expect_open[1]
                     else repr(bone["name"]))
            stack.append([expect_open[0], label, bone["line"], False, expect_open[1]])
            expect_open = None
            continue
        if not stack:
            if not bones and word == "ROOT":
                expect_open = (_add_bone(bones, lines, _joint_name(statement, line, fail), None, line, fail,
                                         MAX_BONES), False)
                continue
            fail(f"expected ROOT, found {statement[:40]!r}", line)
        top = stack[-1]
        if statement == "}":
            if not top[3]:
                fail(f"{top[1]} (line {top[2]}) has no OFFSET", line)
            stack.pop()
            done = not stack
            continue
        if word == "OFFSET":
            if top[3]:
                fail(f"a second OFFSET for {top[1]!r}", line)
            bones[top[0]]["translation"] = _offset(statement, line, fail)
            top[3] = True
        elif top[4]:
            fail(f"expected OFFSET or '}}' in {top[1]}, found {statement[:40]!r}", line)
        elif word == "CHANNELS":
            bones[top[0]]["channels"] += _check_channels(statement, line, fail)
        elif word == "JOINT":
            expect_open = (_add_bone(bones, lines, _joint_name(statement, line, fail), top[0], line, fail,
                                     MAX_BONES), False)
        elif word == "END":
            expect_open = (_add_bone(bones, lines, None, top[0], line, fail, MAX_BONES), True)
        else:
            fail(f"expected OFFSET, CHANNELS, JOINT, End Site or '}}' in {top[1]}, found {statement[:40]!r}",
                 line)
    if expect_open is not None or stack or not bones:
        where = f" (in {stack[-1][1]}; a '}}' is missing)" if stack else ""
        fail(f"the file ends inside the hierarchy{where}", last_line)

    # End sites are named once every joint's name is known, so a tip never takes a joint's name.
    taken = set(lines)
    for bone in bones:
        if bone["name"] is None:
            bone["name"] = _unique(f"{bones[bone['parent_at']]['name']}_end", taken)
            taken.add(bone["name"])
    index = -1
    out = []
    for bone in bones:
        parent_at = bone["parent_at"]
        entry = {"name": bone["name"]}
        if not bone["end_site"]:
            if index <= MAX_MOT_INDEX:
                entry["index"] = index
            index += 1
        entry["parent"] = None if parent_at is None else bones[parent_at]["name"]
        entry["translation"] = bone["translation"]
        out.append(entry)
    lost = index - 1 - MAX_MOT_INDEX
    if lost > 0 and warn:
        warn(f"{file + ': ' if file else ''}{lost} of {index + 1} joints get no .mot index: a .mot addresses "
             f"-1..{MAX_MOT_INDEX}, given in file order; --index-map chooses which joints get one")
    canonical = {c.lower(): c for c in BVH_CHANNELS}
    channels = [(bone["name"], canonical[c.lower()]) for bone in bones for c in bone["channels"]]
    return {"name": name, "up": "y", "bones": out}, channels, motion, last_line


def _joint_name(statement: str, line: int, fail) -> str:
    parts = statement.split(None, 1)
    if len(parts) < 2:
        fail(f"{parts[0]} without a name", line)
    return parts[1].strip()


def _add_bone(bones, lines, name, parent_at, line, fail, max_bones) -> int:
    """Append a joint (``name``) or an end site (``name`` None, named later); returns its position."""
    if name is not None and name in lines:
        fail(f"a second joint named {name!r} (the first is on line {lines[name]}); names must be unique", line)
    if len(bones) >= max_bones:
        fail(f"more than {max_bones} joints; at most {max_bones} are supported", line)
    if name is not None:
        lines[name] = line
    bones.append({"name": name, "parent_at": parent_at, "translation": None, "end_site": name is None,
                  "line": line, "channels": []})
    return len(bones) - 1


def _unique(name: str, taken) -> str:
    if name not in taken:
        return name
    n = 2
    while f"{name}{n}" in taken:
        n += 1
    return f"{name}{n}"


def _offset(statement: str, line: int, fail) -> list[float]:
    parts = statement.split()[1:]
    if len(parts) != 3:
        fail(f"OFFSET needs 3 numbers, found {len(parts)}", line)
    try:
        values = [float(p) for p in parts]
    except ValueError:
        fail(f"OFFSET needs 3 numbers, found {' '.join(parts)[:40]!r}", line)
    if not all(math.isfinite(v) for v in values):
        fail(f"OFFSET needs finite numbers, found {' '.join(parts)[:40]!r}", line)
    return values


def _check_channels(statement: str, line: int, fail) -> list[str]:
    parts = statement.split()[1:]
    if not parts or not parts[0].isdigit():
        fail("CHANNELS needs a count and that many channel names", line)
    names = parts[1:]
    if int(parts[0]) != len(names):
        fail(f"CHANNELS says {parts[0]} but names {len(names)}", line)
    known = {c.lower() for c in BVH_CHANNELS}
    for channel in names:
        if channel.lower() not in known:
            fail(f"unknown channel {channel[:20]!r}; expected one of {', '.join(BVH_CHANNELS)}", line)
    return names
