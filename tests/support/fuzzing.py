"""What every input to the ``.mot`` reader must lead to, shared by the property tests and ``bench/fuzz.py``.

    bytes ──check_outcome──▶ Motion that samples cleanly | MotFormatError that points into the file

Anything else (another exception, a Python warning such as numpy's
RuntimeWarning, a Motion whose arrays break their documented shapes, an error
whose offset lies outside the file) is a bug and surfaces as that exception or
as an AssertionError naming the broken promise.
"""

from __future__ import annotations

import re
import warnings

import numpy as np

from conftest import TERMINATOR, header, record
from preview.errors import MotFormatError
from preview.mot.layout import FAMILY_BY_NAME, GAMES, MAGIC, family_of, fitting_games
from preview.mot.motion import Curve, Motion
from preview.posing.sample import sample_channels

# Sampling every frame of a 65535-frame motion would make one input cost
# seconds; the promise under test does not depend on how many frames.
FRAME_CAP = 64

_WARNING = re.compile(r"byte (\d+): ")


def one_line(text: str) -> bool:
    return bool(text) and "\n" not in text and "\r" not in text


def check_error(err: MotFormatError, data: bytes) -> None:
    """The error names a place inside the file (``0 … len(data)``) and fits on one line."""
    assert isinstance(err.offset, int), f"error without a byte offset: {err!r}"
    assert 0 <= err.offset <= len(data), f"offset {err.offset} outside a {len(data)}-byte file: {err}"
    assert one_line(err.message), f"message is not one line: {err.message!r}"
    assert one_line(str(err)), f"error text is not one line: {str(err)!r}"


def check_motion(motion: Motion, data: bytes, *, strict: bool = False, frame_cap: int = FRAME_CAP,
                 game: str | None = None) -> None:
    """A returned Motion keeps the shapes ``Curve`` documents and samples to (F, C) without raising.

    Its game is the one asked for, or else the one layout the bytes fit whole; when they fit
    neither, the reader's guess comes with a warning.
    """
    assert isinstance(motion, Motion)
    fits = fitting_games(data)
    assert game is not None or len(fits) < 2, f"read a file that fits {fits} without asking for the game"
    if game is not None or fits:
        assert motion.game == (game or fits[0]), (motion.game, game, fits)
    else:
        assert motion.game in GAMES and any("pass --game" in w for w in motion.warnings), motion.warnings
    assert all(c.game == motion.game for c in motion.curves)
    stored = -GAMES[motion.game].stored_frames  # God Hand's header holds frame_count − 1
    assert stored <= motion.frame_count <= 0xFFFF + stored and isinstance(motion.loop, bool)
    assert len(motion.curves) <= 254
    assert not (strict and motion.warnings), f"strict read returned warnings: {motion.warnings}"
    for text in motion.warnings:
        found = _WARNING.match(text)
        assert found and int(found[1]) <= len(data), f"warning without an in-file offset: {text!r}"
        assert one_line(text), f"warning is not one line: {text!r}"
    for curve in motion.curves:
        check_curve(curve)

    last = max(min(motion.frame_count, frame_cap), 1)
    frames = np.concatenate([np.arange(last, dtype=np.float64), [-3.5, 0.25, last - 0.5, 1e6]])
    channels = sample_channels(motion, frames)
    known = motion.known
    assert channels.values.shape == (len(frames), len(known)), channels.values.shape
    assert channels.values.dtype == np.float64
    assert channels.keys == [(c.bone, c.channel) for c in known]
    for column, curve in zip(channels.values.T, known):
        if all(np.all(np.isfinite(a)) for a in (curve.values, curve.tangent_in, curve.tangent_out)):
            assert np.all(np.isfinite(column)), f"finite keys sampled to non-finite values: {curve}"


def check_curve(curve: Curve) -> None:
    """One curve: int64 increasing frames and float64 columns of one length; none for unknown codes."""
    arrays = (curve.frames, curve.values, curve.tangent_in, curve.tangent_out)
    assert all(a.ndim == 1 and len(a) == len(curve.frames) for a in arrays)
    assert curve.frames.dtype == np.int64
    assert all(a.dtype == np.float64 for a in arrays[1:])
    fam = family_of(curve.code, curve.game)
    if fam is None:
        assert len(curve.frames) == 0
        return
    assert len(curve.frames) >= 1
    if fam.name == "single":
        assert len(curve.frames) == 1
    assert np.all(np.diff(curve.frames) > 0) and curve.frames[0] >= 0


def check_outcome(data: bytes, *, any_magic: bool = False, strict: bool = False,
                  frame_cap: int = FRAME_CAP, game: str | None = None) -> Motion | MotFormatError:
    """Read ``data``; return the Motion or the MotFormatError after checking its promises.

    Warnings are errors here: the reader reports what it tolerates in
    ``Motion.warnings``, so a numpy RuntimeWarning on the way is noise on
    the user's terminal, not a report.
    """
    from preview.mot.read import read_mot

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            motion = read_mot(data, any_magic=any_magic, strict=strict, game=game)
        except MotFormatError as err:
            check_error(err, data)
            return err
        check_motion(motion, data, strict=strict, frame_cap=frame_cap, game=game)
    return motion


