"""Okami's ``.dat`` archives: the game's motions and models, packed together.

    .dat bytes ──read_archive──▶ Archive (members: index, type, name, offset, size)
    "ARCHIVE.dat:MEMBER" ──read_member──▶ the member's bytes
    members ──write_dat──▶ .dat bytes                       (tests and the bundled assets)

The layout is in ``docs/model-format.md`` ("DAT archives"): a u32 entry count
(the last entry is the ``ROF`` trailer), one u32 offset per entry, one 4-byte
type tag per entry, five u32 of flags; each member's data starts at its
offset with a 32-byte header just before it and ends where the next member's
header begins. The archive holds no file names, so members are named from
their index and type tag: ``0003.mot``; the archive tool's names (``MOT_1``,
``MOT/MOT_1.mot``: type and rank by offset) name them too. Encrypted archives (the HD release's)
are recognised by their implausible tables and refused in one line; no key is
shipped.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from preview.errors import ArchiveError
from preview.files.sniff import looks_like

COUNT = np.dtype("<u4")
OFFSET = np.dtype("<u4")          # from the archive's start: where the member's data begins
TAG = np.dtype("S4")              # ASCII, NUL-padded: MOT, MD, SCR, DDP, …; the last is ROF
FLAGS = np.dtype(("<u4", (5,)))   # after the tags; meaning unknown [tool: kept and written back]
MEMBER_HEADER = 32                # bytes just before each member's data, content unknown
TRAILER_TAG = "ROF"
# The trailer's own header and body, as the archive tool writes them [tool].
TRAILER_HEADER = bytes(8) + b"ROF\0runofs" + bytes(14)
TRAILER_MAGIC = b"RUNOFS64"

# A tag is letters, digits and underscores padded with NULs [tool: the tool's
# plausibility test for a decrypted archive]; encrypted bytes almost never are.
# Space padding is accepted too [guess: harmless, and a hand-made archive may use it].
# The reader tests all tags at once (_plausible_tags); the writer checks its own with this.
_TAG = re.compile(rb"^[A-Za-z0-9_]*[\x00 ]*$")
_SPEC = re.compile(r"^(.+\.dat):(.+)$", re.IGNORECASE)
# The rank at the end of a tool name (``mot_3``, ``mot/mot_3.mot``), lower-cased: for a hint when the type is wrong.
_TOOL_RANK = re.compile(r"^(?:\w+/)?\w+_(\d+)(?:\.\w+)?$")

# Refused before reading: the game's archives are at most tens of megabytes.
MAX_ARCHIVE_BYTES = 1024 * 1024 * 1024

ENCRYPTED = "encrypted; decrypt it with the game's tools first"


@dataclass(frozen=True)
class Member:
    """One file in an archive: its ``index`` in the offset table, ``type`` tag, listed ``name``,
    ``offset`` of its data, ``size`` in bytes, and ``rank``: its place among the members sorted by
    offset, which the archive tool's name for it (:attr:`tool_name`) carries."""

    index: int
    type: str
    name: str
    offset: int
    size: int
    rank: int = 0

    @property
    def tool_name(self) -> str:
        """The archive tool's name for it: ``MOT_3``, extracted as ``MOT/MOT_3.mot``."""
        return tool_member_name(self.rank, self.type)

    def spellings(self) -> tuple[str, ...]:
        """Every name that finds it (case aside): ours, and the tool's with and without its folder."""
        file = f"{self.tool_name}.{self.type.lower()}"
        return self.name, self.tool_name, file, f"{self.type}/{file}"


@dataclass(frozen=True, eq=False)
class Archive:
    """An archive's members in table order, and what the reader tolerated (``warnings``)."""

    file: str
    data: bytes = field(repr=False)
    members: tuple[Member, ...]
    warnings: tuple[str, ...] = ()

    def member_bytes(self, member: Member) -> bytes:
        return self.data[member.offset:member.offset + member.size]

    def find(self, key: str) -> Member:
        """The member listed as ``key`` (``0003.mot``), with index ``key`` (``3``), or named ``key`` by the
        archive tool (``MOT_3``, ``MOT_3.mot``, ``MOT/MOT_3.mot``, also under the folders it extracts to:
        ``pl00_extracted/MOT/MOT_3.mot``); names are compared case-insensitively."""
        wanted = "/".join(key.replace("\\", "/").lower().split("/")[-2:])   # the tool's folder/file, any path above
        for member in self.members:
            if wanted in (n.lower() for n in member.spellings()) or (key.isdigit() and int(key) == member.index):
                return member
        rank = _TOOL_RANK.match(wanted)
        if rank and int(rank[1]) < len(self.members):
            other = next(m for m in self.members if m.rank == int(rank[1]))
            raise ArchiveError(f"no member {key!r}; the archive tool's member {other.rank} is {other.tool_name} "
                               f"(ours {other.name}): the tool numbers all members by offset, whatever their "
                               f"type (mot-preview list {self.file})", file=self.file)
        shown = ", ".join(m.name for m in self.members[:6]) + (", …" if len(self.members) > 6 else "")
        held = f"it holds {shown}" if self.members else "it holds no members"
        raise ArchiveError(f"no member {key!r}; {held} (mot-preview list {self.file})", file=self.file)


