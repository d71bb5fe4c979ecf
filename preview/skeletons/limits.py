"""The limits and orderings every skeleton reader shares; imports nothing of the readers.

    file ──read_limited──▶ bytes ──(a reader)──▶ bone table ──parents_first──▶ order

Each format module (:mod:`.schema`, :mod:`.bvh`, :mod:`.gltf`, the game model's
:mod:`preview.model`) reads through :func:`read_limited` and checks its bone
count against :data:`MAX_BONES`, so a hostile or runaway file is refused the
same way whatever its format.
"""

from __future__ import annotations

from heapq import heappop, heappush

import numpy as np

from preview.errors import SkeletonError

# Stored in `Skeleton.indices` for a bone no .mot curve addresses. The .mot
# field is a signed byte, so -128 fits next to real indices in an int8 column,
# and the schema only admits -1..127, so no skeleton bone can ever carry it.
NO_INDEX = -128

# Refused before anything is read: a skeleton of a few hundred bones is a few
# tens of kilobytes, so this only stops accidents (a .mot or a mesh passed by
# mistake, /dev/zero) from being read into memory whole.
MAX_SKELETON_BYTES = 64 * 1024 * 1024

# A .mot can address 129 bones (-1..127); models add unindexed tips. This
# limit is far above any real model and keeps a generated file from being
# posed into (frames x bones x 4 x 4) arrays of many gigabytes.
MAX_BONES = 65_536

# The largest magnitude a rest translation, rotation or scale, or a placement's entry, may have
# (model units, degrees): beyond it the rig cannot be drawn (the poser refuses joints past 1e12
# units) and forward kinematics' products overflow. Refused where the file says it, by JSON path
# or byte, rather than as a joint of the motion later.
MAX_REST = 1e9


def read_limited(name: str) -> bytes:
    """A file's bytes, refusing one larger than :data:`MAX_SKELETON_BYTES`; SkeletonError if unreadable."""
    from preview.files.bounded import read_bounded

    return read_bounded(name, MAX_SKELETON_BYTES, SkeletonError,
                        lambda: f"larger than {MAX_SKELETON_BYTES // 2**20} MiB; a skeleton file is a few "
                                "kilobytes, is this the right file?")


def parents_first(parent: np.ndarray, names: list[str], fail) -> list[int]:
    """File positions in parents-first order, ties broken by file position.

    Iterative (a heap of bones whose parent is placed), so a chain of any
    length is fine. Bones left over lie on or below a parent cycle.
    """
    children: list[list[int]] = [[] for _ in names]
    for i, p in enumerate(parent.tolist()):
        if p >= 0:
            children[p].append(i)
    ready = [int(i) for i in np.flatnonzero(parent < 0)]
    order: list[int] = []
    while ready:
        i = heappop(ready)
        order.append(i)
        for child in children[i]:
            heappush(ready, child)
    if len(order) < len(names):
        placed = np.zeros(len(names), dtype=bool)
        placed[order] = True
        # Walk up from the first unplaced bone until a bone repeats: that one
        # is on the cycle.
        seen: set[int] = set()
        i = int(np.flatnonzero(~placed)[0])
        while i not in seen:
            seen.add(i)
            i = int(parent[i])
        cycle = [i]
        while int(parent[cycle[-1]]) != i:
            cycle.append(int(parent[cycle[-1]]))
        start = cycle.index(min(cycle))
        cycle = cycle[start:] + cycle[:start]
        chain = " → ".join(repr(names[k]) for k in cycle + cycle[:1])
        fail(f"parent cycle: {chain} (each arrow points to the parent); none of these reaches the root",
             f"$.bones[{cycle[0]}].parent")
    return order
