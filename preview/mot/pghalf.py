"""pghalf, the 16-bit float of the quantized family: bit patterns ──pghalf_to_float / float_to_pghalf──▶ float64.
"""

from __future__ import annotations

import functools

import numpy as np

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


@functools.cache
def _pghalf_table() -> np.ndarray:
    """The values of every positive pghalf code, 0 … :data:`_PGHALF_MAX_CODE` (made once, read only)."""
    table = pghalf_to_float(np.arange(_PGHALF_MAX_CODE + 1, dtype=np.uint16))
    table.flags.writeable = False
    return table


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
