"""The .dat reader on archives built by hand from docs/model-format.md, its writer, list and unpack."""

from __future__ import annotations

import json
import os
import random
import struct

import pytest

from conftest import assert_one_line_error, run_cli, run_main
from preview.errors import ArchiveError, OutputError
from preview.model.archive import (
    is_member_spec,
    listing,
    read_archive,
    read_member,
    split_member_spec,
    unpack,
    write_dat,
)
from preview.mot.motion import Curve, Motion
from preview.mot.write import write_mot
from support.gamefiles import hand_dat

MOT = write_mot(Motion(12, True, [Curve.make(0, "single", "rotation.x", [0], [0.5])]))
MEMBERS = [(b"MD", b"scr\0" + bytes(60)), (b"MOT", MOT), (b"DDP", b"texture!")]


def test_hand_built_archive_members_are_named_from_index_and_tag():
    data = hand_dat(MEMBERS)
    archive = read_archive(data, file="pl00.dat")
    assert [(m.index, m.type, m.name, m.size) for m in archive.members] == [
        (0, "MD", "0000.md", 64), (1, "MOT", "0001.mot", len(MOT)), (2, "DDP", "0002.ddp", 8)]
    for member, (_, content) in zip(archive.members, MEMBERS):
        assert archive.member_bytes(member) == content          # the 32-byte headers are left out
    assert not archive.warnings


def test_blank_slots_are_skipped_and_indices_kept():
    archive = read_archive(hand_dat(MEMBERS, blank={1}), file="pl00.dat")
    assert [m.name for m in archive.members] == ["0000.md", "0002.ddp"]
    # member 0 now runs to member 2's header: the blank slot's bytes belong to it
    assert archive.members[0].size == 64 + 32 + len(MOT)


def test_members_are_found_by_listed_name_or_by_index():
    archive = read_archive(hand_dat(MEMBERS), file="pl00.dat")
    assert archive.find("0001.mot").index == 1
    assert archive.find("0001.MOT").index == 1
    assert archive.find("2").name == "0002.ddp"
    with pytest.raises(ArchiveError, match=r"no member 'run.mot'; it holds 0000.md, 0001.mot, 0002.ddp"):
        archive.find("run.mot")


def swapped_slots(data: bytes, a: int, b: int) -> bytes:
    """``data`` (an archive from hand_dat) with table slots a and b swapped, offset and tag: the same
    members, listed in another order than their data lies in."""
    count = struct.unpack_from("<I", data)[0]
    out = bytearray(data)
    for at, size in ((4, 4), (4 + 4 * count, 4)):
        first, second = at + size * a, at + size * b
        out[first:first + size], out[second:second + size] = data[second:second + size], data[first:first + size]
    return bytes(out)


def test_the_archive_tools_names_find_members_by_type_and_rank_by_offset():
    # Table slots 0 and 2 swapped: slot 2 holds the MD, whose data comes first (DAT.gd ranks by offset).
    archive = read_archive(swapped_slots(hand_dat(MEMBERS), 0, 2), file="pl00.dat")
    assert [(m.index, m.type, m.name, m.tool_name) for m in archive.members] == [
        (0, "DDP", "0000.ddp", "DDP_2"), (1, "MOT", "0001.mot", "MOT_1"), (2, "MD", "0002.md", "MD_0")]
    for key in ("MD_0", "md_0", "MD_0.md", "MD/MD_0.md", "MD\\MD_0.md", "pl00_extracted/MD/MD_0.md", "0002.md", "2"):
        assert archive.find(key).index == 2, key
    assert archive.member_bytes(archive.find("DDP/DDP_2.ddp")) == b"texture!"
    with pytest.raises(ArchiveError, match=r"no member 'MOT_0'; the archive tool's member 0 is MD_0 \(ours 0002.md\)"):
        archive.find("MOT_0")
    with pytest.raises(ArchiveError, match=r"no member 'MOT_7'; it holds"):
        archive.find("MOT_7")
    # Blank slots take no rank: the tool leaves them out before numbering.
    blanked = read_archive(hand_dat(MEMBERS, blank={0}), file="pl00.dat")
    assert [m.tool_name for m in blanked.members] == ["MOT_0", "DDP_1"]


