"""A chain skeleton file for tests and benchmarks: the simplest rig of any length.

    n ──chain──▶ skeleton file dict: a root (.mot index −1) and n − 1 bones, each 0.1 units above the last
"""

from __future__ import annotations

#: .mot indices run to 127: bones past the 128th get none (and a warning when loaded).
LAST_INDEX = 127


def chain(n: int, **first) -> dict:
    """A skeleton file: a root and n − 1 bones in a chain 0.1 units apart along +Y, bone i with
    .mot index i − 1 up to :data:`LAST_INDEX`; ``first`` sets fields of bone 1."""
    bones = [{"name": "root", "index": -1, "parent": None, "translation": [0, 0, 0]}]
    for i in range(1, n):
        bone = {"name": f"b{i}", "parent": bones[-1]["name"], "translation": [0, 0.1, 0]}
        if i - 1 <= LAST_INDEX:
            bone["index"] = i - 1
        bones.append(bone)
    if n > 1:
        bones[1].update(first)
    return {"name": "chain", "bones": bones}
