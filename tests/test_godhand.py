"""God Hand's .mot: the reader and writer against bytes built by hand from mot-format.md's "God Hand" tables."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest

from conftest import (
    GH_TERMINATOR,
    ROOT,
    TERMINATOR,
    assert_one_line_error,
    gh_header,
    gh_record,
    gh_single_record,
    header,
    record,
    run_main,
    single_record,
)
from preview.errors import MotFormatError
from preview.mot.layout import fitting_games
from preview.mot.motion import Curve, Motion
from preview.mot.read import read_mot
from preview.mot.write import quantum, write_mot

HUMANOID = ROOT / "assets" / "skeletons" / "humanoid.json"

# The blocks of godhand_file(), as mot-format.md lays them out (the same as Okami's).
QUANTIZED_BLOCK = (struct.pack("<6H", 0x5E00, 0x5A00,   # p:  base 1.0,  step 0.25
                               0xDE00, 0x5C00,          # m0: base -1.0, step 0.5
                               0x0000, 0x6000)          # m1: base 0.0,  step 2.0
                   + bytes([0, 0, 2, 1, 10, 4, 0, 0, 5, 2, 4, 3]))   # frames 0, 10, 15 (deltas)
SEMI_BLOCK = struct.pack("<6f", 0.5, 0.25, -1.0, 0.5, 0.0, 2.0) + struct.pack("<8H", 0, 2, 1, 0, 20, 4, 0, 3)
FULL_BLOCK = struct.pack("<HHfff", 0, 0xFFFF, 0.25, 0.5, -0.5) + struct.pack("<HHfff", 16, 0xFFFF, -0.75, 0.0, 1.0)
CODE_64_BLOCK = struct.pack("<2f", 0.0, 0.1) + struct.pack("<21H", *range(21))


def godhand_file() -> bytes:
    """Every family, flags, and a code-64 record: 6 records of 12 bytes end at 80, blocks packed after."""
    return (gh_header(20, 6)                                       # last frame 20: 21 frames
            + gh_single_record(-1, 1, 0.75)                        # single, position.y
            + gh_record(0, 19, 3, 80, flags=(1, 0, 0, 0))          # quantized (16 + 3), rotation.x
            + gh_record(1, 50, 2, 104)                             # semi (48 + 2), position.z
            + gh_record(2, 85, 2, 144, flags=(0, 2, 3, 4))         # full (80 + 5), rotation.z
            + gh_record(3, 64, 21, 176, flags=(5, 6, 7, 8))        # code 64: not a bone channel
            + GH_TERMINATOR
            + QUANTIZED_BLOCK + SEMI_BLOCK + FULL_BLOCK + CODE_64_BLOCK)


def test_a_godhand_file_is_told_from_its_bytes_and_every_family_decodes():
    data = godhand_file()
    assert fitting_games(data) == ["godhand"]
    motion = read_mot(data, strict=True)
    assert (motion.game, motion.frame_count, motion.loop, motion.warnings) == ("godhand", 21, True, [])
    single, quantized, semi, full, code64 = motion.curves
    assert [c.family for c in motion.curves] == ["single", "quantized", "semi", "full", "unknown"]
    assert [c.channel_name for c in motion.curves] == ["position.y", "rotation.x", "position.z", "rotation.z", None]
    assert single.values.tolist() == [0.75]
    assert quantized.frames.tolist() == [0, 10, 15] and quantized.values.tolist() == [1.0, 2.0, 1.5]
    assert quantized.tangent_in.tolist() == [0.0, -1.0, 1.0] and quantized.tangent_out.tolist() == [2.0, 0.0, 6.0]
    assert semi.frames.tolist() == [0, 20] and semi.values.tolist() == [1.0, 1.5]
    assert semi.tangent_in.tolist() == [-0.5, -1.0] and semi.tangent_out.tolist() == [0.0, 6.0]
    assert full.frames.tolist() == [0, 16] and full.values.tolist() == [0.25, -0.75]
    assert [c.flags for c in motion.curves] == [(0, 0, 0, 0), (1, 0, 0, 0), (0, 0, 0, 0), (0, 2, 3, 4), (5, 6, 7, 8)]
    assert (code64.bone, code64.code, code64.keys, code64.data) == (3, 64, 21, 176)
    assert [c.offset for c in motion.curves[1:4]] == [80, 104, 144]


def test_asking_for_the_game_reads_the_same():
    data = godhand_file()
    asked = read_mot(data, game="godhand")
    told = read_mot(data)
    assert [(c.code, c.values.tolist()) for c in asked.curves] == [(c.code, c.values.tolist()) for c in told.curves]


def test_code_50_is_semi_position_z_in_godhand_and_semi_position_x_in_okami():
    assert Curve(0, 50, *[np.zeros(0)] * 4, game="godhand").channel_name == "position.z"
    assert Curve(0, 50, *[np.zeros(0)] * 4).channel_name == "position.x"
    assert Curve(0, 48, *[np.zeros(0)] * 4).family == "unknown"
    assert Curve.make(0, "semi", "scale.z", [0], [1.0], game="godhand").code == 56


def test_errors_name_godhand_offsets():
    # Record 0 at bytes 8-19: its offset field is at 16; pointing inside the records is an error there.
    data = gh_header(9, 2) + gh_record(0, 80, 1, 12) + GH_TERMINATOR + FULL_BLOCK[:16]
    with pytest.raises(MotFormatError) as info:
        read_mot(data, game="godhand")
    assert info.value.offset == 16 and "inside the header/records, which end at byte 32" in info.value.message


def test_a_godhand_record_with_0_keys_is_skipped_with_a_warning_at_its_key_count():
    data = gh_header(9, 3) + gh_record(0, 16, 0, 0) + gh_single_record(1, 3, 0.5) + GH_TERMINATOR
    motion = read_mot(data, game="godhand")
    assert [c.code for c in motion.curves] == [3]
    assert motion.warnings[0].startswith("byte 10: keyframe count 0")


def test_godhand_frame_count_is_the_stored_last_frame_plus_one():
    data = gh_header(0, 2) + gh_single_record(0, 0, 1.0) + GH_TERMINATOR
    assert read_mot(data).frame_count == 1
    assert read_mot(gh_header(0xFFFF, 2) + gh_single_record(0, 0, 1.0) + GH_TERMINATOR).frame_count == 0x10000


# --------------------------------------------------------------------------
# Writing


def writable_motion() -> Motion:
    """Curves whose values the quantizers store exactly, with flags."""
    return Motion(40, True, [
        Curve.make(-1, "single", "position.y", [0], [0.75], game="godhand"),
        Curve.make(0, "quantized", "rotation.x", [0, 4, 10], [0.0, 0.0, 0.0], game="godhand", flags=(1, 0, 0, 0)),
        Curve.make(1, "full", "rotation.z", [0, 30], [0.5, -0.25], [1.0, 0.0], [0.0, 2.0], game="godhand"),
        Curve.make(2, "semi", "scale.x", [39], [1.5], game="godhand", flags=(0, 0, 0, 9)),
    ], game="godhand")


def test_godhand_writer_with_align_4_matches_the_hand_built_layout():
    # 5 records of 12 bytes end at 68; quantized (24 bytes) at 68, full (32) at 92, semi (32) at 124.
    expected = (gh_header(39, 5)
                + gh_single_record(-1, 1, 0.75)
                + gh_record(0, 19, 3, 68, flags=(1, 0, 0, 0))
                + gh_record(1, 85, 2, 92)
                + gh_record(2, 54, 1, 124, flags=(0, 0, 0, 9))
                + GH_TERMINATOR
                + bytes(12) + bytes([0, 0, 0, 0, 4, 0, 0, 0, 6, 0, 0, 0])
                + struct.pack("<HHfff", 0, 0xFFFF, 0.5, 1.0, 0.0) + struct.pack("<HHfff", 30, 0xFFFF, -0.25, 0.0, 2.0)
                + struct.pack("<6f", 1.5, 0, 0, 0, 0, 0) + struct.pack("<4H", 39, 0, 0, 0))
    assert write_mot(writable_motion(), align=4) == expected
    assert write_mot(writable_motion(), align=4, game="godhand") == expected


def test_godhand_writer_default_alignment_is_16_and_reads_back():
    data = write_mot(writable_motion())
    assert [struct.unpack_from("<I", data, 8 + 12 * i + 8)[0] for i in (1, 2, 3)] == [80, 112, 144]
    back = read_mot(data, strict=True)
    assert back.game == "godhand" and back.frame_count == 40
    assert [c.flags for c in back.curves] == [c.flags for c in writable_motion().curves]


def test_a_motion_converts_between_the_games_by_family_and_channel():
    okami = read_mot(ROOT / "assets" / "motions" / "humanoid_idle.mot")   # semi-precision and single pose
    godhand = read_mot(write_mot(okami, game="godhand"))
    again = read_mot(write_mot(godhand, game="okami"))
    assert (godhand.game, again.game) == ("godhand", "okami")
    assert godhand.frame_count == again.frame_count == okami.frame_count
    for a, b, c in zip(okami.curves, godhand.curves, again.curves):
        assert (a.bone, a.family, a.channel) == (b.bone, b.family, b.channel) == (c.bone, c.family, c.channel)
        assert a.code == c.code and (b.code == a.code - 2 if a.family == "semi" else b.code == a.code)
        assert np.array_equal(a.frames, b.frames)
        for x, y, q in zip((a.values, a.tangent_in, a.tangent_out), (b.values, b.tangent_in, b.tangent_out),
                           quantum(a)):
            assert np.all(np.abs(x - y) <= q * (1 + 1e-9) + 1e-7)


def test_the_godhand_writer_refuses_what_its_header_cannot_hold():
    with pytest.raises(ValueError, match="frame count 0"):
        write_mot(Motion(0, True, []), game="godhand")
    assert read_mot(write_mot(Motion(0x10000, True, []), game="godhand"), game="godhand").frame_count == 0x10000
    # Code 48 is unknown to Okami but semi-precision position.x in God Hand: its raw record cannot go there.
    unknown = Curve(0, 48, *[np.zeros(0)] * 4, keys=3, data=99)
    with pytest.raises(ValueError, match="code 48"):
        write_mot(Motion(5, True, [unknown]), game="godhand")
    with pytest.raises(ValueError, match="unknown game"):
        write_mot(Motion(5, True, []), game="bayonetta")


# --------------------------------------------------------------------------
# Telling the layouts apart


def test_a_file_that_fits_both_layouts_needs_the_game():
    # One record, the terminator, with room for God Hand's 12 bytes: either reading is whole,
    # and they disagree on the frame count.
    data = header(9, 1) + GH_TERMINATOR
    assert fitting_games(data) == ["okami", "godhand"]
    with pytest.raises(MotFormatError) as info:
        read_mot(data)
    assert info.value.offset == 8 and "--game okami or --game godhand" in info.value.message
    assert read_mot(data, game="okami").frame_count == 9
    assert read_mot(data, game="godhand").frame_count == 10


def test_okami_files_stay_okami():
    data = header(9, 3) + record(1, 80, 1, 32) + single_record(0, 0, 1.0) + TERMINATOR + FULL_BLOCK[:16]
    assert fitting_games(data) == ["okami"] and read_mot(data).game == "okami"
    for path in sorted((ROOT / "assets" / "motions").glob("*.mot")):
        assert fitting_games(path.read_bytes()) == ["okami"], path


def test_a_file_that_fits_neither_is_read_as_okami_with_its_usual_diagnosis_and_a_warning():
    data = header(9, 1) + single_record(0, 0, 1.0) + bytes(4)   # no terminator, no offset to tell by
    assert fitting_games(data) == []
    motion = read_mot(data)
    assert motion.game == "okami" and "terminator" in motion.warnings[0]
    assert motion.warnings[1] == ("byte 8: neither record layout fits; read with Okami's 8-byte records "
                                  "(pass --game to choose)")
    with pytest.raises(MotFormatError, match="terminator"):   # the first problem fails a strict read
        read_mot(data, strict=True)
    assert read_mot(data, game="okami").warnings == [motion.warnings[0]]


def test_without_a_terminator_the_data_offsets_tell_the_game():
    # God Hand's record 0 points at byte 20, past its 12-byte record; read with 8-byte records its
    # "offset" is the flag bytes, 0, inside the records. Okami's twin is the other way round.
    godhand = gh_header(9, 1) + gh_record(0, 80, 1, 20) + FULL_BLOCK[:16]
    okami = header(9, 1) + record(0, 80, 1, 16) + FULL_BLOCK[:16]
    for data, game, size in ((godhand, "godhand", 12), (okami, "okami", 8)):
        assert fitting_games(data) == []
        motion = read_mot(data)
        assert motion.game == game and motion.curves[0].values.tolist() == [0.25]
        assert "no terminator" in motion.warnings[0]
        assert f"{size}-byte records, the only ones whose records and data offsets fit" in motion.warnings[1]


def test_cli_ambiguous_file_is_one_line_asking_for_the_game(write_file):
    path = write_file("both.mot", header(9, 1) + GH_TERMINATOR)
    assert_one_line_error(run_main("info", path), "both.mot", "byte 8", "--game")
    assert_one_line_error(run_main("dump", path), "--game")
    proc = run_main("info", path, "--game", "godhand")
    assert proc.returncode == 0 and "(God Hand layout), 10 frames" in proc.stdout


def test_cli_info_names_the_game(write_file):
    path = write_file("gh.mot", godhand_file())
    proc = run_main("info", path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines()[0].startswith(f"{path}: mtb3 (God Hand layout), 21 frames")
    doc = json.loads(run_main("info", path, "--json").stdout)
    assert doc["game"] == "godhand" and [r["code"] for r in doc["curves"]] == [1, 19, 50, 85, 64]
    assert json.loads(run_main("info", ROOT / "assets/motions/wolf_alert.mot", "--json").stdout)["game"] == "okami"


# --------------------------------------------------------------------------
# A God Hand file drives a skeleton: dump and render, the same as its Okami twin


def humanoid_tables():
    """(bone, family, channel, block or value) for the humanoid: arms down, a leg swinging, the head turning."""
    leg = struct.pack("<6H", 0xDE00, 0x5A00, 0, 0, 0, 0) + bytes([0, 4, 0, 0, 15, 0, 0, 0, 15, 4, 0, 0])
    head = struct.pack("<6f", -0.5, 0.001, 0, 0, 0, 0) + struct.pack("<8H", 0, 0, 0, 0, 30, 1000, 0, 0)
    hips = struct.pack("<HHfff", 0, 0xFFFF, 0.95, 0, 0) + struct.pack("<HHfff", 30, 0xFFFF, 1.05, 0, 0)
    return [(5, "single", 5, -1.3), (9, "single", 5, 1.3), (12, "quantized", 3, leg),
            (3, "semi", 4, head), (18, "full", 1, hips)]


def build_file(game: str) -> bytes:
    """humanoid_tables() as a file of ``game``'s layout, blocks packed after the terminator."""
    bases = {"single": 0, "quantized": 16, "semi": 48 if game == "godhand" else 50, "full": 80}
    rows = humanoid_tables()
    size = 12 if game == "godhand" else 8
    offset = 8 + size * (len(rows) + 1)
    records, blocks = b"", b""
    for bone, family, channel, payload in rows:
        code = bases[family] + channel
        if family == "single":
            records += (gh_single_record if game == "godhand" else single_record)(bone, code, payload)
            continue
        keys = (len(payload) - (0 if family == "full" else 12 if family == "quantized" else 24)) \
            // {"quantized": 4, "semi": 8, "full": 16}[family]
        records += (gh_record if game == "godhand" else record)(bone, code, keys, offset + len(blocks))
        blocks += payload
    if game == "godhand":
        return gh_header(30, len(rows) + 1) + records + GH_TERMINATOR + blocks
    return header(31, len(rows) + 1) + records + TERMINATOR + blocks


