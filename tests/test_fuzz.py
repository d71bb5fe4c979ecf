"""Hostile and random input to the .mot reader: a Motion that samples, or a MotFormatError, nothing else.

Property tests (hypothesis) feed the reader random bytes, writer-made files
damaged in the places a real exporter or a disk gets wrong, and files whose
data blocks overlap; :func:`support.fuzzing.check_outcome` is the oracle. The limits
tests build hostile files by hand and bound what the reader allocates for
them. The long coverage-guided campaign is ``bench/fuzz.py``, run by
``pytest -m fuzz``.
"""

from __future__ import annotations

import os
import struct
import subprocess
import sys
import tracemalloc

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import GH_TERMINATOR, ROOT, TERMINATOR, gh_header, gh_record, header, record
from preview.errors import MotFormatError
from preview.mot.layout import GAMES, family_of
from preview.mot.motion import Curve, Motion
from preview.mot.read import read_mot
from preview.mot.write import quantum, write_mot
from support.fuzzing import (
    BLOCK_FAMILIES,
    FAMILY_NAMES,
    check_outcome,
    claim_everything,
    shared_block_file,
    staircase_file,
)

# Bounded so the whole file stays within a few seconds per test on a shared
# machine; the campaign in bench/fuzz.py is where the volume is.
# MOT_FUZZ_EXAMPLES raises it for a deeper run of the same properties.
settings.register_profile(
    "mot-fuzz", max_examples=int(os.environ.get("MOT_FUZZ_EXAMPLES", "100")), deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
FUZZ = settings.get_profile("mot-fuzz")

U16, U32 = 0xFFFF, 0xFFFFFFFF

# --------------------------------------------------------------------------
# Strategies: motions the writer can encode, of all four families.

UNKNOWN_CODES = [c for c in range(255) if family_of(c) is None]
VALUE_RANGE = {  # what each family's stored form holds comfortably
    "single": 1e30, "quantized": 1e4, "semi": 1e6, "full": 1e30,
}


def columns(family: str, n: int):
    bound = VALUE_RANGE[family]
    return st.lists(st.floats(-bound, bound, allow_nan=False, allow_subnormal=True), min_size=n, max_size=n)


@st.composite
def curves(draw, family: str | None = None, max_keys: int = 24) -> Curve:
    """One curve of ``family`` (any, or an unknown code when None draws it)."""
    family = family or draw(st.sampled_from(FAMILY_NAMES + ("unknown",)))
    bone = draw(st.integers(-128, 127))
    if family == "unknown":
        empty = np.zeros(0)
        return Curve(bone, draw(st.sampled_from(UNKNOWN_CODES)), empty.astype(np.int64), empty, empty, empty,
                     keys=draw(st.integers(0, U16)), data=draw(st.integers(0, U32)))
    channel = draw(st.integers(0, 8))
    if family == "single":
        return Curve.make(bone, family, channel, [0], draw(columns(family, 1)))
    n = draw(st.integers(1, max_keys))
    if family == "quantized":
        deltas = [draw(st.integers(0, 255))] + draw(st.lists(st.integers(1, 255), min_size=n - 1, max_size=n - 1))
        frames = np.cumsum(deltas)
    else:
        frames = sorted(draw(st.sets(st.integers(0, U16), min_size=n, max_size=n)))
    return Curve.make(bone, family, channel, frames, draw(columns(family, n)), draw(columns(family, n)),
                      draw(columns(family, n)))


@st.composite
def motions(draw, families=None, min_curves: int = 0, max_curves: int = 6) -> Motion:
    family = st.sampled_from(families) if families else st.none()
    found = draw(st.lists(family.flatmap(curves), min_size=min_curves, max_size=max_curves))
    return Motion(frame_count=draw(st.integers(0, U16)), loop=draw(st.booleans()), curves=found)


def layout(data: bytes, game: str = "okami"):
    """(record count, [(record offset, keys, data offset, family or None)]) of the records inside the file,
    read with ``game``'s record size."""
    size = GAMES[game].record.itemsize
    count = data[6]
    rows = []
    for i in range(count):
        at = 8 + size * i
        if at + size > len(data):
            break
        _, code, keys = struct.unpack_from("<bBH", data, at)
        (offset,) = struct.unpack_from("<I", data, at + size - 4)
        rows.append((at, keys, offset, family_of(code, game)))
    return count, rows


def landmarks(data: bytes, game: str = "okami") -> list[int]:
    """Byte positions where a cut or a pointer tells the reader's checks apart."""
    count, rows = layout(data, game)
    size = GAMES[game].record.itemsize
    end_records = 8 + size * count
    marks = set(range(9)) | {end_records - 1, end_records, end_records + 1, len(data) - 1, len(data)}
    for at, keys, offset, fam in rows:
        marks |= {at + d for d in (1, 2, 4, size - 4, size - 1)}
        if fam is not None and fam.key is not None:
            head = fam.header.itemsize if fam.header is not None else 0
            marks |= {offset, offset + 1, offset + head - 1, offset + head, offset + head + fam.key.itemsize,
                      offset + head + keys * fam.key.itemsize - 1}
    return sorted(m for m in marks if 0 <= m <= len(data))


# --------------------------------------------------------------------------
# Mutations of a writer-made file.


@st.composite
def field_extremes(draw, data: bytes, game: str = "okami") -> bytes:
    """One header or record field set to an extreme: 0, 1, 255, 0xFFFF, 0xFFFFFFFF, or a hostile pointer
    (God Hand's flag bytes too)."""
    buf = bytearray(data)
    count, rows = layout(data, game) if len(data) >= 8 else (0, [])
    size = GAMES[game].record.itemsize
    end_records = 8 + size * count
    fields = ["frame_count", "records", "loop"] + (["bone", "code", "keys", "data"] if rows else [])
    if rows and size == 12:
        fields.append("flags")
    which = draw(st.sampled_from(fields))
    if which == "frame_count":
        struct.pack_into("<H", buf, 4, draw(st.sampled_from([0, 1, 2, U16, draw(st.integers(0, U16))])))
    elif which == "records":
        buf[6] = draw(st.sampled_from([0, 1, 2, 255, max(count - 1, 0), min(count + 1, 255)]))
    elif which == "loop":
        buf[7] = draw(st.sampled_from([0, 1, 2, 255]))
    else:
        at, keys, _, _ = draw(st.sampled_from(rows))
        offsets = [r[2] for r in rows]
        if which == "bone":
            struct.pack_into("<b", buf, at, draw(st.sampled_from([-128, -1, 0, 127])))
        elif which == "code":
            buf[at + 1] = draw(st.sampled_from([0, 8, 9, 15, 16, 24, 25, 47, 48, 49, 50, 56, 57, 58, 59, 64, 80, 88,
                                                89, 0xFE, 0xFF]))
        elif which == "flags":
            buf[at + 4:at + 8] = draw(st.sampled_from([bytes(4), b"\x01\x00\x00\x00", b"\xff" * 4]))
        elif which == "keys":
            struct.pack_into("<H", buf, at + 2, draw(st.sampled_from([0, 1, 2, 255, 256, U16, max(keys - 1, 0),
                                                                       min(keys + 1, U16)])))
        else:
            other = draw(st.sampled_from(offsets))
            pointer = draw(st.sampled_from([
                0, 4, 7, 8, end_records - 1, end_records, other, other + 1, other + 4, other + 12, other + 16,
                other + 24, len(buf) - 1, len(buf), len(buf) + 1, 0x80000000, U32 - 15, U32,
            ]))
            struct.pack_into("<I", buf, at + size - 4, pointer % (U32 + 1))
    return bytes(buf)


@st.composite
def mutation(draw, data: bytes, game: str = "okami") -> bytes:
    kind = draw(st.sampled_from(["flip", "truncate", "extend", "field"]))
    if kind == "flip" and data:
        buf = bytearray(data)
        for _ in range(draw(st.integers(1, 4))):
            buf[draw(st.integers(0, len(buf) - 1))] ^= draw(st.integers(1, 255))
        return bytes(buf)
    if kind == "truncate":
        cut = draw(st.one_of(st.sampled_from(landmarks(data, game)) if len(data) >= 8 else st.nothing(),
                             st.integers(0, len(data))))
        return data[:cut]
    if kind == "extend":
        junk = draw(st.one_of(st.binary(min_size=1, max_size=64), st.just(TERMINATOR * 3),
                              st.just(GAMES[game].terminator * 2), st.just(bytes([0xFF]) * 40)))
        return data + junk
    return draw(field_extremes(data, game)) if len(data) >= 8 else data


@st.composite
def damaged_files(draw, game: str = "okami") -> bytes:
    motion = draw(godhand_motions() if game == "godhand" else motions())
    data = write_mot(motion, game=game)
    for _ in range(draw(st.integers(1, 4))):
        data = draw(mutation(data, game))
    return data


@st.composite
def godhand_motions(draw, families=None, min_curves: int = 0, max_curves: int = 6) -> Motion:
    """motions() as God Hand can hold them: flags on every record, at least one frame, and no
    unknown code that God Hand reads as a curve (48, 49)."""
    motion = draw(motions(families, min_curves, max_curves))
    kept = [c for c in motion.curves if c.family != "unknown" or family_of(c.code, "godhand") is None]
    for c in kept:
        c.flags = tuple(draw(st.lists(st.sampled_from([0, 1, 2, 255]), min_size=4, max_size=4)))
    return Motion(max(motion.frame_count, 1), motion.loop, kept)


@st.composite
def overlapping_files(draw):
    """A writer-made file in which record j's block is moved onto, or into the middle of, record i's block.

    Returns (data, i, j, how): ``how`` is "share" when j now has i's family,
    key count and offset exactly, "suffix" when j starts k whole keys into a
    full-precision block of i with the remaining keys, else "other".
    """
    motion = draw(motions(families=BLOCK_FAMILIES, min_curves=2))
    data = bytearray(write_mot(motion))
    i, j = draw(st.permutations(range(len(motion.curves))))[:2]
    at_i, keys_i, offset_i, fam_i = layout(data)[1][i]
    at_j = layout(data)[1][j][0]
    how = draw(st.sampled_from(["share", "suffix", "other"]))
    code_i = motion.curves[i].code
    if how == "suffix" and fam_i.name == "full" and keys_i > 1:
        k = draw(st.integers(1, keys_i - 1))
        data[at_j:at_j + 8] = struct.pack("<bBHI", motion.curves[j].bone, code_i, keys_i - k, offset_i + 16 * k)
        data += bytes(16 * (keys_i - k))  # room for the overlap, so the file is not refused for size
    elif how == "share":
        data[at_j:at_j + 8] = struct.pack("<bBHI", motion.curves[j].bone, code_i, keys_i, offset_i)
    else:
        how = "other"
        code = draw(st.sampled_from([code_i, motion.curves[j].code, 16, 50, 80]))
        keys = draw(st.sampled_from([keys_i, 1, max(keys_i - 1, 1), keys_i + 1]))
        delta = draw(st.integers(0, 40))
        data[at_j:at_j + 8] = struct.pack("<bBHI", motion.curves[j].bone, code, keys, offset_i + delta)
    return bytes(data), i, j, how


# --------------------------------------------------------------------------
# (a) random bytes


@FUZZ
@given(st.binary(max_size=512), st.booleans(), st.booleans())
def test_random_bytes(data, any_magic, strict):
    """Any bytes at all, in every reading mode."""
    check_outcome(data, any_magic=any_magic, strict=strict)


@FUZZ
@given(st.integers(0, U16), st.integers(0, 255), st.integers(0, 255), st.binary(max_size=512), st.booleans())
def test_random_bytes_behind_a_valid_header(frame_count, records, loop, body, strict):
    """An mtb3 header with any counts, then anything: records and blocks made of noise."""
    check_outcome(header(frame_count, records, loop) + body, strict=strict)


@st.composite
def random_records(draw) -> bytes:
    """A header and records of known families with offsets that land inside the file, then random block bytes."""
    n = draw(st.integers(0, 12))
    body = draw(st.binary(max_size=400))
    end_records = 8 + 8 * (n + 1)
    size = end_records + len(body)
    recs = b"".join(record(draw(st.integers(-128, 127)),
                           draw(st.sampled_from([0, 5, 16, 20, 24, 50, 54, 58, 80, 84, 88, 33])),
                           draw(st.integers(0, 40)), draw(st.integers(end_records, max(size - 1, end_records))))
                    for _ in range(n))
    return header(draw(st.integers(0, U16)), n + 1) + recs + TERMINATOR + body


@FUZZ
@given(random_records(), st.booleans())
def test_random_block_contents_behind_valid_records(data, strict):
    """Plausible records (known codes, offsets inside the file) over noise: reaches the block decoders."""
    check_outcome(data, strict=strict)


# --------------------------------------------------------------------------
# (b) writer-made files, damaged


@pytest.mark.slow
@FUZZ
@given(damaged_files(), st.booleans(), st.booleans())
def test_damaged_writer_files(data, any_magic, strict):
    """Writer-made files with one to four flips, cuts, junk tails or extreme fields, in any order."""
    check_outcome(data, any_magic=any_magic, strict=strict)


@FUZZ
@given(motions(), st.data())
def test_writer_files_cut_at_every_kind_of_place(motion, draw):
    """Cut inside the header, a record, a block header, a key, at the last byte; uncut still reads."""
    data = write_mot(motion)
    cut = draw.draw(st.sampled_from(landmarks(data)))
    outcome = check_outcome(data[:cut])
    if cut == len(data):
        assert isinstance(outcome, Motion)


@pytest.mark.slow
@FUZZ
@given(motions(), st.data())
def test_writer_files_with_one_extreme_field(motion, draw):
    """Counts set to 0, 1, 255 or 0xFFFF; offsets into the header, another block, the last byte, past the end."""
    check_outcome(draw.draw(field_extremes(write_mot(motion))), strict=draw.draw(st.booleans()))


# --------------------------------------------------------------------------
# (c) overlapping data blocks


@pytest.mark.slow
@FUZZ
@given(overlapping_files())
def test_overlapping_blocks(case):
    """Two records on one block, or one inside the other's: read consistently or refused, never a crash."""
    data, i, j, how = case
    outcome = check_outcome(data)
    if how == "other":
        return
    # Sharing a whole block and pointing at whole keys of a full-precision
    # block are both well-formed: they must read, and j must see i's keys.
    assert isinstance(outcome, Motion), outcome
    a, b = outcome.curves[i], outcome.curves[j]
    k = len(a.frames) - len(b.frames)
    for x, y in [(a.frames, b.frames), (a.values, b.values), (a.tangent_in, b.tangent_in),
                 (a.tangent_out, b.tangent_out)]:
        assert np.array_equal(x[k:], y)


# --------------------------------------------------------------------------
# Round trip of generated motions


@pytest.mark.slow
@pytest.mark.parametrize("family", FAMILY_NAMES + ("unknown",))
@FUZZ
@given(data=st.data())
def test_round_trip_keeps_bones_codes_frames_and_values_within_the_quantum(family, data):
    """read_mot(write_mot(m)) keeps bones, codes and frames exactly, values within quantum(curve)."""
    motion = data.draw(motions(families=[family], min_curves=1))
    encoded = write_mot(motion)
    back = check_outcome(encoded)
    assert isinstance(back, Motion), back
    assert (back.frame_count, back.loop, len(back.curves)) == (motion.frame_count, motion.loop,
                                                                len(motion.curves))
    for original, decoded in zip(motion.curves, back.curves):
        assert (decoded.bone, decoded.code) == (original.bone, original.code)
        assert np.array_equal(decoded.frames, original.frames)
        if family == "unknown":
            assert (decoded.keys, decoded.data) == (original.keys, original.data)
            continue
        pairs = zip((original.values, original.tangent_in, original.tangent_out),
                    (decoded.values, decoded.tangent_in, decoded.tangent_out), quantum(original))
        for j, (a, b, q) in enumerate(pairs):
            if family in ("single", "full"):  # stored as float32; single pose has no tangents
                expected = a.astype(np.float32).astype(np.float64) if j == 0 or family == "full" else 0 * a
                assert np.array_equal(b, expected), (j, a, b)
            else:
                assert np.all(np.abs(a - b) <= q * (1 + 1e-9) + 1e-300), (j, a, b, q)


# --------------------------------------------------------------------------
# (d) God Hand's layout: the same properties with 12-byte records, read as God Hand
# and told apart from the bytes.


@FUZZ
@given(st.integers(0, U16), st.integers(0, 255), st.integers(0, 255), st.binary(max_size=512),
       st.sampled_from([None, "okami", "godhand"]), st.booleans())
def test_random_bytes_behind_a_valid_header_in_every_game(frame_count, records, loop, body, game, strict):
    """Noise after a header, read as either game or told from the bytes (an ambiguous file is an error)."""
    check_outcome(header(frame_count, records, loop) + body, strict=strict, game=game)


@st.composite
def godhand_random_records(draw) -> bytes:
    """God Hand records of known codes (and 64) with offsets inside the file, then random block bytes."""
    n = draw(st.integers(0, 12))
    body = draw(st.binary(max_size=400))
    end_records = 8 + 12 * (n + 1)
    size = end_records + len(body)
    recs = b"".join(gh_record(draw(st.integers(-128, 127)),
                              draw(st.sampled_from([0, 5, 16, 20, 24, 48, 52, 56, 64, 80, 84, 88, 33])),
                              draw(st.integers(0, 40)), draw(st.integers(end_records, max(size - 1, end_records))),
                              flags=draw(st.lists(st.integers(0, 255), min_size=4, max_size=4)))
                    for _ in range(n))
    return gh_header(draw(st.integers(0, U16)), n + 1) + recs + GH_TERMINATOR + body


@FUZZ
@given(godhand_random_records(), st.sampled_from([None, "godhand"]), st.booleans())
def test_random_block_contents_behind_valid_godhand_records(data, game, strict):
    """Plausible God Hand records over noise reach the block decoders, asked for or told from the bytes."""
    outcome = check_outcome(data, strict=strict, game=game)
    if isinstance(outcome, Motion):
        # Told from the bytes, a file whose blocks run past its end fits neither layout; the reader then
        # says so and falls back (a case hypothesis found: a block offset at the very end of the file).
        assert outcome.game == "godhand" or (
            game is None and any("neither record layout fits" in w for w in outcome.warnings))


@pytest.mark.slow
@FUZZ
@given(damaged_files("godhand"), st.sampled_from([None, "okami", "godhand"]), st.booleans())
def test_damaged_godhand_writer_files(data, game, strict):
    """God Hand writer files with flips, cuts, junk tails or extreme fields (flags included)."""
    check_outcome(data, strict=strict, game=game)


@pytest.mark.slow
@FUZZ
@given(godhand_motions(), st.data())
def test_godhand_writer_files_cut_at_every_kind_of_place(motion, draw):
    data = write_mot(motion, game="godhand", align=draw.draw(st.sampled_from([4, 16])))
    cut = draw.draw(st.sampled_from(landmarks(data, "godhand")))
    outcome = check_outcome(data[:cut], game="godhand")
    if cut == len(data):
        assert isinstance(outcome, Motion)
        # Uncut, the bytes also tell their own game (a file without curves may fit both).
        assert isinstance(check_outcome(data), Motion) or not motion.curves


@pytest.mark.slow
@FUZZ
@given(godhand_motions(min_curves=1))
def test_godhand_round_trip_keeps_flags_codes_frames_and_values(motion):
    """read_mot(write_mot(m, game="godhand")) is God Hand, keeps flags, and decodes what the Okami
    round trip decodes (the blocks are the same; only records and codes differ)."""
    encoded = write_mot(motion, game="godhand")
    back = check_outcome(encoded, game="godhand")
    assert isinstance(back, Motion), back
    assert (back.game, back.frame_count, len(back.curves)) == ("godhand", motion.frame_count, len(motion.curves))
    okami = read_mot(write_mot(motion, game="okami"), game="okami")
    for original, decoded, twin in zip(motion.curves, back.curves, okami.curves):
        assert decoded.flags == original.flags
        assert (decoded.bone, decoded.family, decoded.channel) == (twin.bone, twin.family, twin.channel)
        assert np.array_equal(decoded.frames, twin.frames)
        for a, b in [(decoded.values, twin.values), (decoded.tangent_in, twin.tangent_in),
                     (decoded.tangent_out, twin.tangent_out)]:
            assert np.array_equal(a, b)
        if original.family == "unknown":
            assert (decoded.code, decoded.keys, decoded.data) == (original.code, original.keys, original.data)


# --------------------------------------------------------------------------
# Limits: what a file claims never decides what the reader allocates.


def peak_while_reading(data: bytes):
    """(outcome, tracemalloc peak in bytes) of one read.

    Memory, not time, is what the limit tests assert: a reader that looped
    over claimed keys would also allocate for them. The times are in
    bench/hostile.py.
    """
    tracemalloc.start()
    try:
        outcome = read_mot(data)
    except MotFormatError as err:
        outcome = err
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return outcome, peak


def allowance(data: bytes) -> int:
    """What reading ``data`` may allocate: a decoded key is 32 bytes (int64 frame, 3 float64) per
    at least 4 bytes of file, so 8× the file, twice over for decoding temporaries, plus fixed
    overhead for Python objects."""
    return 16 * len(data) + 256 * 1024


@pytest.mark.parametrize("family", BLOCK_FAMILIES)
def test_a_2kb_file_claiming_254_curves_of_65535_keys_fails_fast_without_allocating_them(family):
    """The claim is checked against the file before anything is decoded."""
    data = claim_everything(family)
    assert len(data) < 2100
    err, peak = peak_while_reading(data)
    assert isinstance(err, MotFormatError) and "truncated" in err.message
    assert err.offset == 8 + 8 * 255  # the first block: nothing is decoded before the claim is checked
    assert peak < allowance(data), peak


def test_records_sharing_one_large_block_decode_it_once():
    """254 records on one 65535-key block: one decode (it was 254, 509 MiB for a 1 MB file), all curves equal."""
    data = shared_block_file()
    motion, peak = peak_while_reading(data)
    assert isinstance(motion, Motion) and len(motion.curves) == 254
    assert peak < allowance(data), f"{peak / 2**20:.0f} MiB for a {len(data) / 2**20:.1f} MiB file"
    first = motion.curves[0]
    assert all(np.array_equal(c.values, first.values) for c in motion.curves)
    assert first.values[100] == pytest.approx(np.sin(1.0), abs=1e-7)
    check_outcome(data)


def test_records_sharing_a_block_cannot_be_changed_through_each_other():
    """The shared arrays are read-only, so writing through one curve cannot change another."""
    motion = read_mot(shared_block_file(n=3, keys=10))
    with pytest.raises(ValueError):
        motion.curves[0].values[0] = 5.0
    assert motion.curves[1].values[0] == 0.0


@pytest.mark.parametrize("family", BLOCK_FAMILIES)
def test_overlapping_blocks_cannot_decode_more_than_the_file_holds(family):
    """Records stepping one key at a time through one block are refused once past the file size (OVERLAP_LIMIT)."""
    data = staircase_file(family)
    err, peak = peak_while_reading(data)
    assert isinstance(err, MotFormatError), err
    assert "overlap" in err.message and 0 <= err.offset <= len(data)
    assert peak < allowance(data), f"{peak / 2**20:.0f} MiB for a {len(data) / 2**10:.0f} KiB file"


def test_a_little_overlap_within_the_file_size_is_read():
    """A record pointing into the middle of another's block reads that block's later keys."""
    # Two full-precision records, the second starting one key into the first's
    # 3-key block; 32 spare bytes keep the decoded total within the file.
    keys = b"".join(struct.pack("<HHfff", f, U16, v, 0, 0) for f, v in [(0, 1.0), (4, 2.0), (9, 3.0)])
    data = header(10, 3) + record(0, 80, 3, 32) + record(1, 81, 2, 48) + TERMINATOR + keys + bytes(32)
    a, b = read_mot(data).curves
    assert a.frames.tolist() == [0, 4, 9] and b.frames.tolist() == [4, 9] and b.values.tolist() == [2.0, 3.0]
    err = pytest.raises(MotFormatError, read_mot, data[:-32]).value
    assert err.offset == 8 + 8 + 4 and "overlap" in err.message


# --------------------------------------------------------------------------
# Regressions, built by hand: numpy warnings on hostile values.


def test_the_largest_pghalf_step_is_finite_and_silent():
    """pghalf 0x7E00 was once read as +inf, and level 0 times inf made numpy warn. Exponent 63 is
    finite now (65 536 …): the largest base plus the largest step times level 255 stays finite,
    with no warning from the reader or from numpy."""
    pg = struct.pack("<6H", 0x7FFF, 0x7FFF, 0, 0, 0, 0)
    data = header(10, 2) + record(0, 16, 2, 24) + TERMINATOR + pg + bytes([0, 0, 0, 0, 1, 255, 0, 0])
    motion = check_outcome(data, strict=True)
    assert isinstance(motion, Motion) and motion.warnings == []
    assert motion.curves[0].values.tolist() == [130944.0, 130944.0 * 256]


@pytest.mark.parametrize("family", ["semi", "full"])
def test_a_signalling_nan_is_reported_not_a_numpy_warning(family):
    """f32 0x7F800001 is a signalling NaN; widening it to float64 made numpy warn "invalid value
    encountered in cast". test_overlapping_blocks found it in key bytes read as a semi-precision
    header and as full-precision keys; here it is alone in one key or one header."""
    snan = struct.pack("<I", 0x7F800001)
    if family == "full":
        block, code = struct.pack("<HH", 0, U16) + snan + bytes(8), 80
    else:
        block, code = snan + bytes(20) + struct.pack("<4H", 0, 0, 0, 0), 50
    data = header(1, 2) + record(0, code, 1, 24) + TERMINATOR + block
    motion = check_outcome(data)
    assert isinstance(motion, Motion) and np.isnan(motion.curves[0].values[0])
    assert motion.warnings and all("byte 24: non-finite" in w for w in motion.warnings)


# --------------------------------------------------------------------------
# The long campaign (pytest -m fuzz).


@pytest.mark.fuzz
def test_long_campaign():
    """Coverage-guided: at least 100 000 inputs through bench/fuzz.py, every one a Motion or a MotFormatError."""
    try:
        import atheris  # noqa: F401
    except ImportError:
        pytest.fail("the campaign needs atheris: pip install -e '.[fuzz]' (./tasks fuzz does)")
    runs = int(os.environ.get("MOT_FUZZ_RUNS", "100000"))
    proc = subprocess.run(["nice", "-n", "10", sys.executable, str(ROOT / "bench" / "fuzz.py"), f"--runs={runs}"],
                          cwd=ROOT, capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-4000:]
    assert f"inputs: {runs}" in proc.stdout and "other exceptions: 0" in proc.stdout, proc.stdout
