"""What a ``.mot`` holds, decoded: a :class:`Motion` of :class:`Curve` s (keys, values and tangents per curve).

    read.read_mot ──▶ Motion (frame_count, loop, curves) ──▶ write.write_mot / sample.sample_channels
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from preview.mot.layout import CHANNEL_NAMES, DEFAULT_GAME, MAGIC, NO_FLAGS, _game, family_of


@dataclass(eq=False)
class Curve:
    """One animated property of one bone.

    ``frames``: (K,) int64 key frames, strictly increasing.
    ``values``, ``tangent_in`` (m0), ``tangent_out`` (m1): (K,) float64, in the
    channel's unit (position: model units; rotation: radians; scale: factor);
    tangents are per unit of the Hermite parameter t, not per frame.
    A single-pose curve has K = 1 and zero tangents. An unknown property code
    has K = 0 and keeps its raw record in ``keys``/``data``. Curves read from
    a data block hold read-only arrays, which records sharing that block share
    (see :data:`preview.mot.read.OVERLAP_LIMIT`). ``game`` names the code table ``code`` is
    read in (:data:`GAMES`); ``flags`` are God Hand's 4 record bytes, kept
    as read (zeros for Okami, whose records have none).
    """

    bone: int
    code: int
    frames: np.ndarray
    values: np.ndarray
    tangent_in: np.ndarray
    tangent_out: np.ndarray
    keys: int = 0  # the record's key count (meaningful for unknown codes)
    data: int = 0  # the record's raw data field (offset), for unknown codes
    offset: int | None = None  # byte offset of the data block, when read from a file
    flags: tuple[int, int, int, int] = NO_FLAGS  # God Hand's 4 flag bytes
    game: str = DEFAULT_GAME  # whose code table ``code`` belongs to

    @property
    def family(self) -> str:
        fam = family_of(self.code, self.game)
        return fam.name if fam else "unknown"

    @property
    def channel(self) -> int | None:
        """0–8 (position x/y/z, rotation x/y/z, scale x/y/z), None when unknown."""
        fam = family_of(self.code, self.game)
        return None if fam is None else self.code - fam.base

    @property
    def channel_name(self) -> str | None:
        ch = self.channel
        return None if ch is None else CHANNEL_NAMES[ch]

    @classmethod
    def make(cls, bone: int, family: str, channel: int | str, frames, values,
             tangent_in=None, tangent_out=None, *, game: str = DEFAULT_GAME, flags=NO_FLAGS) -> Curve:
        """Build a curve from plain lists. ``channel`` is 0–8 or a name like ``"rotation.y"``;
        ``game`` picks the code table (the family's code differs between games)."""
        if isinstance(channel, str):
            channel = CHANNEL_NAMES.index(channel)
        frames = np.atleast_1d(np.asarray(frames, dtype=np.int64))
        values = np.atleast_1d(np.asarray(values, dtype=np.float64))
        zeros = np.zeros_like(values)
        t_in = zeros if tangent_in is None else np.atleast_1d(np.asarray(tangent_in, dtype=np.float64))
        t_out = zeros if tangent_out is None else np.atleast_1d(np.asarray(tangent_out, dtype=np.float64))
        return cls(bone, _game(game).family_by_name[family].base + channel, frames, values, t_in, t_out,
                   keys=len(frames), flags=tuple(int(f) for f in flags), game=game)


@dataclass(eq=False)
class Motion:
    """A decoded ``.mot``: ``frame_count`` frames at :data:`FPS`, ``loop``, curves in file order.

    ``warnings``: things the reader tolerated (missing terminator, keys past the
    last frame, non-finite values), each naming its byte offset. ``game``: the
    layout the file was read with (a key of :data:`GAMES`).
    """

    frame_count: int
    loop: bool
    curves: list[Curve] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    magic: bytes = MAGIC
    game: str = DEFAULT_GAME

    @property
    def known(self) -> list[Curve]:
        return [c for c in self.curves if c.channel is not None]

    @property
    def unknown(self) -> list[Curve]:
        return [c for c in self.curves if c.channel is None]
