"""The ``.mot`` layout as data: one numpy dtype per table of ``mot-format.md``, one row per curve family
and per game, and how the game is told from the bytes.

    bytes ──fitting_games / guess_game──▶ the game ──GAMES[game]──▶ Game (record dtype, families, terminator)

Reader (:mod:`.read`) and writer (:mod:`.write`) both take their layout from here, so they cannot drift apart.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

MAGIC = b"mtb3"
FPS = 30
#: Output frames a second and playback speeds a render accepts (inclusive): beyond them a frame's
#: delay or the frame count overflows what any output holds.
FPS_RANGE = (0.1, 1000.0)
SPEED_RANGE = (1e-3, 1e3)
#: Frames a motion can have (the header's u16 count): --start and --end lie within ± this.
MAX_FRAMES = 65_535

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

#: The bone indices a curve record can hold (a signed byte): -1 is the root, 0..127 the bones.
ROOT_INDEX = -1
MAX_MOT_INDEX = 127

CHANNEL_NAMES = (
    "position.x", "position.y", "position.z",
    "rotation.x", "rotation.y", "rotation.z",
    "scale.x", "scale.y", "scale.z",
)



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