def test_member_specs(tmp_path):
    assert split_member_spec("a/b.DAT:0003.mot") == ("a/b.DAT", "0003.mot")
    assert is_member_spec("pl00.dat:3") and not is_member_spec("pl00.dat") and not is_member_spec("x.mot")
    path = tmp_path / "pl00.dat"
    path.write_bytes(hand_dat(MEMBERS))
    assert read_member(f"{path}:1") == MOT
    assert read_member(f"{path}:0002.ddp") == b"texture!"
    assert read_member(f"{path}:MOT_1") == MOT and read_member(f"{path}:DDP/DDP_2.ddp") == b"texture!"
    assert_one_line_error(run_main("info", f"{path}:MOT_0"), str(path), "the archive tool's member 0 is MD_0")


def test_writer_output_reads_like_the_hand_built_archive():
    ours = read_archive(write_dat([(t.decode(), d) for t, d in MEMBERS]))
    hand = read_archive(hand_dat(MEMBERS))
    assert [(m.index, m.type, m.name, m.size) for m in ours.members] == \
           [(m.index, m.type, m.name, m.size) for m in hand.members]
    assert [ours.member_bytes(m) for m in ours.members] == [hand.member_bytes(m) for m in hand.members]


def test_a_last_tag_other_than_rof_is_a_warning():
    archive = read_archive(hand_dat(MEMBERS, trailer_tag=b"END\0"))
    assert len(archive.members) == 3 and "not 'ROF'" in archive.warnings[0]


# --------------------------------------------------------------------------
# Damage and encryption, each at its byte offset.

def _error(data: bytes) -> ArchiveError:
    with pytest.raises(ArchiveError) as info:
        read_archive(data, file="bad.dat")
    assert 0 <= info.value.offset <= len(data) and "\n" not in str(info.value)
    return info.value


def test_encrypted_archive_is_refused_in_one_line():
    noise = random.Random(7).randbytes(4096)                     # what Blowfish output looks like
    err = _error(noise)
    assert err.message.endswith("encrypted; decrypt it with the game's tools first")


def test_tags_that_are_not_ascii_read_as_encrypted():
    data = bytearray(hand_dat(MEMBERS))
    tag_at = 4 + 4 * 4
    data[tag_at + 4:tag_at + 8] = b"\x9c\x01\xf3\x7f"
    err = _error(bytes(data))
    assert err.offset == tag_at + 4 and "encrypted" in err.message


def test_a_motion_or_model_given_as_an_archive_is_named_as_such():
    assert "a .mot motion, not an archive" in _error(MOT).message
    assert "an MD or SCR model" in _error(b"scr\0" + bytes(60)).message


def test_too_short_and_empty():
    assert _error(b"\x01\x00").offset == 0
    assert "at least its ROF" in _error(struct.pack("<I", 0)).message


def test_trailer_offset_outside_the_file():
    data = bytearray(hand_dat(MEMBERS))
    struct.pack_into("<I", data, 4 + 4 * 3, len(data) + 1)
    assert _error(bytes(data)).offset == 4 + 4 * 3


def test_member_offset_outside_the_archive():
    data = bytearray(hand_dat(MEMBERS))
    struct.pack_into("<I", data, 4 + 4 * 1, 10)                   # inside the tables
    assert _error(bytes(data)).offset == 4 + 4 * 1


def test_members_closer_than_a_header_apart():
    data = bytearray(hand_dat(MEMBERS))
    first = struct.unpack_from("<I", data, 4)[0]
    struct.pack_into("<I", data, 8, first + 8)
    err = _error(bytes(data))
    assert err.offset == 8 and "32-byte header" in err.message


