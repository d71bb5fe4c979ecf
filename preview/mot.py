"""Read and write Okami ``.mot`` motion files.

    bytes ──read_mot──▶ Motion ──write_mot──▶ bytes

The layout follows ``mot-format.md``: an 8-byte header, 8-byte curve records
ending with a terminator record, then one data block per animated curve. Each
table of the spec is one numpy structured dtype below, and each curve family is
one row of :data:`FAMILIES`; reader and writer share them, so they cannot
drift apart. God Hand's ``.mot``, from the same engine lineage, is one more
row of :data:`GAMES` (12-byte records with 4 flag bytes, the semi-precision
family at 48, the frame count stored without the +1); ``read_mot`` tells the
two apart where the record size against the data offsets leaves one reading.

Choices the spec leaves open (marked [guess] there) live here as named
constants: the pghalf subnormals (:func:`pghalf_to_float`), how far data
blocks may overlap (:data:`OVERLAP_LIMIT`), the writer's block alignment
(:data:`DATA_ALIGN`), and how the game is told from the bytes
(:func:`fitting_games`, :func:`guess_game`). A record list without its
terminator is read with a warning (an error with ``strict=True``).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace

import numpy as np

from .errors import MotFormatError

MAGIC = b"mtb3"
FPS = 30

HEADER = np.dtype([("magic", "S4"), ("frame_count", "<u2"), ("records", "u1"), ("loop", "u1")])
RECORD = np.dtype([("bone", "i1"), ("code", "u1"), ("keys", "<u2"), ("data", "<u4")])
RECORD_SINGLE = np.dtype([("bone", "i1"), ("code", "u1"), ("keys", "<u2"), ("value", "<f4")])
TERMINATOR = bytes.fromhex("7FFFFFFF00000000")
TERMINATOR_CODE = 0xFF

_PARAMS = ("p_base", "p_step", "m0_base", "m0_step", "m1_base", "m1_step")
QUANTIZED_HEADER = np.dtype([(name, "<u2") for name in _PARAMS])  # pghalf each
QUANTIZED_KEY = np.dtype([("frame", "u1"), ("qp", "u1"), ("qm0", "u1"), ("qm1", "u1")])
SEMI_HEADER = np.dtype([(name, "<f4") for name in _PARAMS])
SEMI_KEY = np.dtype([("frame", "<u2"), ("qp", "<u2"), ("qm0", "<u2"), ("qm1", "<u2")])
FULL_KEY = np.dtype([("frame", "<u2"), ("pad", "<u2"), ("p", "<f4"), ("m0", "<f4"), ("m1", "<f4")])

CHANNEL_NAMES = (
    "position.x", "position.y", "position.z",
    "rotation.x", "rotation.y", "rotation.z",
    "scale.x", "scale.y", "scale.z",
)

# Records may share a data block [guess: nothing in the spec forbids it].
# Records with the same offset, family and key count get one decode: their
# curves hold the same arrays, made read-only so that no curve can change
# another. Otherwise overlapping blocks are read as long as the distinct blocks
# together need no more than this many times the bytes after the records.
# Without a limit a 260 kB file of 254 records stepping through one quantized
# block decodes 254 × 65535 keys, over 500 MB; with it, decoding is linear in
# the file size. Blocks that do not overlap never need more than 1.0 times.
OVERLAP_LIMIT = 1.0

# The writer starts every data block at a multiple of this by default [guess:
# the game's own files have not been seen; 16 is what the PlatinumGames kin
# use]. ``write_mot(..., align=4)`` writes the public add-on's layout instead:
# blocks packed right after the terminator, in record order, which every
# block size (a multiple of 4) keeps 4-byte aligned. Readers take any offset.
DATA_ALIGN = 16


@dataclass(frozen=True)
class Family:
    """One row of the spec's family table."""

    name: str
    base: int  # property code of channel 0
    header: np.dtype | None  # data-block header, None when there is none
    key: np.dtype | None  # one key, None for single pose (value in the record)
    deltas: bool  # key frames stored as deltas from the previous key
    levels: int  # quantization levels of qp/qm0/qm1, 0 for unquantized


