"""Shared helpers: hand-built .mot bytes straight from the spec tables, and a CLI runner."""

from __future__ import annotations

import contextlib
import io
import os
import struct
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def header(frame_count: int, records: int, loop: int = 1, magic: bytes = b"mtb3") -> bytes:
    """mot-format.md "Header": magic, u16 frame count, u8 record count (terminator included), u8 loop."""
    return magic + struct.pack("<HBB", frame_count, records, loop)


def record(bone: int, code: int, keys: int, data: int) -> bytes:
    """mot-format.md "Curve records": i8 bone, u8 code, u16 keys, u32 offset."""
    return struct.pack("<bBHI", bone, code, keys, data)


def single_record(bone: int, code: int, value: float) -> bytes:
    """A single-pose record: the f32 value sits where the offset would be."""
    return struct.pack("<bBHf", bone, code, 1, value)


TERMINATOR = bytes([0x7F, 0xFF, 0xFF, 0xFF, 0, 0, 0, 0])


def gh_header(last_frame: int, records: int, loop: int = 1, magic: bytes = b"mtb3") -> bytes:
    """mot-format.md "God Hand": Okami's header, but the u16 holds the last frame index (frame count − 1)."""
    return magic + struct.pack("<HBB", last_frame, records, loop)


def gh_record(bone: int, code: int, keys: int, data: int, flags=(0, 0, 0, 0)) -> bytes:
    """A God Hand record: i8 bone, u8 code, u16 keys, 4 flag bytes, u32 offset (12 bytes)."""
    return struct.pack("<bBH4BI", bone, code, keys, *flags, data)


def gh_single_record(bone: int, code: int, value: float, flags=(0, 0, 0, 0)) -> bytes:
    """A God Hand single-pose record: the f32 value after the flags."""
    return struct.pack("<bBH4Bf", bone, code, 1, *flags, value)


GH_TERMINATOR = bytes([0x7F, 0xFF, 0xFF, 0xFF]) + bytes(8)


def run_cli(*args, cwd=None, input=None, timeout=120) -> subprocess.CompletedProcess:
    """Run ``python -m preview ARGS`` in a subprocess, as a user would."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "preview", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, input=input, timeout=timeout, env=env)


def run_main(*args, cwd=None) -> subprocess.CompletedProcess:
    """``mot-preview ARGS`` in this process (no interpreter start-up), as a CompletedProcess.

    What a process would show: stdout, stderr and the exit status, ``SystemExit``
    (argparse's usage errors, ``--version``) included. Renders too: each command
    opens and closes its own GL context. What only a process shows (start-up,
    signals, a fresh GL state) needs :func:`run_cli`.
    """
    from preview.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main([str(a) for a in args])
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
                if exc.code is not None and not isinstance(exc.code, int):
                    print(exc.code, file=sys.stderr)
    finally:
        os.chdir(old)
    return subprocess.CompletedProcess(list(args), code, out.getvalue(), err.getvalue())


def assert_one_line_error(proc: subprocess.CompletedProcess, *needles: str) -> None:
    """Exit 2, no traceback, exactly one stderr line starting 'mot-preview:' containing every needle."""
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("mot-preview: "), lines[0]
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


@pytest.fixture
def write_file(tmp_path):
    def write(name: str, data: bytes) -> Path:
        path = tmp_path / name
        path.write_bytes(data)
        return path
    return write


def pytest_configure(config):
    # pytest-xdist's --dist loadfile hands out the files with the most tests first; ours hands
    # them out in the order below (pytest_collection_modifyitems) instead.
    config.option.loadscopereorder = False


def pytest_collection_modifyitems(config, items):
    """Files holding a test marked ``slow`` first, each still in its own order: the two workers
    start on the long files (real processes: signals, batches of worker processes) while the
    short ones are left to even out the end, instead of one long file running alone last."""
    slow_files = {item.path for item in items if item.get_closest_marker("slow")}
    items.sort(key=lambda item: item.path not in slow_files)


def pytest_addoption(parser):
    parser.addoption("--update-golden", action="store_true",
                     help="rewrite tests/golden/ from the current renderer instead of comparing")


@pytest.fixture
def update_golden(request) -> bool:
    return request.config.getoption("--update-golden")
