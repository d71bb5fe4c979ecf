"""Encode a ``.mot``: Motion ──write_mot──▶ bytes, in either game's layout, quantizing as the family asks.
"""

from __future__ import annotations

import numpy as np

from preview.mot.layout import _PARAMS, DEFAULT_GAME, GAMES, HEADER, MAGIC, Family, _game, family_of
from preview.mot.motion import Curve, Motion
from preview.mot.pghalf import _pghalf_round, pghalf_to_float

# The writer starts every data block at a multiple of this by default [guess:
# the game's own files have not been seen; 16 is what the PlatinumGames kin
# use]. ``write_mot(..., align=4)`` writes the public add-on's layout instead:
# blocks packed right after the terminator, in record order, which every
# block size (a multiple of 4) keeps 4-byte aligned. Readers take any offset.
DATA_ALIGN = 16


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