FAMILIES = (
    Family("single", 0, None, None, False, 0),
    Family("quantized", 16, QUANTIZED_HEADER, QUANTIZED_KEY, True, 255),
    Family("semi", 50, SEMI_HEADER, SEMI_KEY, False, 65535),
    Family("full", 80, None, FULL_KEY, False, 0),
)
FAMILY_BY_NAME = {f.name: f for f in FAMILIES}


# --------------------------------------------------------------------------
# Games: the same container as Okami's with another record size, terminator,
# family codes and frame count convention (mot-format.md, "God Hand").

GODHAND_RECORD = np.dtype([("bone", "i1"), ("code", "u1"), ("keys", "<u2"), ("flags", "u1", (4,)),
                           ("data", "<u4")])
GODHAND_RECORD_SINGLE = np.dtype([("bone", "i1"), ("code", "u1"), ("keys", "<u2"), ("flags", "u1", (4,)),
                                  ("value", "<f4")])
GODHAND_TERMINATOR = bytes.fromhex("7FFFFFFF") + bytes(8)
GODHAND_FAMILIES = tuple(replace(f, base=48) if f.name == "semi" else f for f in FAMILIES)
NO_FLAGS = (0, 0, 0, 0)


@dataclass(frozen=True)
class Game:
    """One game's variant of the layout: one row of :data:`GAMES`."""

    name: str  # what --game takes
    title: str  # how info names it
    record: np.dtype  # a curve record; the data field is an offset
    record_single: np.dtype  # the same record holding a single pose's value
    terminator: bytes  # the record that ends the list
    families: tuple[Family, ...]
    stored_frames: int  # the header's u16 is frame_count + this (God Hand: the last frame index)

    def family_of(self, code: int) -> Family | None:
        for fam in self.families:
            if fam.base <= code < fam.base + 9:
                return fam
        return None

    @property
    def family_by_name(self) -> dict[str, Family]:
        return {f.name: f for f in self.families}


GAMES = {
    "okami": Game("okami", "Okami", RECORD, RECORD_SINGLE, TERMINATOR, FAMILIES, 0),
    "godhand": Game("godhand", "God Hand", GODHAND_RECORD, GODHAND_RECORD_SINGLE, GODHAND_TERMINATOR,
                    GODHAND_FAMILIES, -1),
}
DEFAULT_GAME = "okami"


def family_of(code: int, game: str = DEFAULT_GAME) -> Family | None:
    """The family a property code belongs to in ``game``'s table, or None for an unknown code."""
    return GAMES[game].family_of(code)


def _game(name: str) -> Game:
    if name not in GAMES:
        raise ValueError(f"unknown game {name!r}; expected one of {', '.join(GAMES)}")
    return GAMES[name]


def fitting_games(buf: bytes) -> list[str]:
    """The games whose record layout these bytes fit whole, in :data:`GAMES` order.

    A layout fits whole when, read with its record size, the first
    terminator (property 0xFF) is the last record the header counts and
    every animated record before it (a known family, at least one key)
    points past the records and inside the file. When both fit, the ones
    whose terminator is that game's exact bytes are kept, if any. An Okami
    file read with 12-byte records (or a God Hand file with 8-byte ones)
    meets that only by coincidence (data bytes that look like a terminator
    and offsets that happen to land in the file); a file with no curves and
    room for either terminator fits both. Nothing is decoded here.
    """
    evidence = {name: _layout_evidence(buf, game) for name, game in GAMES.items()}
    whole = [name for name, (_, fits, _) in evidence.items() if fits]
    exact = [name for name, (_, _, same) in evidence.items() if same]
    return exact if len(whole) > 1 and exact else whole


def guess_game(buf: bytes) -> tuple[str, str | None]:
    """The game to read ``buf`` as when :func:`fitting_games` finds none: (name, why, for a warning).

    The record size against the offsets decides: the one layout whose
    animated records all point past the records and inside the file (its
    terminator missing or misplaced), else Okami's.
    """
    offsets = [name for name, game in GAMES.items() if _layout_evidence(buf, game)[0]]
    if len(offsets) == 1:
        game = GAMES[offsets[0]]
        return game.name, (f"neither record layout fits whole; read with {game.title}'s "
                           f"{game.record.itemsize}-byte records, the only ones whose records and data offsets "
                           f"fit the file (pass --game to choose)")
    return DEFAULT_GAME, (f"neither record layout fits; read with {GAMES[DEFAULT_GAME].title}'s "
                          f"{GAMES[DEFAULT_GAME].record.itemsize}-byte records (pass --game to choose)")


