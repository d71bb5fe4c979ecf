"""Operating-system failures in words a user can act on, each on one line.

    OSError (ENOSPC, EACCES, …) ──describe──▶ "disk full (No space left on device)"
    any text with a path in it ──one_line──▶ the same text, control characters escaped

A write can fail anywhere in the middle of a render (a full disk, a vanished
directory); the writer removes its temporary file and the error names the
output, not the input being read. A file name may hold a newline or other
control characters; printed as they are they would split the one error line
in two, so they are written as Python escapes (``\\n``, ``\\x1b``).
"""

from __future__ import annotations

import errno
import os
import re

from preview.errors import OutputError

#: errnos that mean "no room left": the disk, or the user's quota on it.
DISK_FULL = {errno.ENOSPC, errno.EDQUOT}

_CONTROL = re.compile(r"[\x00-\x1f\x7f]")


def one_line(text: str) -> str:
    """``text`` with every control character (newline, tab, escape …) written as a Python escape."""
    return _CONTROL.sub(lambda m: repr(m.group())[1:-1], text)


def describe(exc: OSError) -> str:
    """What went wrong, in a few words: ``disk full (No space left on device)`` or ffmpeg's ``strerror``."""
    text = exc.strerror or str(exc) or type(exc).__name__
    if exc.errno in DISK_FULL:
        return f"disk full ({text})"
    return text


def output_error(exc: OSError, target: str) -> OutputError:
    """An OSError met while writing ``target``, as an OutputError naming ``target`` (or the file the
    error itself names, when it is another one, e.g. a frame of a directory of PNGs)."""
    file = exc.filename if isinstance(exc.filename, str) and not is_temporary(exc.filename) else target
    return OutputError(f"cannot write: {describe(exc)}", file=file)


#: What the name of every temporary file or directory beside an output ends with (preview.files.atomic).
TEMP_SUFFIX = ".part"


def is_temporary(path: str) -> bool:
    """Whether ``path`` names one of the temporary files or directories made beside an output
    (``.<name>.<random>….part``, :func:`preview.files.atomic.atomic_output`)."""
    name = os.path.basename(path.rstrip(os.sep))
    return name.startswith(".") and name.endswith(TEMP_SUFFIX)


def remove_quietly(path: str | None) -> None:
    """Remove a temporary file if it is there; a second failure must not hide the first one."""
    if not path:
        return
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass
    except OSError:
        pass  # nothing more can be done; the error being handled is the one to report
