"""The contract every output kind keeps, and the checks they share.

    frames (H, W, 3) uint8, in order ──Writer.add … commit() or abort()──▶ one output

:class:`Writer` is the base class of every kind in :data:`preview.output.registry.WRITERS`
(GIF, PNG frames, MP4, WebP, APNG, a contact sheet): frames of another size,
more frames than a kind holds and an output without frames are refused here,
the same way for all, and each kind says in class attributes what the command
line needs to know and what it holds in memory.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from preview.errors import OutputError

#: Most bytes an output may keep in memory until it is written (APNG frames, a contact sheet).
MAX_BUFFERED_BYTES = 2 * 1024**3


class Writer:
    """What every output kind does, and what :func:`write_frames` (or a ``with`` block) relies on.

    ``add(frame)`` takes the frames in order, each (H, W, 3) uint8, all of the
    first one's size; ``commit()`` finishes the output and puts it in place;
    ``abort()`` drops it, leaving the target as it was (it never raises).
    ``with writer:`` commits on leaving normally and aborts on any exception.
    ``target`` is the output's path, ``count`` the frames taken, ``size`` the
    first frame's (width, height) in pixels.

    The checks every kind shares live here, so they read the same everywhere:
    a frame of another size, more frames than the kind holds
    (:attr:`max_frames`) and an output without frames ("no frames to write")
    are :class:`~preview.errors.OutputError` naming the target. A subclass
    writes ``_add``, ``_commit`` and ``_abort``, and says in class attributes
    what the command line needs to know (see :data:`WRITERS`).
    """

    #: The ``--format`` name (:data:`WRITERS` key); ``""`` for one that is not a ``--format`` choice.
    kind: ClassVar[str] = ""
    #: What a batch adds to a motion's stem (``out/<stem><extension>``; "" a directory).
    extension: ClassVar[str] = ""
    #: Whether ``--loop`` / ``--no-loop`` and the motion's loop flag apply.
    loops: ClassVar[bool] = False
    #: How many frames (spread over the motion) the writer wants before the first ``add``, to
    #: choose a palette from (``palette_frames``); 0: none.
    palette_samples: ClassVar[int] = 0
    #: Bytes a pixel of every frame taken stays in memory until ``commit`` (0: streamed, the
    #: writer holds frame-sized buffers only), and bytes a pixel of one frame the final encoding
    #: needs on top (measured: ``bench/frame_memory.py``); see :meth:`held_bytes`.
    held_bytes_per_pixel: ClassVar[int] = 0
    encoder_bytes_per_pixel: ClassVar[int] = 0
    #: Most frames the output holds (None: any number).
    max_frames: ClassVar[int | None] = None

    target: str
    count: int = 0
    size: tuple[int, int] | None = None

    def add(self, frame: np.ndarray) -> None:
        """Write (or keep) the next frame, (H, W, 3) uint8."""
        frame = np.ascontiguousarray(frame, np.uint8)
        height, width = frame.shape[:2]
        if self.max_frames is not None and self.count >= self.max_frames:
            raise OutputError(self._too_many(), file=self.target)
        if self.size is None:
            self.size = (width, height)
        elif (width, height) != self.size:
            raise OutputError(f"frame {self.count} is {width}×{height}, the first was "
                              f"{self.size[0]}×{self.size[1]}", file=self.target)
        self._add(frame)
        self.count += 1

    def commit(self) -> None:
        """Finish the output and put it in place; on any failure, :meth:`abort` and re-raise."""
        from preview import interrupt

        if self.count == 0:
            self.abort()
            raise OutputError("no frames to write", file=self.target)
        with interrupt.committing(self.target):     # a signal now waits until the output is whole
            try:
                self._commit()
            except BaseException:
                self.abort()
                raise

    def abort(self) -> None:
        """Drop the output: temporary files go, the target stays as it was. Never raises."""
        self._abort()

    def summary(self, fps: float, loop: bool) -> str:
        """What was written, for the command's last line: ``25 frames, 480×480, 0.83 s, loops``
        (``fps``: the output's frames per second; ``loop``: whether it was asked to loop)."""
        return self.summary_of(self.count, self.size, fps, loop)

    @classmethod
    def summary_of(cls, count: int, size: tuple[int, int] | None, fps: float, loop: bool) -> str:
        """:meth:`summary` of ``count`` frames of ``size`` written by a writer of this class."""
        width, height = size or (0, 0)
        return f"{count} frames, {width}×{height}, {count / fps:.2f} s" + (", loops" if loop and cls.loops else "")

    @classmethod
    def open(cls, target: str, kind: str, *, fps: float, loop: bool, palette_frames=None, first_number: int = 0,
             labels: list[str] | None = None) -> Writer:
        """A writer of this class from :func:`open_writer`'s arguments (each takes those it needs)."""
        raise NotImplementedError

    @classmethod
    def note(cls, width: int, height: int) -> str | None:
        """A warning the command prints before rendering a picture of this size, or None."""
        return None

    @classmethod
    def held_bytes(cls, width: int, height: int, frames: int) -> int:
        """Bytes this kind keeps in memory until it is written, beyond frame-sized buffers, for
        ``frames`` frames of width × height pixels (0 for a streamed kind)."""
        if not cls.held_bytes_per_pixel:
            return 0
        return width * height * (frames * cls.held_bytes_per_pixel + cls.encoder_bytes_per_pixel)

    @classmethod
    def check_fits(cls, width: int, height: int, frames: int, target: str) -> None:
        """Raise OutputError (naming ``target``) when this kind cannot take ``frames`` frames of
        width × height: more than :attr:`max_frames`, or more than :data:`MAX_BUFFERED_BYTES` held."""
        if cls.max_frames is not None and frames > cls.max_frames:
            raise OutputError(cls._too_many(), file=target)
        held = cls.held_bytes(width, height, frames)
        if held > MAX_BUFFERED_BYTES:
            raise OutputError(cls._refusal(frames, width, height, held), file=target)

    @classmethod
    def _refusal(cls, frames: int, width: int, height: int, held: int) -> str:
        return (f"{frames} frames of {width}×{height} would hold {held / 2**30:.1f} GiB until Pillow encodes the "
                f"animated {cls.kind.upper()} in one go (at most {MAX_BUFFERED_BYTES // 2**30} GiB); use .mp4 "
                "or .gif, fewer frames or a smaller --size")

    @classmethod
    def _too_many(cls) -> str:
        return f"holds at most {cls.max_frames} frames"

    def _add(self, frame: np.ndarray) -> None:
        raise NotImplementedError

    def _commit(self) -> None:
        raise NotImplementedError

    def _abort(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if kind is None:
            self.commit()
        else:
            self.abort()