def _layout_evidence(buf: bytes, game: Game) -> tuple[bool, bool, bool]:
    """Reading ``buf`` with ``game``'s records: (data offsets fit, fits whole, its exact terminator ends them).

    The offsets fit when the records read (up to the first terminator, or
    all the header counts when there is none) lie in the file and every
    animated one among them points past all the records the header counts
    and inside the file, as the reader requires.
    """
    if len(buf) < HEADER.itemsize:
        return False, False, False
    count, size = buf[6], game.record.itemsize
    available = min(count, (len(buf) - HEADER.itemsize) // size)
    recs = np.frombuffer(buf, game.record, count=available, offset=HEADER.itemsize)
    term = np.flatnonzero(recs["code"] == TERMINATOR_CODE)
    if not len(term) and available < count:
        return False, False, False
    curves = recs[:int(term[0])] if len(term) else recs
    end = HEADER.itemsize + size * count
    animated = np.array([(f := game.family_of(int(c))) is not None and f.key is not None
                         for c in curves["code"]], dtype=bool) & (curves["keys"] > 0)
    data = curves["data"][animated]
    offsets = bool(np.all((data >= end) & (data < len(buf))))
    whole = offsets and len(term) > 0 and int(term[0]) == count - 1
    return offsets, whole, whole and buf[end - size:end] == game.terminator


# --------------------------------------------------------------------------
# pghalf: 1 sign bit, 6 exponent bits, 9 mantissa bits, bias 47.

PGHALF_BIAS = 47


def pghalf_to_float(h) -> np.ndarray:
    """Decode pghalf bit patterns (any shape of uint16) to float64.

    ``(-1)^s · 2^(e-47) · (1 + m/512)`` for every exponent, 63 included
    (65 536 … 130 944), as the public Okami and God Hand tools decode it
    [tool]; e = 0 is read as subnormal (``2^-46 · m/512``), which differs
    from their reading by less than 1e-14 [guess, see mot-format.md].
    Every code is finite.
    """
    h = np.asarray(h, dtype=np.uint16).astype(np.int64)
    sign = np.where(h >> 15, -1.0, 1.0)
    e = (h >> 9) & 0x3F
    m = (h & 0x1FF).astype(np.float64)
    normal = np.ldexp(1.0 + m / 512.0, e - PGHALF_BIAS)
    subnormal = np.ldexp(m / 512.0, 1 - PGHALF_BIAS)
    return sign * np.where(e == 0, subnormal, normal)


# The largest positive code: exponent 63, mantissa 511, 2^16 · (1 + 511/512) = 130 944.
_PGHALF_MAX_CODE = 0x7FFF


def _pghalf_table() -> np.ndarray:
    global _PGHALF_TABLE
    if _PGHALF_TABLE is None:
        _PGHALF_TABLE = pghalf_to_float(np.arange(_PGHALF_MAX_CODE + 1, dtype=np.uint16))
    return _PGHALF_TABLE


_PGHALF_TABLE = None


def float_to_pghalf(x) -> np.ndarray:
    """Encode floats as the nearest pghalf (uint16). Raises ValueError past ±130944."""
    x = np.asarray(x, dtype=np.float64)
    if not np.all(np.isfinite(x)):
        raise ValueError("pghalf cannot store non-finite values")
    mag = np.abs(x)
    # Magnitudes are monotone in the 15 low bits, so search the table of all
    # positive finite codes for the nearest one.
    table = _pghalf_table()
    if np.any(mag > table[-1]):
        raise ValueError(f"value {x.flat[np.argmax(mag)]} is beyond the pghalf range ±{table[-1]}")
    hi = np.clip(np.searchsorted(table, mag, side="left"), 0, len(table) - 1)
    lo = np.clip(hi - 1, 0, None)
    code = np.where(np.abs(table[lo] - mag) <= np.abs(table[hi] - mag), lo, hi)
    return (code | np.where(np.signbit(x) & (code > 0), 0x8000, 0)).astype(np.uint16)


def _pghalf_round(x: float, direction: int) -> int:
    """The pghalf code nearest to x that is <= x (direction -1) or >= x (+1)."""
    code = int(float_to_pghalf(x))
    # Value is monotone in this signed ordinal: +mag for positive codes, -mag for negative.
    ordinal = -(code & 0x7FFF) if code & 0x8000 else code
    while True:
        code = ordinal if ordinal >= 0 else 0x8000 | -ordinal
        value = float(pghalf_to_float(code))
        if (value <= x) if direction < 0 else (value >= x):
            return code
        ordinal += direction


# --------------------------------------------------------------------------
# The data model.


@dataclass(eq=False)
class Curve:
    """One animated property of one bone.

    ``frames``: (K,) int64 key frames, strictly increasing.
    ``values``, ``tangent_in`` (m0), ``tangent_out`` (m1): (K,) float64, in the
    channel's unit (position: model units; rotation: radians; scale: factor);
    tangents are per unit of the Hermite parameter t, not per frame.
    A single-pose curve has K = 1 and zero tangents. An unknown property code
    has K = 0 and keeps its raw record in ``keys``/``data``. Curves read from
    a data block hold read-only arrays, which records sharing that block share
    (see :data:`OVERLAP_LIMIT`). ``game`` names the code table ``code`` is
    read in (:data:`GAMES`); ``flags`` are God Hand's 4 record bytes, kept
    as read (zeros for Okami, whose records have none).
    """

    bone: int
    code: int
    frames: np.ndarray
    values: np.ndarray
    tangent_in: np.ndarray
    tangent_out: np.ndarray
    keys: int = 0  # the record's key count (meaningful for unknown codes)
    data: int = 0  # the record's raw data field (offset), for unknown codes
    offset: int | None = None  # byte offset of the data block, when read from a file
    flags: tuple[int, int, int, int] = NO_FLAGS  # God Hand's 4 flag bytes
    game: str = DEFAULT_GAME  # whose code table ``code`` belongs to

    @property
    def family(self) -> str:
        fam = family_of(self.code, self.game)
        return fam.name if fam else "unknown"

    @property
    def channel(self) -> int | None:
        """0–8 (position x/y/z, rotation x/y/z, scale x/y/z), None when unknown."""
        fam = family_of(self.code, self.game)
        return None if fam is None else self.code - fam.base

    @property
    def channel_name(self) -> str | None:
        ch = self.channel
        return None if ch is None else CHANNEL_NAMES[ch]

    @classmethod
    def make(cls, bone: int, family: str, channel: int | str, frames, values,
             tangent_in=None, tangent_out=None, *, game: str = DEFAULT_GAME, flags=NO_FLAGS) -> Curve:
        """Build a curve from plain lists. ``channel`` is 0–8 or a name like ``"rotation.y"``;
        ``game`` picks the code table (the family's code differs between games)."""
        if isinstance(channel, str):
            channel = CHANNEL_NAMES.index(channel)
        frames = np.atleast_1d(np.asarray(frames, dtype=np.int64))
        values = np.atleast_1d(np.asarray(values, dtype=np.float64))
        zeros = np.zeros_like(values)
        t_in = zeros if tangent_in is None else np.atleast_1d(np.asarray(tangent_in, dtype=np.float64))
        t_out = zeros if tangent_out is None else np.atleast_1d(np.asarray(tangent_out, dtype=np.float64))
        return cls(bone, _game(game).family_by_name[family].base + channel, frames, values, t_in, t_out,
                   keys=len(frames), flags=tuple(int(f) for f in flags), game=game)


@dataclass(eq=False)
class Motion:
    """A decoded ``.mot``: ``frame_count`` frames at :data:`FPS`, ``loop``, curves in file order.

    ``warnings``: things the reader tolerated (missing terminator, keys past the
    last frame, non-finite values), each naming its byte offset. ``game``: the
    layout the file was read with (a key of :data:`GAMES`).
    """

    frame_count: int
    loop: bool
    curves: list[Curve] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    magic: bytes = MAGIC
    game: str = DEFAULT_GAME

    @property
    def known(self) -> list[Curve]:
        return [c for c in self.curves if c.channel is not None]

    @property
    def unknown(self) -> list[Curve]:
        return [c for c in self.curves if c.channel is None]


# --------------------------------------------------------------------------
# Reading.


def read_mot(source, *, any_magic: bool = False, strict: bool = False,
             name: str | None = None, game: str | None = None) -> Motion:
    """Decode a ``.mot`` from a path or from bytes.

    ``any_magic``: read a file whose magic is not ``mtb3`` anyway.
    ``strict``: make tolerated problems (see ``Motion.warnings``) errors.
    ``game``: ``"okami"`` or ``"godhand"`` (:data:`GAMES`); None detects it
    from the bytes (:func:`fitting_games`): the one layout that fits, Okami
    when none does (its own errors then say what is wrong), and an error
    asking for the game when both do.
    Raises :class:`MotFormatError` (with the byte offset) on structural damage
    and ``OSError`` when a path cannot be read.
    """
    if game is not None:
        _game(game)
    if isinstance(source, (bytes, bytearray, memoryview)):
        buf = bytes(source)
        name = name or "<bytes>"
    else:
        name = name or os.fspath(source)
        with open(source, "rb") as fh:
            buf = fh.read()
    return _Reader(buf, name, any_magic=any_magic, strict=strict, game=game).read()


class _Reader:
    def __init__(self, buf: bytes, name: str, *, any_magic: bool, strict: bool, game: str | None = None):
        self.buf = buf
        self.name = name
        self.any_magic = any_magic
        self.strict = strict
        self.game = None if game is None else GAMES[game]
        self.guessed: str | None = None  # why the game was guessed, when the bytes fit neither layout
        self.warnings: list[str] = []

    def detect_game(self) -> Game:
        """The game the bytes say (see :func:`fitting_games`); a guess is noted for a warning."""
        fits = fitting_games(self.buf)
        if len(fits) > 1:
            sizes = " and ".join(f"{GAMES[g].title}'s {GAMES[g].record.itemsize}-byte" for g in fits)
            self.fail(HEADER.itemsize, f"the records fit both {sizes} layout, which read the file differently; "
                      f"pass --game {' or --game '.join(fits)}")
        if fits:
            return GAMES[fits[0]]
        name, self.guessed = guess_game(self.buf)
        return GAMES[name]

    def fail(self, offset: int, message: str):
        raise MotFormatError(message, offset=offset, file=self.name)

    def warn(self, offset: int, message: str):
        if self.strict:
            self.fail(offset, message)
        self.warnings.append(f"byte {offset}: {message}")

    def read(self) -> Motion:
        buf = self.buf
        if len(buf) < HEADER.itemsize:
            self.fail(0, f"truncated header: expected {HEADER.itemsize} bytes, the file has {len(buf)}")
        head = np.frombuffer(buf, HEADER, count=1)[0]
        magic = bytes(head["magic"]).ljust(4, b"\0")
        if magic != MAGIC and not self.any_magic:
            self.fail(0, f"expected magic {MAGIC!r}, found {magic!r} (pass --any-magic to read it anyway)")
        game = self.game = self.game or self.detect_game()
        frame_count = int(head["frame_count"]) - game.stored_frames
        count = int(head["records"])
        loop = int(head["loop"])
        if loop not in (0, 1):
            self.warn(7, f"loop flag is {loop}, expected 0 or 1; taken as looping")

        size = game.record.itemsize
        end_records = HEADER.itemsize + size * count
        available = min(count, (len(buf) - HEADER.itemsize) // size)
        records = np.frombuffer(buf, game.record, count=available, offset=HEADER.itemsize)
        singles = np.frombuffer(buf, game.record_single, count=available, offset=HEADER.itemsize)

        # The list ends at the first terminator; records the header counts past
        # it need not be in the file.
        term = np.flatnonzero(records["code"] == TERMINATOR_CODE)
        if len(term):
            n_curves = int(term[0])
            if n_curves != count - 1:
                self.warn(HEADER.itemsize + size * n_curves,
                          f"terminator is record {n_curves} but the header counts {count} records "
                          f"(terminator included); the records after it are ignored")
        elif available < count:
            self.fail(HEADER.itemsize + size * available,
                      f"record count {count} runs past the end of the file: "
                      f"{count} records need bytes 8–{end_records}, the file has {len(buf)}")
        else:
            # No terminator [guess]: exporters in the wild forget it and the curves before are still
            # good, so every record the header counts is taken as a curve, with a warning (an error
            # with strict=True).
            self.warn(end_records, f"no terminator record among the {count} records; all taken as curves")
            n_curves = count

        self.blocks: dict[tuple[int, str, int], tuple[np.ndarray, ...]] = {}
        self.block_bytes = 0
        self.block_room = OVERLAP_LIMIT * (len(buf) - end_records)
        # Hostile values (signalling NaNs, inf × 0) would make numpy warn on
        # stderr; check_finite reports them instead, with their byte offset.
        with np.errstate(all="ignore"):
            curves = [self.read_curve(i, records[i], singles[i], end_records, frame_count)
                      for i in range(n_curves)]
        curves = [c for c in curves if c is not None]  # records skipped with a warning
        if self.guessed:
            # Last, so that what made the layout unclear (a missing terminator, a
            # bad offset) is reported first; under strict that has already failed.
            self.warn(HEADER.itemsize, self.guessed)
        return Motion(frame_count, bool(loop), curves, self.warnings, magic, game.name)

    def read_curve(self, i, rec, single, end_records, frame_count) -> Curve | None:
        game = self.game
        at = HEADER.itemsize + game.record.itemsize * i
        value_at = at + game.record.fields["data"][1]  # 4 in Okami's record, 8 in God Hand's
        bone, code, keys, data = int(rec["bone"]), int(rec["code"]), int(rec["keys"]), int(rec["data"])
        kept = {"keys": keys, "data": data, "game": game.name}
        if "flags" in game.record.names:
            kept["flags"] = tuple(int(f) for f in rec["flags"])
        fam = game.family_of(code)
        empty = np.zeros(0)
        if fam is None:
            return Curve(bone, code, empty.astype(np.int64), empty, empty, empty, **kept)
        if fam.key is None:  # single pose: the value is in the record
            if keys != 1:
                self.warn(at + 2, f"single-pose curve has keyframe count {keys}, expected 1")
            value = np.array([float(single["value"])])
            self.check_finite(value, value_at)
            return Curve(bone, code, np.zeros(1, np.int64), value, np.zeros(1), np.zeros(1), **kept)

        if keys == 0:
            # Nothing to decode; the public add-on skips such a record too, so
            # it is a value problem (a warning), not damage to the structure.
            self.warn(at + 2, f"keyframe count 0 for a {fam.name} curve (bone {bone}, code {code}), "
                      "expected at least 1; the record is skipped")
            return None
        if data < end_records:
            self.fail(value_at, f"data offset {data} points inside the header/records, which end at byte {end_records}")
        if data >= len(self.buf):
            self.fail(value_at, f"data offset {data} is outside the file ({len(self.buf)} bytes)")
        header_size = fam.header.itemsize if fam.header is not None else 0
        need = header_size + keys * fam.key.itemsize
        if data + need > len(self.buf):
            self.fail(data, f"{fam.name} key data truncated: {keys} keys need {need} bytes from byte {data}, "
                      f"the file has {len(self.buf) - data}")
        block = (data, fam.name, keys)
        if block not in self.blocks:
            self.block_bytes += need
            if self.block_bytes > self.block_room:
                self.fail(value_at, f"data blocks overlap: with this {fam.name} block ({need} bytes from byte "
                          f"{data}) the curves need {self.block_bytes} bytes of distinct data, more than the "
                          f"{len(self.buf) - end_records} bytes after the records")
            self.blocks[block] = self.read_block(fam, data, keys, frame_count)
        frames, p, m0, m1 = self.blocks[block]
        return Curve(bone, code, frames, p, m0, m1, offset=data, **kept)

    def read_block(self, fam: Family, data: int, keys: int, frame_count: int) -> tuple[np.ndarray, ...]:
        """Decode one validated data block: read-only (frames, p, m0, m1), each (keys,)."""
        header_size = fam.header.itemsize if fam.header is not None else 0
        raw = np.frombuffer(self.buf, fam.key, count=keys, offset=data + header_size)
        frames = raw["frame"].astype(np.int64)
        if fam.deltas:
            frames = np.cumsum(frames)
        if fam.name == "full":
            p, m0, m1 = (raw[n].astype(np.float64) for n in ("p", "m0", "m1"))
        else:
            head = np.frombuffer(self.buf, fam.header, count=1, offset=data)[0]
            params = np.array([head[n] for n in _PARAMS])
            if fam.name == "quantized":
                params = pghalf_to_float(params.astype(np.uint16))
            else:
                params = params.astype(np.float64)
            self.check_finite(params, data)
            p, m0, m1 = (params[2 * j] + params[2 * j + 1] * raw[q].astype(np.float64)
                         for j, q in enumerate(("qp", "qm0", "qm1")))

        bad = np.flatnonzero(np.diff(frames) <= 0)
        if len(bad):
            k = int(bad[0]) + 1
            self.fail(data + header_size + k * fam.key.itemsize,
                      f"key {k} is at frame {frames[k]}, not after key {k - 1} at frame {frames[k - 1]}; "
                      f"key frames must increase")
        if frames[-1] >= max(frame_count, 1):
            self.warn(data + header_size + (keys - 1) * fam.key.itemsize,
                      f"last key at frame {frames[-1]} is past the last frame {frame_count - 1}")
        for arr in (p, m0, m1):
            self.check_finite(arr, data)
        for arr in (frames, p, m0, m1):
            arr.flags.writeable = False
        return frames, p, m0, m1

    def check_finite(self, arr, offset):
        if not np.all(np.isfinite(arr)):
            self.warn(offset, "non-finite value (NaN or infinity) in curve data; "
                      "posing uses the skeleton's rest value where it occurs")


# --------------------------------------------------------------------------
# Writing.


def write_mot(motion: Motion, *, magic: bytes | None = None, align: int = DATA_ALIGN,
              game: str | None = None) -> bytes:
    """Encode a Motion as ``.mot`` bytes.

    Data blocks follow the terminator in record order, each starting at a
    multiple of ``align`` bytes (default :data:`DATA_ALIGN`, 16; 4 packs them
    with no padding, byte for byte as the public Okami add-on lays them out).
    ``game`` (default: the motion's own, Okami for a new Motion) picks the
    layout of :data:`GAMES`: ``"godhand"`` writes 12-byte records with each
    curve's ``flags``, the semi-precision family at 48–56 and the last frame
    index in the header. Known curves are written by family and channel, so
    a motion read from one game writes as the other; Okami's records have no
    room for flags, which are dropped there.

    Quantized and semi-precision curves are quantized here: each of p, m0 and
    m1 gets ``base`` = its minimum (rounded down to the stored precision) and
    ``step`` = range / levels (rounded up), so every value is within half a
    step of the original. Full precision stores float32. Raises ValueError for
    what the format cannot hold (more than 254 curves, a quantized key gap
    over 255 frames, frames beyond 65535, a frame count the header cannot
    store, an unknown curve whose code the other game would read as a curve).
    """
    target = _game(game or motion.game or DEFAULT_GAME)
    curves = motion.curves
    if not isinstance(align, int) or align < 1:
        raise ValueError(f"align must be a positive number of bytes, got {align!r}")
    if len(curves) > 254:
        raise ValueError(f"{len(curves)} curves: a .mot holds at most 254 (record count is a u8)")
    stored_frames = motion.frame_count + target.stored_frames
    if not 0 <= stored_frames <= 0xFFFF:
        lo, hi = -target.stored_frames, 0xFFFF - target.stored_frames
        raise ValueError(f"frame count {motion.frame_count} cannot be stored in {target.title}'s header "
                         f"(a u16 holding frame count {target.stored_frames:+d}): expected {lo}..{hi}")
    count = len(curves) + 1
    size = target.record.itemsize
    out = bytearray()
    head = np.zeros(1, HEADER)
    head[0] = (magic or motion.magic or MAGIC, stored_frames, count, int(bool(motion.loop)))
    out += head.tobytes()
    out += bytes(size * count)
    records = np.zeros(count, target.record)
    has_flags = "flags" in target.record.names
    for i, curve in enumerate(curves):
        fam = family_of(curve.code, curve.game)
        flags = {"flags": curve.flags} if has_flags else {}
        if fam is None:
            if curve.game != target.name and target.family_of(curve.code) is not None:
                raise ValueError(f"curve {i} has code {curve.code}, unknown in {GAMES[curve.game].title}'s "
                                 f"table but a {target.family_of(curve.code).name} curve in "
                                 f"{target.title}'s; it cannot be written there")
            records[i] = _record(target.record, bone=curve.bone, code=curve.code, keys=curve.keys,
                                 data=curve.data, **flags)
            continue
        code = target.family_by_name[fam.name].base + (curve.code - fam.base)
        if fam.key is None:
            single = _record(target.record_single, bone=curve.bone, code=code, keys=1, value=curve.values[0],
                             **flags)
            records[i] = single.view(target.record)
            continue
        block = _encode_block(fam, curve)
        out += bytes(-len(out) % align)
        records[i] = _record(target.record, bone=curve.bone, code=code, keys=len(curve.frames), data=len(out),
                             **flags)
        out += block
    records[-1] = np.frombuffer(target.terminator, target.record)[0]
    out[HEADER.itemsize:HEADER.itemsize + size * count] = records.tobytes()
    return bytes(out)


def _record(dtype: np.dtype, **fields) -> np.ndarray:
    """One record of ``dtype`` (a 0-d structured array) with the given fields, the rest zero."""
    rec = np.zeros((), dtype)
    for name, value in fields.items():
        rec[name] = value
    return rec


def _encode_block(fam: Family, curve: Curve) -> bytes:
    frames = np.asarray(curve.frames, dtype=np.int64)
    if len(frames) == 0 or len(frames) > 0xFFFF:
        raise ValueError(f"a {fam.name} curve needs 1 to 65535 keys, got {len(frames)}")
    if np.any(np.diff(frames) <= 0) or frames[0] < 0 or frames[-1] > 0xFFFF:
        raise ValueError("key frames must be increasing integers in 0..65535")
    keys = np.zeros(len(frames), fam.key)
    if fam.deltas:
        deltas = np.diff(frames, prepend=0)
        if np.any(deltas > 0xFF):
            raise ValueError("quantized curves cannot have a key gap over 255 frames")
        keys["frame"] = deltas
    else:
        keys["frame"] = frames
    columns = (curve.values, curve.tangent_in, curve.tangent_out)
    if fam.name == "full":
        keys["pad"] = 0xFFFF
        for name, col in zip(("p", "m0", "m1"), columns):
            keys[name] = col
        return keys.tobytes()
    header = np.zeros(1, fam.header)
    for j, (q, col) in enumerate(zip(("qp", "qm0", "qm1"), columns)):
        base_code, step_code, base, step = _quantizer(fam, np.asarray(col, dtype=np.float64))
        header[0][_PARAMS[2 * j]] = base_code
        header[0][_PARAMS[2 * j + 1]] = step_code
        levels = np.zeros_like(col) if step == 0 else np.rint((col - base) / step)
        keys[q] = np.clip(levels, 0, fam.levels)
    return header.tobytes() + keys.tobytes()


def _quantizer(fam: Family, col: np.ndarray):
    """(stored base, stored step, decoded base, decoded step) covering ``col``."""
    if not np.all(np.isfinite(col)):
        raise ValueError("cannot quantize non-finite values")
    lo, hi = float(col.min()), float(col.max())
    if fam.name == "quantized":
        base_code = _pghalf_round(lo, -1)
        base = float(pghalf_to_float(base_code))
        span = (hi - base) / fam.levels
        step_code = _pghalf_round(span, +1) if span > 0 else 0
        return base_code, step_code, base, float(pghalf_to_float(step_code))
    base32 = np.float32(lo)
    if float(base32) > lo:
        base32 = np.nextafter(base32, np.float32(-np.inf))
    span = (hi - float(base32)) / fam.levels
    step32 = np.float32(span)
    if float(step32) < span:
        step32 = np.nextafter(step32, np.float32(np.inf))
    return base32, step32, float(base32), float(step32)


def quantum(curve: Curve) -> np.ndarray:
    """Half a quantization step for (p, m0, m1) of a curve as :func:`write_mot` would store it.

    The largest round-trip error per column; 0 for full precision and single
    pose apart from float32 rounding. Shape (3,).
    """
    fam = family_of(curve.code, curve.game)
    if fam is None or fam.levels == 0:
        return np.zeros(3)
    cols = (curve.values, curve.tangent_in, curve.tangent_out)
    return np.array([_quantizer(fam, np.asarray(c, np.float64))[3] / 2 for c in cols])