# --------------------------------------------------------------------------
# list and unpack.

def test_listing_gives_motions_frames_and_curves_and_survives_a_broken_one():
    broken = MOT[:10]
    archive = read_archive(hand_dat(MEMBERS + [(b"MOT", broken)]), file="pl00.dat")
    heard = []
    rows = listing(archive, warn=heard.append)
    assert rows[1]["frames"] == 12 and rows[1]["curves"] == 1
    assert "frames" not in rows[0]
    assert rows[3]["frames"] is None and len(heard) == 1 and "pl00.dat:0003.mot" in heard[0]


def test_unpack_writes_every_member_and_refuses_a_file(tmp_path):
    archive = read_archive(hand_dat(MEMBERS), file="pl00.dat")
    paths = unpack(archive, str(tmp_path / "out"))
    assert sorted(os.listdir(tmp_path / "out")) == ["0000.md", "0001.mot", "0002.ddp"]
    assert [open(p, "rb").read() for p in paths] == [d for _, d in MEMBERS]
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match="not a directory"):
        unpack(archive, str(tmp_path / "file"))
    with pytest.raises(OutputError, match="does not exist"):
        unpack(archive, str(tmp_path / "missing" / "out"))


def test_list_command_prints_a_table_and_json(tmp_path):
    path = tmp_path / "pl00.dat"
    path.write_bytes(hand_dat(MEMBERS))
    proc = run_cli("list", path)                                   # the one real process for `list`
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == f"{path}: 3 members"
    assert lines[1].split() == ["index", "type", "name", "tool", "name", "size", "frames", "curves"]
    assert lines[3].split() == ["1", "MOT", "0001.mot", "MOT_1", str(len(MOT)), "12", "1"]
    doc = json.loads(run_main("list", path, "--json").stdout)
    assert [m["name"] for m in doc["members"]] == ["0000.md", "0001.mot", "0002.ddp"]
    assert [m["tool_name"] for m in doc["members"]] == ["MD_0", "MOT_1", "DDP_2"]


def test_unpack_command_in_a_real_process(tmp_path):
    path = tmp_path / "pl00.dat"
    path.write_bytes(hand_dat(MEMBERS))
    proc = run_cli("unpack", path, "-o", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "out" / "0001.mot").read_bytes() == MOT
    assert not [n for n in os.listdir(tmp_path / "out") if n.endswith(".part")]


def test_commands_on_an_encrypted_archive_say_so_in_one_line(tmp_path):
    path = tmp_path / "hd.dat"
    path.write_bytes(random.Random(3).randbytes(2048))
    assert_one_line_error(run_main("list", path), str(path), "byte 0", "encrypted; decrypt it")
    assert_one_line_error(run_main("info", f"{path}:1"), "encrypted")
    out = tmp_path / "out"
    assert_one_line_error(run_main("unpack", path, "-o", out), "encrypted")
    assert not out.exists()


def test_unknown_member_is_one_line(tmp_path):
    path = tmp_path / "pl00.dat"
    path.write_bytes(hand_dat(MEMBERS))
    assert_one_line_error(run_main("info", f"{path}:run.mot"), "no member 'run.mot'", "mot-preview list")


def test_an_archive_without_flags_and_with_space_padded_tags():
    """Tables as the bare layout gives them: count, offsets, tags, then straight to the first header."""
    count = 3
    tables = 4 + 8 * count
    first = tables + 32
    second = first + len(MOT) + 32
    trailer = second + 8 + 32
    data = struct.pack("<4I", count, first, second, trailer) + b"MOT DDP ROF "
    data += bytes(32) + MOT + bytes(32) + b"texture!" + bytes(32)
    archive = read_archive(data)
    assert [(m.name, m.size) for m in archive.members] == [("0000.mot", len(MOT)), ("0001.ddp", 8)]
    assert archive.member_bytes(archive.members[0]) == MOT and not archive.warnings
