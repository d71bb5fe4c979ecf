"""preview.files.atomic.atomic_output: the one way every output reaches its path, whole or not at all."""

from __future__ import annotations

import errno
import os

import pytest

from preview.files import atomic as swap
from preview.files.atomic import atomic_output


def names(directory) -> list[str]:
    return sorted(os.listdir(directory))


def test_a_file_appears_only_on_leaving_the_block(tmp_path):
    target = tmp_path / "a.gif"
    target.write_bytes(b"earlier")
    with atomic_output(str(target), suffix=".gif") as tmp:
        name = os.path.basename(tmp)
        assert name.startswith(".a.gif.") and name.endswith(".gif.part")
        with open(tmp, "wb") as fh:
            fh.write(b"new")
        assert target.read_bytes() == b"earlier"      # not yet
    assert target.read_bytes() == b"new" and names(tmp_path) == ["a.gif"]


@pytest.mark.parametrize("failure", [ValueError("bad"), KeyboardInterrupt(), SystemExit(2),
                                     OSError(errno.ENOSPC, "No space left on device")])
def test_any_failure_removes_the_temporary_file_and_keeps_the_target(tmp_path, failure):
    target = tmp_path / "bones.json"
    target.write_text("earlier")
    with pytest.raises(type(failure)):
        with atomic_output(str(target)) as tmp:
            with open(tmp, "w") as fh:
                fh.write("half")
            raise failure
    assert names(tmp_path) == ["bones.json"] and target.read_text() == "earlier"


class FailingFile:
    """A file object whose close fails, as a flush on a full disk does."""

    def __init__(self, path):
        self.fh = open(path, "wb")

    def write(self, data):
        self.fh.write(data)

    def close(self):
        self.fh.close()
        raise OSError(errno.ENOSPC, "No space left on device")


def test_a_second_error_while_cleaning_up_does_not_keep_the_file_or_hide_the_first(tmp_path):
    target = tmp_path / "a.gif"
    output = atomic_output(str(target))
    output.own(FailingFile(output.path)).write(b"x")
    with pytest.raises(KeyboardInterrupt):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            output.abort()          # the close fails again: quietly, and the file still goes
            raise
    assert names(tmp_path) == []


def test_a_failing_close_on_commit_is_the_outputs_failure(tmp_path):
    target = tmp_path / "a.gif"
    output = atomic_output(str(target))
    output.own(FailingFile(output.path)).write(b"x")
    with pytest.raises(OSError, match="No space"):
        output.commit()
    assert names(tmp_path) == []


def test_a_failing_rename_removes_the_temporary_file(tmp_path, monkeypatch):
    def replace(a, b):
        raise OSError(errno.EXDEV, "Invalid cross-device link")

    monkeypatch.setattr(swap.os, "replace", replace)
    with pytest.raises(OSError, match="cross-device"):
        with atomic_output(str(tmp_path / "a.txt")) as tmp:
            open(tmp, "w").close()
    assert names(tmp_path) == []


def test_the_data_and_the_directory_entry_are_flushed_before_and_after_the_rename(tmp_path, monkeypatch):
    order = []
    real_fsync, real_replace = os.fsync, os.replace

    def fsync(fd):
        order.append(("fsync", os.path.basename(os.readlink(f"/proc/self/fd/{fd}"))))
        return real_fsync(fd)

    def replace(a, b):
        order.append(("replace", os.path.basename(b)))
        return real_replace(a, b)

    monkeypatch.setattr(swap.os, "fsync", fsync)
    monkeypatch.setattr(swap.os, "replace", replace)
    with atomic_output(str(tmp_path / "a.txt")) as tmp:
        open(tmp, "w").close()
    assert [step for step, _ in order] == ["fsync", "replace", "fsync"]
    assert order[0][1].endswith(".part") and order[1][1] == "a.txt" and order[2][1] == tmp_path.name
    order.clear()
    with atomic_output(str(tmp_path / "b.txt"), fsync=False) as tmp:
        open(tmp, "w").close()
    assert order == [("replace", "b.txt")]


def test_a_file_system_that_cannot_flush_is_no_error(tmp_path, monkeypatch):
    def fsync(fd):
        raise OSError(errno.EINVAL, "Invalid argument")

    monkeypatch.setattr(swap.os, "fsync", fsync)
    with atomic_output(str(tmp_path / "a.txt")) as tmp:
        open(tmp, "w").close()
    assert names(tmp_path) == ["a.txt"]


def test_the_new_file_has_the_mode_a_plain_open_gives(tmp_path):
    old = os.umask(0o027)
    try:
        with atomic_output(str(tmp_path / "a.txt")) as tmp:
            open(tmp, "w").close()
    finally:
        os.umask(old)
    assert os.stat(tmp_path / "a.txt").st_mode & 0o777 == 0o640


@pytest.mark.parametrize("exchange", [True, False])
def test_a_directory_is_swapped_in_whole(tmp_path, monkeypatch, exchange):
    if not exchange:
        monkeypatch.setattr(swap, "exchange", lambda a, b: False)
    target = tmp_path / "golden"
    target.mkdir()
    (target / "old.png").write_bytes(b"old")
    with atomic_output(str(target), directory=True) as staging:
        assert os.path.basename(staging).startswith(".golden.") and staging.endswith(".part")
        (tmp_path / staging / "new.png").write_bytes(b"new")
        assert names(target) == ["old.png"]
    assert names(target) == ["new.png"] and names(tmp_path) == ["golden"]


def test_a_failed_directory_leaves_the_old_one_and_nothing_else(tmp_path):
    target = tmp_path / "golden"
    target.mkdir()
    (target / "old.png").write_bytes(b"old")
    with pytest.raises(KeyboardInterrupt):
        with atomic_output(str(target), directory=True) as staging:
            (tmp_path / staging / "new.png").write_bytes(b"new")
            raise KeyboardInterrupt
    assert names(target) == ["old.png"] and names(tmp_path) == ["golden"]


def test_a_new_directory_is_one_rename_and_gets_the_umask_mode(tmp_path):
    old = os.umask(0o022)
    try:
        with atomic_output(str(tmp_path / "set"), directory=True) as staging:
            (tmp_path / staging / "a").write_text("a")
    finally:
        os.umask(old)
    assert names(tmp_path / "set") == ["a"] and os.stat(tmp_path / "set").st_mode & 0o777 == 0o755


def test_an_abort_after_commit_changes_nothing(tmp_path):
    output = atomic_output(str(tmp_path / "a.txt"))
    open(output.path, "w").close()
    output.commit()
    output.abort()
    assert names(tmp_path) == ["a.txt"]
