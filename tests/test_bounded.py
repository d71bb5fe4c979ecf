"""preview.files.bounded.read_bounded: one bounded read for every input file."""

from __future__ import annotations

import pytest

from preview.errors import ArchiveError
from preview.files.bounded import read_bounded


def test_reads_a_file_up_to_the_limit_and_refuses_one_past_it(tmp_path):
    path = tmp_path / "x.dat"
    path.write_bytes(b"12345678")
    assert read_bounded(str(path), 8, ArchiveError, lambda: "too big") == b"12345678"
    with pytest.raises(ArchiveError, match="too big") as caught:
        read_bounded(str(path), 7, ArchiveError, lambda: "too big")
    assert caught.value.file == str(path)


def test_an_unreadable_file_names_the_reason(tmp_path):
    with pytest.raises(ArchiveError, match="cannot read: No such file or directory"):
        read_bounded(str(tmp_path / "missing.dat"), 8, ArchiveError, lambda: "too big")