def member_name(index: int, tag: str) -> str:
    """The name a member is listed under: its index and type tag, ``0003.mot``."""
    return f"{index:04d}.{tag.lower() or 'bin'}"


def tool_member_name(rank: int, tag: str) -> str:
    """The archive tool's name for a member: its type tag and its rank among the members sorted by
    offset, blank slots left out, ``MOT_3`` [tool: ``DAT.gd`` extracts it as ``MOT/MOT_3.mot``]."""
    return f"{tag}_{rank}"


def read_archive(data: bytes, *, file: str | None = None) -> Archive:
    """Decode an archive's tables. Raises :class:`ArchiveError` (byte offset) for damage or encryption."""
    name = file or "<bytes>"
    data = bytes(data)

    def fail(offset: int, message: str):
        raise ArchiveError(message, offset=offset, file=name)

    if len(data) < COUNT.itemsize:
        fail(0, f"{len(data)} bytes; an archive starts with a u32 entry count")
    # A file given as an archive by mistake is said to be what it is, rather than called encrypted.
    kind = looks_like(data)
    if kind is not None:
        fail(0, f"this is {kind}, not an archive")
    count = int(np.frombuffer(data, COUNT, 1)[0])
    # The flags after the tags are not needed: a member's header may start
    # right after the tags [guess: the tool's archives always have them].
    tables = COUNT.itemsize + (OFFSET.itemsize + TAG.itemsize) * count
    if count == 0:
        fail(0, "entry count 0; an archive has at least its ROF trailer entry")
    if tables > len(data):
        fail(0, f"entry count {count} needs {tables} bytes of tables, the file has {len(data)}: {ENCRYPTED}")
    offsets = np.frombuffer(data, OFFSET, count, COUNT.itemsize).astype(np.int64)
    tag_at = COUNT.itemsize + OFFSET.itemsize * count
    chars = np.frombuffer(data, np.uint8, TAG.itemsize * count, tag_at).reshape(count, TAG.itemsize)
    bad = np.flatnonzero(~_plausible_tags(chars))
    if len(bad):
        i = int(bad[0])
        fail(tag_at + 4 * i, f"type tag {bytes(chars[i])!r} of entry {i} is not ASCII letters and digits: "
                             f"{ENCRYPTED}")
    warnings = []
    last = _tag(chars[-1])
    if last != TRAILER_TAG:
        warnings.append(f"byte {tag_at + 4 * (count - 1)}: the last entry's tag is {last!r}, not 'ROF'; "
                        f"taken as the trailer anyway")
    trailer = int(offsets[-1])
    trailer_at = COUNT.itemsize + OFFSET.itemsize * (count - 1)
    if not tables + MEMBER_HEADER <= trailer <= len(data):
        fail(trailer_at, f"the ROF trailer's offset {trailer} lies outside {tables + MEMBER_HEADER}…{len(data)} "
                         f"(after the tables and a 32-byte header, inside the file)")
    # Entries with offset 0 or no tag are blank slots [tool: skipped].
    used = np.flatnonzero((offsets[:-1] != 0) & (chars[:-1, 0] != 0) & (chars[:-1, 0] != ord(" ")))
    outside = used[(offsets[used] < tables + MEMBER_HEADER) | (offsets[used] > trailer - MEMBER_HEADER)]
    if len(outside):
        i = int(outside[0])
        fail(COUNT.itemsize + OFFSET.itemsize * i,
             f"entry {i}'s offset {int(offsets[i])} lies outside {tables + MEMBER_HEADER}…"
             f"{trailer - MEMBER_HEADER} (after the tables and its 32-byte header, before the trailer's)")
    # A member ends where the next one's header begins, the last where the trailer's does.
    order = used[np.argsort(offsets[used], kind="stable")]
    ends = np.append(offsets[order[1:]], trailer) - MEMBER_HEADER
    close = np.flatnonzero(ends < offsets[order])
    if len(close):
        here, after = int(order[close[0]]), int(order[close[0] + 1])
        fail(COUNT.itemsize + OFFSET.itemsize * after,
             f"entry {after}'s data at byte {int(offsets[after])} begins within 32 bytes of entry {here}'s "
             f"(byte {int(offsets[here])}); each member has a 32-byte header before its data")
    size = dict(zip(order.tolist(), (ends - offsets[order]).tolist()))
    rank = {int(i): r for r, i in enumerate(order.tolist())}
    members = tuple(Member(i, _tag(chars[i]), member_name(i, _tag(chars[i])), int(offsets[i]), size[i], rank[i])
                    for i in used.tolist())
    return Archive(file=name, data=data, members=members, warnings=tuple(warnings))


