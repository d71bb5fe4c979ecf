"""A file the user may not read, where the suite runs as root (as CI does) and every file is readable:
the refusal is simulated where the file is opened, so the message is checked all the same."""

from __future__ import annotations

import pytest

from conftest import ROOT
from preview.errors import SkeletonError
from preview.skeletons.loader import load_skeleton


def test_an_unreadable_skeleton_is_one_error_naming_the_file(tmp_path, monkeypatch):
    import preview.files.bounded

    path = tmp_path / "s.json"
    path.write_bytes((ROOT / "assets/skeletons/wolf.json").read_bytes())

    def refuse(name, *args, **kwargs):
        raise PermissionError(13, "Permission denied", str(name))

    monkeypatch.setattr(preview.files.bounded, "open", refuse, raising=False)
    with pytest.raises(SkeletonError) as info:
        load_skeleton(path)
    assert info.value.file == str(path) and info.value.message == "cannot read: Permission denied"