def test_a_godhand_file_built_from_the_tables_dumps_like_its_okami_twin(write_file):
    gh, ok = write_file("gh.mot", build_file("godhand")), write_file("ok.mot", build_file("okami"))
    docs = []
    for path in (gh, ok):
        proc = run_main("dump", path, "--skeleton", HUMANOID)
        assert proc.returncode == 0 and proc.stderr == "", proc.stderr
        docs.append(json.loads(proc.stdout))
    a, b = docs
    assert a["frame_count"] == b["frame_count"] == 31
    assert [c["code"] for c in a["channels"]] == [5, 5, 19, 52, 81]
    assert [c["values"] for c in a["channels"]] == [c["values"] for c in b["channels"]]
    assert a["joints"] == b["joints"]
    head = a["channels"][3]["values"]
    assert head[0] == -0.5 and head[30] == pytest.approx(0.5, abs=1e-6)
    hips = next(j for j in a["joints"] if j["name"] == "hips")
    assert hips["positions"][0][1] == pytest.approx(0.95) and hips["positions"][30][1] == pytest.approx(1.05)


def test_a_godhand_file_built_from_the_tables_renders_like_its_okami_twin():
    from preview.render.motion import render_motion
    from preview.skeletons.loader import load_skeleton
    from preview.view.options import RenderOptions

    skeleton = load_skeleton(HUMANOID)
    options = RenderOptions(size=(64, 64))
    gh, ok = (list(render_motion(read_mot(build_file(g)), skeleton, [0, 15, 30], options, warn=None))
              for g in ("godhand", "okami"))
    assert all(np.array_equal(x, y) for x, y in zip(gh, ok))
    assert not np.array_equal(gh[0], gh[2])                      # the leg and head move
    assert len(np.unique(gh[0].reshape(-1, 3), axis=0)) > 10     # a figure, not an empty picture


def test_cli_renders_a_godhand_file(tmp_path):
    path = tmp_path / "gh.mot"
    path.write_bytes(build_file("godhand"))
    out = tmp_path / "still.png"
    proc = run_main(path, "--skeleton", HUMANOID, "-o", out, "--end", "0", "--size", "48x48", "-q")
    assert proc.returncode == 0, proc.stderr
    from PIL import Image
    assert Image.open(out).size == (48, 48)