def _plausible_tags(chars: np.ndarray) -> np.ndarray:
    """(N, 4) tag bytes -> (N,) bool: letters, digits or underscores, then only NUL or space padding."""
    word = (((chars >= ord("0")) & (chars <= ord("9"))) | ((chars >= ord("A")) & (chars <= ord("Z")))
            | ((chars >= ord("a")) & (chars <= ord("z"))) | (chars == ord("_")))
    pad = (chars == 0) | (chars == ord(" "))
    return (word | pad).all(axis=1) & ~(pad[:, :-1] & word[:, 1:]).any(axis=1)


def _tag(chars: np.ndarray) -> str:
    return bytes(chars).rstrip(b"\0 ").decode("ascii")


def load_archive(path) -> Archive:
    """Read an archive file; an unreadable file is an ArchiveError naming it."""
    from preview.files.bounded import read_bounded

    name = os.fspath(path)
    data = read_bounded(name, MAX_ARCHIVE_BYTES, ArchiveError,
                        lambda: f"larger than {MAX_ARCHIVE_BYTES // 2**30} GiB; is this an archive?")
    return read_archive(data, file=name)


def is_member_spec(spec) -> bool:
    """Whether ``spec`` names an archive member, ``ARCHIVE.dat:MEMBER`` (and is not itself a file)."""
    text = os.fspath(spec)
    return bool(_SPEC.match(text)) and not os.path.exists(text)


def split_member_spec(spec: str) -> tuple[str, str]:
    """``"a/b.dat:0003.mot"`` -> ``("a/b.dat", "0003.mot")``."""
    found = _SPEC.match(os.fspath(spec))
    if not found:
        raise ArchiveError("expected ARCHIVE.dat:MEMBER", file=os.fspath(spec))
    return found[1], found[2]


def read_member(spec: str) -> bytes:
    """The bytes of member ``MEMBER`` of ``ARCHIVE.dat:MEMBER`` (by listed name or by index)."""
    return open_member(spec)[1]


def open_member(spec: str) -> tuple[Member, bytes]:
    """The member ``ARCHIVE.dat:MEMBER`` names, and its bytes."""
    path, key = split_member_spec(spec)
    archive = load_archive(path)
    member = archive.find(key)
    return member, archive.member_bytes(member)


def motion_specs(path: str, archive: Archive | None = None) -> list[str]:
    """``ARCHIVE.dat:NAME`` for every motion (``MOT``) member of an archive, in table order."""
    archive = archive or load_archive(path)
    return [f"{path}:{m.name}" for m in archive.members if m.type.upper() == "MOT"]


#: Member type tags of the game's model files (read by :mod:`preview.model`).
MODEL_TYPES = ("MD", "MDB", "SCR")


def model_member(archive: Archive) -> Member:
    """An archive's one model member (MD, MDB or SCR), for an archive given whole where a model is
    expected (``--model``, ``--skeleton``); an ArchiveError naming the archive when it holds none,
    or several (which one is the user's to say)."""
    path = archive.file
    models = [m for m in archive.members if m.type.upper() in MODEL_TYPES]
    if len(models) == 1:
        return models[0]
    if not models:
        raise ArchiveError("the archive holds no model (an MD, MDB or SCR member); name a model file "
                           f"or member (mot-preview list {path})", file=path)
    shown = ", ".join(m.name for m in models[:6]) + (", …" if len(models) > 6 else "")
    raise ArchiveError(f"the archive holds {len(models)} models ({shown}); name one, as "
                       f"{path}:{models[0].name}", file=path)


