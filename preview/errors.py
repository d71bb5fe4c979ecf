"""Exceptions a user can act on.

Every error caused by input (a bad ``.mot``, a broken skeleton, an output path
that cannot be written) is a :class:`PreviewError`. It carries the file, the
place in it (``byte 24``, ``$.bones[3].parent``) and what was expected. The
CLI prints ``mot-preview: <file>: <place>: <message>`` and exits with status 2;
anything else escaping is a bug in this project.
"""

from __future__ import annotations


class PreviewError(Exception):
    """Base class of all input errors.

    ``file``: the path (or ``"<bytes>"``) the error is about, may be None.
    ``where``: a place inside it, e.g. ``"byte 24"`` or ``"$.bones[0].name"``.
    ``message``: what was found and what was expected.
    """

    def __init__(self, message: str, *, file: str | None = None, where: str | None = None):
        super().__init__(message)
        self.message = message
        self.file = file
        self.where = where

    def __str__(self) -> str:
        parts = [p for p in (self.file, self.where, self.message) if p]
        return ": ".join(parts)


class MotFormatError(PreviewError):
    """A ``.mot`` file is structurally broken. ``offset`` is the byte offset."""

    def __init__(self, message: str, *, offset: int | None = None, file: str | None = None):
        self.offset = offset
        super().__init__(message, file=file, where=None if offset is None else f"byte {offset}")


class SkeletonError(PreviewError):
    """A skeleton file is broken. ``path`` is the JSON path (``$.bones[2].parent``)."""

    def __init__(self, message: str, *, path: str | None = None, file: str | None = None):
        self.path = path
        super().__init__(message, file=file, where=path)


class OutputError(PreviewError):
    """An output cannot be written (missing directory, permission, would overwrite an input)."""


class UsageError(PreviewError):
    """Command-line options that do not make sense together or are out of range."""


class RenderError(PreviewError):
    """Rendering cannot start: no OSMesa/EGL library, an absurd picture size, a GL failure."""


class ModelFormatError(PreviewError):
    """A game model file (``.md``, ``.mdb``, ``.scr``) is structurally broken. ``offset`` is the byte offset."""

    def __init__(self, message: str, *, offset: int | None = None, file: str | None = None):
        self.offset = offset
        super().__init__(message, file=file, where=None if offset is None else f"byte {offset}")


class ArchiveError(PreviewError):
    """A ``.dat`` archive is broken, encrypted, or lacks the member asked for. ``offset``: byte offset."""

    def __init__(self, message: str, *, offset: int | None = None, file: str | None = None):
        self.offset = offset
        super().__init__(message, file=file, where=None if offset is None else f"byte {offset}")


class TextureError(PreviewError):
    """A texture image (``--texture INDEX=IMAGE``) cannot be read, or its index is not a texture index."""