def check_all_modes(data: bytes) -> Motion | MotFormatError:
    """:func:`check_outcome` in every reading mode that can differ, for the price of one read mostly.

    Reads with ``any_magic=True``; when the magic is not ``mtb3`` the default
    read must refuse it, and when the Motion carries warnings a strict read
    must refuse it too, each with an error that passes :func:`check_error`.
    Returns the ``any_magic=True`` outcome.
    """
    outcome = check_outcome(data, any_magic=True)
    if data[:4] != MAGIC:
        assert isinstance(check_outcome(data), MotFormatError), "a wrong magic was read without any_magic"
    if isinstance(outcome, Motion) and outcome.warnings:
        strict = check_outcome(data, any_magic=True, strict=True)
        assert isinstance(strict, MotFormatError), f"strict read ignored {outcome.warnings}"
    return outcome


# --------------------------------------------------------------------------
# Writer-made motions without hypothesis, as seeds for the campaign.

BLOCK_FAMILIES = ("quantized", "semi", "full")
FAMILY_NAMES = ("single",) + BLOCK_FAMILIES


def random_motion(rng: np.random.Generator, families=FAMILY_NAMES + ("unknown",), max_curves: int = 6,
                  max_keys: int = 12) -> Motion:
    """A Motion the writer can encode: random bones, channels, key counts, frames and values."""
    curves = [random_curve(rng, str(rng.choice(families)), max_keys)
              for _ in range(int(rng.integers(1, max_curves + 1)))]
    last = max((int(c.frames[-1]) for c in curves if len(c.frames)), default=0)
    return Motion(frame_count=min(last + int(rng.integers(1, 30)), 0xFFFF), loop=bool(rng.integers(2)),
                  curves=curves)


def random_curve(rng: np.random.Generator, family: str, max_keys: int = 12) -> Curve:
    bone = int(rng.integers(-1, 40))
    if family == "unknown":
        code = int(rng.choice([c for c in range(255) if family_of(c) is None]))
        empty = np.zeros(0)
        return Curve(bone, code, empty.astype(np.int64), empty, empty, empty,
                     keys=int(rng.integers(0, 0x10000)), data=int(rng.integers(0, 2**32)))
    channel = int(rng.integers(0, 9))
    if family == "single":
        return Curve.make(bone, "single", channel, [0], [float(rng.normal(scale=3.0))])
    n = int(rng.integers(1, max_keys + 1))
    if family == "quantized":
        frames = np.cumsum(rng.integers(1, 256, size=n)) - 1
    else:
        frames = np.sort(rng.choice(0x10000, size=n, replace=False))
    values, t_in, t_out = (rng.normal(scale=s, size=n) for s in (2.0, 0.5, 0.5))
    return Curve.make(bone, family, channel, frames, values, t_in, t_out)


# --------------------------------------------------------------------------
# Hostile files, built by hand: claims far beyond the file, and shared or
# overlapping data blocks.


def claim_everything(family: str) -> bytes:
    """254 records, each claiming 65535 keys of ``family`` in one 16-byte block: a 2 kB file."""
    n = 254
    end_records = 8 + 8 * (n + 1)
    code = FAMILY_BY_NAME[family].base
    return header(100, n + 1) + b"".join(record(0, code, 0xFFFF, end_records) for _ in range(n)) + TERMINATOR \
        + bytes(16)


def shared_block_file(n: int = 254, keys: int = 0xFFFF) -> bytes:
    """``n`` full-precision records sharing one block of ``keys`` keys: 16 bytes a key, ~1 MB."""
    end_records = 8 + 8 * (n + 1)
    block = np.zeros(keys, FAMILY_BY_NAME["full"].key)
    block["frame"] = np.arange(keys)
    block["pad"] = 0xFFFF
    block["p"] = np.sin(np.arange(keys) / 100)
    return header(0xFFFF, n + 1) + b"".join(record(i % 100, 80 + i % 9, keys, end_records) for i in range(n)) \
        + TERMINATOR + block.tobytes()


def staircase_file(family: str = "quantized", n: int = 254, keys: int = 0xFFFF) -> bytes:
    """``n`` records, record i starting i keys into one block and claiming the keys left after it.

    Every record is well-formed on its own; together they would decode n×keys
    keys out of a block of ``keys``.
    """
    fam = FAMILY_BY_NAME[family]
    end_records = 8 + 8 * (n + 1)
    head = fam.header.itemsize if fam.header is not None else 0
    block = np.zeros(keys, fam.key)
    block["frame"] = 1 if fam.deltas else np.arange(keys)
    recs = b"".join(record(0, fam.base, keys - i, end_records + i * fam.key.itemsize) for i in range(n))
    return header(0xFFFF, n + 1) + recs + TERMINATOR + bytes(head) + block.tobytes()
