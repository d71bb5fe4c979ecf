"""The tables of ``docs/model-format.md`` as numpy dtypes, the strip flags and scales, and what differs
between the MD and SCR containers: shared by the reader (:mod:`.read`) and the writer (:mod:`.write`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

MDB_MAGIC = b"mdb\0"
CONTAINER_MAGIC = b"scr\0"

# --------------------------------------------------------------------------
# The tables of docs/model-format.md, little-endian throughout.

MDB_HEADER = np.dtype([("magic", "S4"), ("bones", "<u4"), ("bone_count", "<u2"), ("mesh_count", "<u2"),
                       ("unknown", "<u4", (5,))])                      # 32 bytes; mesh offsets follow
MESH_OFFSET = np.dtype("<u4")                                          # from the MDB's start
BONE = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("parent", "<i4")])  # offset from the parent
MESH_HEADER = np.dtype([("vertices", "<u4"), ("normals", "<u4"), ("uvs", "<u4"), ("colors", "<u4"),
                        ("weights", "<u4"), ("vertex_count", "<u2"), ("texture", "<u2"),
                        ("unknown", "<u4", (2,))])                     # offsets from the header, 0 = absent
MD_VERTEX = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("flag", "<u4")])
SCR_VERTEX = np.dtype([("x", "<i2"), ("y", "<i2"), ("z", "<i2"), ("flag", "<u2")])  # positions × 1/100
COLOR = np.dtype([("rgba", "u1", (4,))])                               # 128 = full intensity
UV = np.dtype([("u", "<i2"), ("v", "<i2")])                            # × 1/4096, image top-left origin
NORMAL = np.dtype([("xyz", "i1", (3,)), ("pad", "u1")])                # MD only: (b + 128) / 127.5 − 1
WEIGHT = np.dtype([("pad", "u1"), ("bones", "u1", (3,)), ("weights", "u1", (3,)), ("end", "u1")])
CONTAINER_HEADER = np.dtype([("magic", "S4"), ("version", "<u4"), ("entry_count", "<u4"), ("unknown", "<u4")])
ENTRY_OFFSET = np.dtype("<u4")                                         # from the file's start
MD_ENTRY = np.dtype([("mdb", "<i4"), ("unknown0", "<u4"), ("scale", "<f4", (3,)), ("rotation", "<f4", (3,)),
                     ("location", "<f4", (3,)), ("unknown1", "V20")])  # mdb: from the entry's start
SCR_ENTRY = np.dtype([("mdb", "<i4"), ("unknown0", "V18"), ("location", "<i2", (3,)), ("rotation", "<i2", (3,)),
                      ("scale", "<i2", (3,)), ("unknown1", "V12")])     # placement × 1/4096


@functools.cache
def known_part(dtype: np.dtype) -> np.dtype:
    """A record without its trailing ``unknown`` fields: what the reader reads of it.

    The tables give a record's full size (the writer writes it, so the
    layout is the exporter's), but nothing depends on the trailing unknown
    bytes, so a file that ends right after a record's last known field
    still reads.
    """
    names = list(dtype.names)
    while names[-1].startswith("unknown"):
        names.pop()
    fields = [dtype.fields[n] for n in names]
    return np.dtype({"names": names, "formats": [f[0] for f in fields], "offsets": [f[1] for f in fields],
                     "itemsize": max(f[1] + f[0].itemsize for f in fields)})


# Strip flags, one per vertex [tool]: a restart makes no triangle; FRONT makes
# (k−2, k−1, k) from vertex k, BACK (k−1, k−2, k). A writer alternates them
# along a strip, so every triangle comes out with the same facing.
STRIP_RESTART, STRIP_FRONT, STRIP_BACK = 0x8000, 0, 1

COLOR_SCALE = 128.0          # [tool] u8 / 128, so 0x80 is 1.0 and the top half is over-bright
UV_SCALE = 4096.0            # [tool] i16 / 4096
WEIGHT_SCALE = 255.0         # [tool] u8 / 255; the writer makes the three sum to 255
PS2_INDEX_SCALE = 4          # [tool] the PS2 release stores bone index × 4 …
PS2_WEIGHT_SCALE = 100.0     # … and weights in hundredths


@dataclass(frozen=True)
class Variant:
    """What differs between MD and SCR containers (an MDB alone reads as MD)."""

    name: str
    vertex: np.dtype
    position_scale: float
    entry: np.dtype
    placement_scale: float


VARIANTS = {
    0: Variant("MD", MD_VERTEX, 1.0, MD_ENTRY, 1.0),
    1: Variant("SCR", SCR_VERTEX, 1 / 100, SCR_ENTRY, 1 / 4096),
}
MDB_VARIANT = VARIANTS[0]
