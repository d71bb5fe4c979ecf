"""Byte-compile the package before its commands are timed.

An editable install is not byte-compiled, and where ``PYTHONDONTWRITEBYTECODE`` is set (as on the
project's machines) Python never caches what it compiles: every command started from a checkout that
``./tasks`` did not set up (a second worktree, a tree just edited) compiles each of our modules it
imports again, about 60 ms of the drawing process's start-up and more in the encoding process's. The
benchmark times what an installed package does, so it compiles first.
"""

from __future__ import annotations

import compileall
from pathlib import Path


def compile_package(root) -> None:
    """Write the bytecode of every module under ``root``/preview that lacks a current one."""
    compileall.compile_dir(str(Path(root) / "preview"), quiet=1)
