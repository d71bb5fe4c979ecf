"""Reading an input file whole, up to a limit: the one way every reader takes in its file.

    path ──read_bounded──▶ bytes (at most ``limit``)

A skeleton, a model and an archive each have a size past which the file is
surely not one (``/dev/zero``, a video passed by mistake); each reader names
its limit, its error type and the words for a file that is too big.
"""

from __future__ import annotations

import os
from collections.abc import Callable

from preview.errors import PreviewError


def read_bounded(name: str, limit: int, error: type[PreviewError], too_big: Callable[[], str]) -> bytes:
    """The bytes of file ``name``; ``error(too_big(), file=name)`` past ``limit`` bytes, ``error("cannot
    read: …")`` when it cannot be read. A regular file is refused by its size before anything is read; a
    pipe or device has no size, so one byte past the limit is read to notice it there too."""
    try:
        with open(name, "rb") as fh:
            if os.fstat(fh.fileno()).st_size > limit:
                raise error(too_big(), file=name)
            data = fh.read(limit + 1)
    except OSError as exc:
        raise error(f"cannot read: {exc.strerror or exc}", file=name) from None
    if len(data) > limit:
        raise error(too_big(), file=name)
    return data