def model_spec(path: str) -> str:
    """``ARCHIVE.dat:NAME`` of the archive's one model member (:func:`model_member`)."""
    return f"{path}:{model_member(load_archive(path)).name}"


def is_archive_path(path) -> bool:
    """A plain ``.dat`` file (not a member spec): the inputs a batch expands into its motions."""
    text = os.fspath(path)
    return text.lower().endswith(".dat") and not is_member_spec(text)


# --------------------------------------------------------------------------
# Writing.


def write_dat(members: Sequence[tuple[str, bytes]], *, headers: Sequence[bytes] | None = None,
              flags: Sequence[int] = (0, 0, 0, 0, 0)) -> bytes:
    """An archive of ``(type tag, data)`` members, laid out as the archive tool writes one.

    Tables, then each member's 32-byte header (``headers``, default zeros) and
    data, then the ``ROF`` trailer: its header and a table of the members'
    offsets, padded to 32 bytes.
    """
    count = len(members) + 1
    out = bytearray(COUNT.itemsize + OFFSET.itemsize * count)
    for tag, _ in list(members) + [(TRAILER_TAG, b"")]:
        if not _TAG.match(tag.encode("ascii")) or len(tag) > 4:
            raise ValueError(f"type tag {tag!r}: expected up to 4 letters or digits")
        out += np.array([tag.encode("ascii")], TAG).tobytes()
    out += np.array([flags], dtype=FLAGS.base).tobytes()
    offsets = np.zeros(count, OFFSET)
    for i, (_, data) in enumerate(members):
        header = bytes(MEMBER_HEADER) if headers is None else headers[i]
        if len(header) != MEMBER_HEADER:
            raise ValueError(f"member {i}'s header: expected {MEMBER_HEADER} bytes, got {len(header)}")
        out += header
        offsets[i] = len(out)
        out += data
    out += TRAILER_HEADER
    offsets[-1] = len(out)
    out += TRAILER_MAGIC + np.array(list(offsets[:-1]) + [offsets[-1]], dtype="<u8").tobytes()
    out += bytes(-len(out) % 32)
    out[:COUNT.itemsize] = np.array([count], COUNT).tobytes()
    out[COUNT.itemsize:COUNT.itemsize + offsets.nbytes] = offsets.tobytes()
    return bytes(out)


# --------------------------------------------------------------------------
# What `list` and `unpack` do.


def listing(archive: Archive, warn=None) -> list[dict]:
    """One row per member: index, type, name, the archive tool's name, offset, size; motions also their
    frames and curves.

    A motion that does not read is listed with ``frames`` and ``curves``
    None, and ``warn`` hears why.
    """
    from preview.errors import MotFormatError
    from preview.mot.read import read_mot

    rows = []
    for member in archive.members:
        row = {"index": member.index, "type": member.type, "name": member.name, "tool_name": member.tool_name,
               "offset": member.offset, "size": member.size}
        if member.type.upper() == "MOT":
            spec = f"{archive.file}:{member.name}"
            try:
                motion = read_mot(archive.member_bytes(member), name=spec)
                row["frames"], row["curves"] = motion.frame_count, len(motion.curves)
            except MotFormatError as exc:
                row["frames"] = row["curves"] = None
                if warn:
                    warn(f"{exc}; listed without frames and curves")
        rows.append(row)
    return rows


def unpack(archive: Archive, directory: str) -> list[str]:
    """Write every member to ``directory/<listed name>``, each file atomically; returns the paths.

    ``directory`` is created if missing (its parent must exist). Raises
    :class:`preview.errors.OutputError` when it names something that is not
    a directory or cannot be made.
    """
    from preview.errors import OutputError
    from preview.files.atomic import make_output_directory, write_bytes_atomically

    if os.path.exists(directory) and not os.path.isdir(directory):
        raise OutputError("exists and is not a directory; expected a directory to unpack into", file=directory)
    make_output_directory(directory)
    if not os.access(directory, os.W_OK | os.X_OK):
        raise OutputError("cannot write in it: permission denied", file=directory)
    paths = []
    for member in archive.members:
        path = os.path.join(directory, member.name)
        write_bytes_atomically(path, archive.member_bytes(member))
        paths.append(path)
    return paths
