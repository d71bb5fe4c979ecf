"""The .mot reader and writer, against bytes built by hand from mot-format.md's tables."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from conftest import TERMINATOR, header, record, single_record
from preview.errors import MotFormatError
from preview.mot.motion import Curve, Motion
from preview.mot.pghalf import float_to_pghalf, pghalf_to_float
from preview.mot.read import read_mot
from preview.mot.write import quantum, write_mot

# --------------------------------------------------------------------------
# pghalf


@pytest.mark.parametrize("bits, expected", [
    (0x5E00, 1.0),                     # e = 47: 2^0
    (0x6000, 2.0),                     # e = 48
    (0x5C00, 0.5),                     # e = 46
    (0x5A00, 0.25),                    # e = 45
    (0xDE00, -1.0),                    # sign bit
    (0x5E01, 1.0 + 1 / 512),           # one mantissa step
    (0x5FFF, 2.0 - 1 / 512),           # largest below 2
    (0x0000, 0.0),
    (0x0001, 2.0 ** -46 / 512),        # subnormal: 2^-46 · m/512
    (0x0100, 2.0 ** -46 * 0.5),
    (0x8100, -(2.0 ** -46) * 0.5),
    (0x0200, 2.0 ** -46),              # smallest normal equals the subnormal limit
    (0x7DFF, 2.0 ** 15 * (1 + 511 / 512)),
])
def test_pghalf_decodes_hand_worked_values(bits, expected):
    assert pghalf_to_float(bits) == expected


@pytest.mark.parametrize("bits, expected", [
    (0x7E00, 65536.0),                 # e = 63 follows the plain formula: 2^16
    (0x7E01, 65536.0 * (1 + 1 / 512)),
    (0x7FFF, 130944.0),                # the largest code: 2^16 · (1 + 511/512)
    (0xFE00, -65536.0),
    (0xFFFF, -130944.0),
])
def test_pghalf_exponent_63_is_finite(bits, expected):
    assert pghalf_to_float(bits) == expected


def test_every_pghalf_code_is_finite_and_magnitudes_are_monotone():
    codes = np.arange(0x8000, dtype=np.uint16)
    mags = pghalf_to_float(codes)
    assert np.all(np.isfinite(mags)) and np.all(np.diff(mags) > 0)
    assert np.array_equal(pghalf_to_float(codes | 0x8000), -mags)


def test_pghalf_exponent_0_stays_subnormal_within_1e_14_of_the_plain_formula():
    m = np.arange(512)
    plain = 2.0 ** -47 * (1 + m / 512)         # what the tools compute for e = 0
    ours = pghalf_to_float(m.astype(np.uint16))
    assert np.array_equal(ours, 2.0 ** -46 * m / 512)
    assert np.abs(ours - plain).max() < 1e-14


def test_pghalf_encoder_reaches_exponent_63():
    assert float_to_pghalf(65536.0) == 0x7E00
    assert float_to_pghalf(130944.0) == 0x7FFF
    assert float_to_pghalf(-100000.0) == 0x8000 | 0x7E00 | round((100000 / 65536 - 1) * 512)
    with pytest.raises(ValueError, match="130944"):
        float_to_pghalf(131000.0)


def test_a_quantized_curve_with_exponent_63_bases_reads_finite_values():
    # p base 65536 (0x7E00), step 256 (0x6E00: e = 55); m0/m1 zero.
    pg = struct.pack("<6H", 0x7E00, 0x6E00, 0, 0, 0, 0)
    keys = bytes([0, 0, 0, 0, 4, 255, 0, 0])
    data = header(5, 2) + record(-1, 16, 2, 24) + TERMINATOR + pg + keys
    motion = read_mot(data, strict=True)
    assert motion.curves[0].values.tolist() == [65536.0, 65536.0 + 256 * 255]
    assert motion.warnings == []


def test_the_writer_stores_values_past_the_old_pghalf_range():
    curve = Curve.make(-1, "quantized", 0, [0, 10], [70000.0, 120000.0])
    back = read_mot(write_mot(Motion(11, False, [curve]))).curves[0]
    assert np.all(np.abs(back.values - curve.values) <= quantum(curve)[0] * (1 + 1e-9))


# --------------------------------------------------------------------------
# Each family from hand-built bytes


def test_single_pose_record_holds_its_value():
    data = header(10, 2, loop=0) + single_record(-1, 5, 0.52) + TERMINATOR
    motion = read_mot(data)
    assert (motion.frame_count, motion.loop) == (10, False)
    (curve,) = motion.curves
    assert (curve.bone, curve.code, curve.family, curve.channel_name) == (-1, 5, "single", "rotation.z")
    assert curve.values[0] == pytest.approx(0.52, abs=1e-7)
    assert motion.warnings == []


def quantized_file() -> bytes:
    # One curve, data right after the two records at byte 8 + 16 = 24.
    pg = struct.pack("<6H", 0x5E00, 0x5A00,   # p:  base 1.0,  step 0.25
                     0xDE00, 0x5C00,          # m0: base -1.0, step 0.5
                     0x0000, 0x6000)          # m1: base 0.0,  step 2.0
    keys = bytes([0, 0, 2, 1,                 # frame 0:  p 1.0, m0 0.0,  m1 2.0
                  10, 4, 0, 0,                # frame 10: p 2.0, m0 -1.0, m1 0.0
                  5, 2, 4, 3])                # frame 15: p 1.5, m0 1.0,  m1 6.0
    return header(16, 2) + record(3, 17, 3, 24) + TERMINATOR + pg + keys


def test_quantized_curve_dequantizes_with_pghalf_and_frame_deltas():
    (curve,) = read_mot(quantized_file()).curves
    assert (curve.bone, curve.family, curve.channel_name) == (3, "quantized", "position.y")
    assert curve.frames.tolist() == [0, 10, 15]
    assert curve.values.tolist() == [1.0, 2.0, 1.5]
    assert curve.tangent_in.tolist() == [0.0, -1.0, 1.0]
    assert curve.tangent_out.tolist() == [2.0, 0.0, 6.0]


def test_semi_precision_curve_uses_f32_bases_and_absolute_frames():
    head = struct.pack("<6f", 0.5, 0.001, -0.1, 0.0001, 0.0, 0.01)
    keys = struct.pack("<4H", 0, 1000, 500, 0) + struct.pack("<4H", 20, 0, 1000, 300)
    data = header(21, 2) + record(0, 53, 2, 24) + TERMINATOR + head + keys
    (curve,) = read_mot(data).curves
    assert (curve.family, curve.channel_name) == ("semi", "rotation.x")
    assert curve.frames.tolist() == [0, 20]
    np.testing.assert_allclose(curve.values, [1.5, 0.5], atol=1e-6)
    np.testing.assert_allclose(curve.tangent_in, [-0.05, 0.0], atol=1e-6)
    np.testing.assert_allclose(curve.tangent_out, [0.0, 3.0], atol=1e-6)


def full_file(frames=(0, 8), values=(0.25, -0.75)) -> bytes:
    keys = b"".join(struct.pack("<HHfff", f, 0xFFFF, v, 0.5, -0.5) for f, v in zip(frames, values))
    return header(9, 2) + record(1, 88, len(frames), 24) + TERMINATOR + keys


def test_full_precision_curve_reads_f32_keys():
    (curve,) = read_mot(full_file()).curves
    assert (curve.family, curve.channel_name) == ("full", "scale.z")
    assert curve.frames.tolist() == [0, 8]
    assert curve.values.tolist() == [0.25, -0.75]
    assert curve.tangent_in.tolist() == [0.5, 0.5]
    assert curve.tangent_out.tolist() == [-0.5, -0.5]


def test_unknown_property_codes_are_kept_not_fatal():
    data = header(5, 3) + record(0, 33, 2, 0xDEADBEEF) + single_record(0, 1, 2.0) + TERMINATOR
    motion = read_mot(data)
    assert [c.family for c in motion.curves] == ["unknown", "single"]
    (unknown,) = motion.unknown
    assert (unknown.bone, unknown.code, unknown.keys, unknown.data) == (0, 33, 2, 0xDEADBEEF)
    assert unknown.channel is None


def test_several_curves_with_data_blocks_in_any_order():
    # Two full-precision curves whose blocks are stored in reverse order of their records.
    k1 = struct.pack("<HHfff", 0, 0xFFFF, 1.0, 0, 0) + struct.pack("<HHfff", 4, 0xFFFF, 2.0, 0, 0)
    k0 = struct.pack("<HHfff", 0, 0xFFFF, 7.0, 0, 0)
    start = 8 + 3 * 8
    data = header(5, 3) + record(0, 80, 1, start + len(k1)) + record(1, 81, 2, start) + TERMINATOR + k1 + k0
    c0, c1 = read_mot(data).curves
    assert c0.values.tolist() == [7.0] and c1.values.tolist() == [1.0, 2.0]


# --------------------------------------------------------------------------
# Structural errors name the byte offset


def error_of(data: bytes, **kw) -> MotFormatError:
    with pytest.raises(MotFormatError) as info:
        read_mot(data, name="x.mot", **kw)
    return info.value


def test_wrong_magic_is_an_error_unless_asked_to_read_anyway():
    data = header(9, 2, magic=b"MOT\0") + single_record(0, 0, 1.0) + TERMINATOR
    err = error_of(data)
    assert err.offset == 0 and "mtb3" in str(err) and "--any-magic" in str(err)
    assert str(err).startswith("x.mot: byte 0: ")
    motion = read_mot(data, any_magic=True)
    assert motion.magic == b"MOT\0" and motion.curves[0].values[0] == 1.0


@pytest.mark.parametrize("size", [0, 3, 7])
def test_truncated_header(size):
    err = error_of(header(9, 2)[:size])
    assert err.offset == 0 and "truncated header" in err.message


def test_record_count_running_past_the_file():
    data = header(9, 3) + single_record(0, 0, 1.0) + TERMINATOR[:4]  # the 2nd record is cut
    err = error_of(data)
    assert err.offset == 16 and "record count 3" in err.message


def test_data_offset_outside_the_file():
    data = header(9, 2) + record(0, 80, 1, 4096) + TERMINATOR
    err = error_of(data)
    assert err.offset == 12 and "outside the file" in err.message


@pytest.mark.parametrize("offset", [0, 7, 12, 23])
def test_data_offset_inside_header_or_records(offset):
    data = header(9, 2) + record(0, 80, 1, offset) + TERMINATOR + bytes(16)
    err = error_of(data)
    assert err.offset == 12 and "inside the header/records" in err.message


def test_truncated_key_data():
    data = full_file()[:-5]
    err = error_of(data)
    assert err.offset == 24 and "truncated" in err.message and "2 keys need 32 bytes" in err.message


def test_truncated_quantized_header():
    data = quantized_file()[:24 + 10]
    err = error_of(data)
    assert err.offset == 24 and "truncated" in err.message


def test_non_increasing_key_frames_full():
    keys = b"".join(struct.pack("<HHfff", f, 0xFFFF, 0, 0, 0) for f in (0, 5, 5))
    data = header(9, 2) + record(0, 80, 3, 24) + TERMINATOR + keys
    err = error_of(data)
    assert err.offset == 24 + 2 * 16 and "key 2 is at frame 5" in err.message


def test_zero_frame_delta_in_a_quantized_curve():
    data = bytearray(quantized_file())
    data[24 + 12 + 4] = 0  # key 1's delta: frame 0 again
    err = error_of(bytes(data))
    assert err.offset == 24 + 12 + 4 and "must increase" in err.message


@pytest.mark.parametrize("code", [16, 50, 80])
def test_an_animated_record_with_keyframe_count_zero_is_skipped_with_a_warning(code):
    # The 0-key record sits between two good ones; its offset points nowhere, which does not matter.
    data = (header(9, 4) + single_record(0, 0, 1.5) + record(0, code, 0, 0xFFFFFFFF) + single_record(1, 4, -2.0)
            + TERMINATOR)
    motion = read_mot(data)
    assert [(c.bone, c.code) for c in motion.curves] == [(0, 0), (1, 4)]
    assert motion.curves[1].values.tolist() == [-2.0]
    (warning,) = motion.warnings
    assert warning.startswith("byte 18: keyframe count 0") and "skipped" in warning
    err = error_of(data, strict=True)
    assert err.offset == 18 and "keyframe count 0" in err.message


def test_missing_terminator_warns_by_default_and_fails_when_strict():
    data = header(9, 1) + single_record(0, 0, 1.0)
    motion = read_mot(data)
    assert len(motion.curves) == 1
    assert any("byte 16" in w and "terminator" in w for w in motion.warnings)
    err = error_of(data, strict=True)
    assert err.offset == 16 and "terminator" in err.message


def test_early_terminator_ends_the_list_with_a_warning():
    data = header(9, 3) + TERMINATOR + single_record(0, 0, 1.0)
    motion = read_mot(data)
    assert motion.curves == [] and "record 0" in motion.warnings[0]
    # The header's third record is not in the file at all: still fine, the list ended before.
    assert read_mot(header(9, 3) + TERMINATOR).curves == []


def test_keys_past_the_last_frame_warn():
    motion = read_mot(full_file(frames=(0, 30)))
    assert any("past the last frame" in w for w in motion.warnings)


def test_an_unreadable_path_raises_oserror(tmp_path):
    with pytest.raises(OSError):
        read_mot(tmp_path / "missing.mot")


# --------------------------------------------------------------------------
# Writer


def random_curve(rng, bone, family, channel, n_keys, frame_span=200):
    frames = np.sort(rng.choice(np.arange(frame_span), size=n_keys, replace=False))
    if family == "quantized":
        frames = np.cumsum(rng.integers(1, 40, size=n_keys)) - 1
    values, t_in, t_out = (rng.normal(scale=s, size=n_keys) for s in (2.0, 0.5, 0.5))
    if family == "full":  # values a file could hold exactly
        values, t_in, t_out = (a.astype(np.float32).astype(np.float64) for a in (values, t_in, t_out))
    if family == "single":
        frames, values = [0], values[:1]
        t_in = t_out = None
    return Curve.make(bone, family, channel, frames, values, t_in, t_out)


@pytest.mark.parametrize("family", ["single", "quantized", "semi", "full"])
def test_round_trip_within_the_family_quantum(family):
    rng = np.random.default_rng(7)
    curves = [random_curve(rng, b, family, ch, n) for b, ch, n in [(-1, 0, 5), (2, 4, 1), (7, 8, 30)]]
    motion = Motion(frame_count=1200, loop=True, curves=curves)
    back = read_mot(write_mot(motion))
    assert (back.frame_count, back.loop, len(back.curves)) == (1200, True, 3)
    assert back.warnings == []
    for original, decoded in zip(curves, back.curves):
        assert (decoded.bone, decoded.code) == (original.bone, original.code)
        assert np.array_equal(decoded.frames, original.frames)
        q = quantum(original)
        for j, (a, b) in enumerate([(original.values, decoded.values), (original.tangent_in, decoded.tangent_in),
                                    (original.tangent_out, decoded.tangent_out)]):
            if family == "full":
                assert np.array_equal(a, b)
            elif family == "single":
                assert b[0] == pytest.approx(a[0], rel=1e-7) if j == 0 else True
            else:
                assert np.all(np.abs(a - b) <= q[j] * (1 + 1e-9) + 1e-12), (j, np.abs(a - b).max(), q[j])


def test_writer_aligns_blocks_and_writes_the_terminator():
    motion = Motion(30, False, [Curve.make(0, "full", 0, [0, 3], [1, 2]), Curve.make(0, "semi", 1, [0], [5])])
    data = write_mot(motion)
    assert data[:4] == b"mtb3" and data[6] == 3 and data[7] == 0
    assert data[8 + 16: 8 + 24] == TERMINATOR
    offsets = [struct.unpack_from("<I", data, 8 + 8 * i + 4)[0] for i in range(2)]
    assert all(o % 16 == 0 and o >= 32 for o in offsets)


def test_writer_refuses_what_the_format_cannot_hold():
    with pytest.raises(ValueError):
        write_mot(Motion(10, True, [Curve.make(0, "quantized", 0, [0, 300], [0, 1])]))  # delta > 255
    with pytest.raises(ValueError):
        write_mot(Motion(10, True, [Curve.make(0, "full", 0, [0, 0], [0, 1])]))
    with pytest.raises(ValueError):
        write_mot(Motion(10, True, [Curve.make(0, "single", 0, [0], [0])] * 255))


# --------------------------------------------------------------------------
# The add-on's layout: blocks packed after the terminator (write_mot(align=4))


def addon_layout_motion() -> Motion:
    """A single pose, then quantized, full and semi curves whose values the quantizers store exactly."""
    return Motion(40, True, [
        Curve.make(-1, "single", "position.y", [0], [0.75]),
        Curve.make(0, "quantized", "rotation.x", [0, 4, 10], [0.0, 0.0, 0.0]),      # base 0, step 0
        Curve.make(1, "full", "rotation.z", [0, 30], [0.5, -0.25], [1.0, 0.0], [0.0, 2.0]),
        Curve.make(2, "semi", "scale.x", [39], [1.5]),                               # base 1.5, step 0
    ])


def test_align_4_writes_the_addon_layout_byte_for_byte():
    # Records end at 8 + 5 × 8 = 48; the blocks follow in record order with no padding:
    # quantized 12 + 3 × 4 = 24 bytes at 48, full 2 × 16 = 32 at 72, semi 24 + 8 = 32 at 104.
    expected = (header(40, 5, loop=1)
                + single_record(-1, 1, 0.75)
                + record(0, 19, 3, 48)
                + record(1, 85, 2, 72)
                + record(2, 56, 1, 104)
                + TERMINATOR
                + struct.pack("<6H", 0, 0, 0, 0, 0, 0) + bytes([0, 0, 0, 0, 4, 0, 0, 0, 6, 0, 0, 0])
                + struct.pack("<HHfff", 0, 0xFFFF, 0.5, 1.0, 0.0) + struct.pack("<HHfff", 30, 0xFFFF, -0.25, 0.0, 2.0)
                + struct.pack("<6f", 1.5, 0.0, 0.0, 0.0, 0.0, 0.0) + struct.pack("<4H", 39, 0, 0, 0))
    assert len(expected) == 136
    assert write_mot(addon_layout_motion(), align=4) == expected


def test_default_alignment_stays_16_and_both_layouts_read_the_same():
    motion = addon_layout_motion()
    packed, padded = write_mot(motion, align=4), write_mot(motion)
    offsets = [struct.unpack_from("<I", padded, 8 + 8 * i + 4)[0] for i in (1, 2, 3)]
    assert offsets == [48, 80, 112] and len(padded) > len(packed)
    a, b = read_mot(packed), read_mot(padded)
    for ca, cb in zip(a.curves, b.curves):
        assert (ca.bone, ca.code) == (cb.bone, cb.code)
        assert all(np.array_equal(x, y) for x, y in zip((ca.frames, ca.values, ca.tangent_in, ca.tangent_out),
                                                        (cb.frames, cb.values, cb.tangent_in, cb.tangent_out)))


def test_readers_take_a_block_at_any_offset():
    # One stray byte after the terminator puts the full-precision block at the odd offset 25.
    keys = struct.pack("<HHfff", 0, 0xFFFF, 0.25, 0, 0)
    motion = read_mot(header(9, 2) + record(1, 80, 1, 25) + TERMINATOR + b"\xAA" + keys, strict=True)
    assert motion.curves[0].values.tolist() == [0.25]


@pytest.mark.parametrize("align", [0, -4, 2.5])
def test_align_must_be_a_positive_number_of_bytes(align):
    with pytest.raises(ValueError, match="align"):
        write_mot(addon_layout_motion(), align=align)


@pytest.mark.parametrize("name", ["wolf", "humanoid"])
def test_bundled_roots_rest_at_the_origin_so_both_root_readings_agree(name):
    """The add-on adds a root position curve to the root's rest position; we replace it.
    With the root at the origin and unscaled, unrotated, the two give the same pose."""
    from conftest import ROOT
    from preview.skeletons.loader import load_skeleton

    skeleton = load_skeleton(ROOT / "assets" / "skeletons" / f"{name}.json")
    (root,) = np.flatnonzero(skeleton.indices == -1)
    assert skeleton.parents[root] == -1
    assert np.array_equal(skeleton.rest[root], [0, 0, 0, 0, 0, 0, 1, 1, 1])


def test_cli_reports_a_skipped_0_key_record_as_a_warning_and_fails_on_it_when_strict(write_file):
    from conftest import assert_one_line_error, run_main

    path = write_file("empty.mot", header(9, 3) + record(0, 80, 0, 0) + single_record(1, 4, -2.0) + TERMINATOR)
    proc = run_main("info", path)
    assert proc.returncode == 0 and ", 1 curves" in proc.stdout.splitlines()[0]
    assert proc.stderr.splitlines() == [f"mot-preview: warning: {path}: byte 10: keyframe count 0 for a full curve "
                                        "(bone 0, code 80), expected at least 1; the record is skipped"]
    assert_one_line_error(run_main("info", path, "--strict"), "empty.mot", "byte 10", "keyframe count 0")
