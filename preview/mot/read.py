"""Decode a ``.mot``: bytes ──read_mot──▶ Motion, every tolerated problem a warning naming its byte offset.
"""

from __future__ import annotations

import os

import numpy as np

from preview.errors import MotFormatError
from preview.mot.layout import (
    _PARAMS,
    GAMES,
    HEADER,
    MAGIC,
    TERMINATOR_CODE,
    Family,
    Game,
    _game,
    fitting_games,
    guess_game,
)
from preview.mot.motion import Curve, Motion
from preview.mot.pghalf import pghalf_to_float

# Records may share a data block [guess: nothing in the spec forbids it].
# Records with the same offset, family and key count get one decode: their
# curves hold the same arrays, made read-only so that no curve can change
# another. Otherwise overlapping blocks are read as long as the distinct blocks
# together need no more than this many times the bytes after the records.
# Without a limit a 260 kB file of 254 records stepping through one quantized
# block decodes 254 × 65535 keys, over 500 MB; with it, decoding is linear in
# the file size. Blocks that do not overlap never need more than 1.0 times.
OVERLAP_LIMIT = 1.0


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
            from preview.files.sniff import looks_like

            kind = looks_like(self.buf)
            if kind is not None and "model" in kind:
                self.fail(0, f"this is {kind}, not a motion; give it with --model, or as --skeleton")
            if kind is not None:
                self.fail(0, f"this is {kind}, not a motion (expected magic {MAGIC!r})")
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
