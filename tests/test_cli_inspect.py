"""`mot-preview info` and `dump` through a subprocess, and the one-line error path."""

from __future__ import annotations

import csv
import io
import json
import math
import os
import random
import struct

import pytest

from conftest import ROOT, TERMINATOR, assert_one_line_error, header, record, run_cli, run_main, single_record


def pghalf(value: float) -> int:
    """Encode an exactly representable normal value (tests use simple ones)."""
    if value == 0:
        return 0
    sign = 0x8000 if value < 0 else 0
    e = math.floor(math.log2(abs(value)))
    m = round((abs(value) / 2.0 ** e - 1) * 512)
    return sign | ((e + 47) << 9) | m


def pghalf_value(bits: int) -> float:
    s, e, m = bits >> 15, (bits >> 9) & 63, bits & 511
    mag = 2.0 ** -46 * m / 512 if e == 0 else 2.0 ** (e - 47) * (1 + m / 512)
    return -mag if s else mag


def build_random_file(rng: random.Random):
    """A file with curves of all four families, packed with struct, plus its keys in plain Python.

    Returns (bytes, frame_count, [(bone, code, family, [(frame, p, m0, m1)])]).
    """
    frame_count = rng.randint(20, 90)
    curves, blocks = [], []
    n = 8
    records = 1 + n
    offset = 8 + 8 * records
    for i in range(n):
        family = ("single", "quantized", "semi", "full")[i % 4]
        bone, channel = rng.randint(-1, 20), rng.randint(0, 8)
        if family == "single":
            value = struct.unpack("<f", struct.pack("<f", rng.uniform(-3, 3)))[0]
            curves.append((bone, channel, family, [(0, value, 0.0, 0.0)], single_record(bone, channel, value)))
            continue
        k = rng.randint(1, 8)
        frames = sorted(rng.sample(range(frame_count + 5), k))
        if family == "quantized":
            base = pghalf(rng.choice([-2.0, -1.0, -0.5, 0.0, 0.25]))
            params = [base, pghalf(rng.choice([0.015625, 0.03125, 0.0625]))] * 3
            qs = [[rng.randint(0, 255) for _ in range(3)] for _ in frames]
            block = struct.pack("<6H", *params)
            prev = 0
            for f, q in zip(frames, qs):
                block += bytes([f - prev, *q])
                prev = f
            vals = [pghalf_value(b) for b in params]
            keys = [(f, *(vals[2 * j] + vals[2 * j + 1] * q[j] for j in range(3))) for f, q in zip(frames, qs)]
            code = 16 + channel
        elif family == "semi":
            params = [struct.unpack("<f", struct.pack("<f", x))[0] for x in
                      (rng.uniform(-2, 0), rng.uniform(1e-5, 1e-4), rng.uniform(-1, 0), 1e-5, -0.5, 2e-5)]
            qs = [[rng.randint(0, 65535) for _ in range(3)] for _ in frames]
            block = struct.pack("<6f", *params) + b"".join(struct.pack("<4H", f, *q) for f, q in zip(frames, qs))
            keys = [(f, *(params[2 * j] + params[2 * j + 1] * q[j] for j in range(3))) for f, q in zip(frames, qs)]
            code = 50 + channel
        else:
            trip = [[struct.unpack("<f", struct.pack("<f", rng.uniform(-4, 4)))[0] for _ in range(3)] for _ in frames]
            block = b"".join(struct.pack("<HHfff", f, 0xFFFF, *t) for f, t in zip(frames, trip))
            keys = [(f, *t) for f, t in zip(frames, trip)]
            code = 80 + channel
        curves.append((bone, code, family, keys, record(bone, code, len(frames), offset)))
        blocks.append(block)
        offset += len(block)
    data = header(frame_count, records, loop=rng.randint(0, 1))
    data += b"".join(c[4] for c in curves) + TERMINATOR + b"".join(blocks)
    return data, frame_count, [(b, code, fam, keys) for b, code, fam, keys, _ in curves]


def evaluate(keys, frame: float) -> float:
    """Scalar Hermite straight from the spec, holding outside the keys."""
    if frame <= keys[0][0]:
        return keys[0][1]
    if frame >= keys[-1][0]:
        return keys[-1][1]
    for (f0, p0, _, m1), (f1, p1, m0, _) in zip(keys, keys[1:]):
        if f0 <= frame <= f1:
            t = (frame - f0) / (f1 - f0)
            return ((2 * t**3 - 3 * t**2 + 1) * p0 + (t**3 - 2 * t**2 + t) * m1
                    + (-2 * t**3 + 3 * t**2) * p1 + (t**3 - t**2) * m0)
    raise AssertionError("unreachable")


@pytest.mark.parametrize("seed", range(6))
def test_dump_matches_an_independent_evaluation(tmp_path, seed):
    data, frame_count, curves = build_random_file(random.Random(seed))
    path = tmp_path / "r.mot"
    path.write_bytes(data)
    proc = run_main("dump", path)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["frame_count"] == frame_count and doc["fps"] == 30
    assert len(doc["channels"]) == len(curves)
    for ch, (bone, code, family, keys) in zip(doc["channels"], curves):
        assert (ch["bone"], ch["code"], ch["family"]) == (bone, code, family)
        expected = [evaluate(keys, f) for f in range(frame_count)]
        scale = max(max(expected) - min(expected), 1e-3)
        assert len(ch["values"]) == frame_count
        for got, want in zip(ch["values"], expected):
            assert abs(got - want) <= 1e-5 * scale, (family, got, want)


def sample_file(write_file):
    keys = b"".join(struct.pack("<HHfff", f, 0xFFFF, v, 0, 0) for f, v in ((0, 0.0), (9, 0.9)))
    data = (header(10, 4) + record(-1, 80, 2, 40) + single_record(2, 4, 0.5) + record(0, 33, 2, 0)
            + TERMINATOR + keys)
    return write_file("walk.mot", data)


def test_info_prints_header_and_curve_table(write_file):
    path = sample_file(write_file)
    proc = run_cli("info", path)                 # the one real process for `info`
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert "10 frames" in lines[0] and "loops" in lines[0] and "3 curves" in lines[0] and "1 with unknown" in lines[0]
    assert lines[1].split() == ["bone", "code", "family", "channel", "keys", "frames", "values"]
    assert lines[2].split()[:6] == ["-1", "80", "full", "position.x", "2", "0–9"]
    assert "0 … 0.9" in lines[2]
    assert lines[3].split()[:5] == ["2", "4", "single", "rotation.y", "1"]
    assert lines[4].split()[:3] == ["0", "33", "unknown"]


def test_info_json(write_file):
    proc = run_main("info", "--json", sample_file(write_file))
    doc = json.loads(proc.stdout)
    assert (doc["frame_count"], doc["loop"], doc["magic"]) == (10, True, "mtb3")
    full, single, unknown = doc["curves"]
    assert full == {"bone": -1, "code": 80, "family": "full", "channel": "position.x", "keys": 2,
                    "first_frame": 0, "last_frame": 9, "min": 0.0, "max": pytest.approx(0.9), "offset": 40}
    assert single["channel"] == "rotation.y" and unknown["family"] == "unknown"


def test_dump_shape_and_unknown(write_file):
    doc = json.loads(run_main("dump", sample_file(write_file)).stdout)
    assert set(doc) == {"frame_count", "loop", "fps", "channels", "unknown"}
    assert doc["unknown"] == [{"bone": 0, "code": 33, "keys": 2}]
    x = doc["channels"][0]
    assert set(x) == {"bone", "channel", "family", "code", "values"}
    assert x["values"][0] == 0.0 and x["values"][9] == pytest.approx(0.9, abs=1e-7)
    assert doc["channels"][1]["values"] == [0.5] * 10


def test_dump_csv_has_a_row_per_frame(write_file):
    proc = run_main("dump", "--csv", sample_file(write_file))
    rows = list(csv.reader(io.StringIO(proc.stdout)))
    assert rows[0] == ["frame", "bone-1.position.x", "bone2.rotation.y"]
    assert len(rows) == 11 and rows[10][0] == "9"
    assert float(rows[10][1]) == pytest.approx(0.9, abs=1e-7) and float(rows[5][2]) == 0.5


def test_warnings_go_to_stderr_and_data_to_stdout(write_file):
    path = write_file("noterm.mot", header(3, 1) + single_record(0, 0, 1.0))
    proc = run_cli("dump", path)                 # the one real process for `dump`
    assert proc.returncode == 0
    assert json.loads(proc.stdout)["channels"][0]["values"] == [1.0, 1.0, 1.0]
    assert "warning" in proc.stderr and "terminator" in proc.stderr


@pytest.mark.parametrize("command", ["info", "dump"])
def test_errors_are_one_line_with_exit_status_2(write_file, tmp_path, command):
    bad = write_file("bad.mot", header(9, 2, magic=b"XXXX") + TERMINATOR * 2)
    assert_one_line_error(run_main(command, bad), "bad.mot: byte 0:", "expected magic")
    assert_one_line_error(run_main(command, tmp_path / "nope.mot"), "nope.mot", "No such file")
    assert_one_line_error(run_main(command, tmp_path), "Is a directory")
    cut = write_file("cut.mot", header(9, 2) + record(0, 80, 1, 24) + TERMINATOR + bytes(5))
    assert_one_line_error(run_main(command, cut), "cut.mot: byte 24:", "truncated")


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads files regardless of their mode")
def test_permission_error_is_one_line(write_file):
    path = sample_file(write_file)
    path.chmod(0)
    assert_one_line_error(run_main("info", path), "Permission denied")


def test_strict_turns_warnings_into_errors(write_file):
    path = write_file("noterm.mot", header(3, 1) + single_record(0, 0, 1.0))
    assert_one_line_error(run_main("info", "--strict", path), "byte 16", "terminator")


def test_permission_error_path_in_process(write_file, monkeypatch, capsys):
    # Root can read any file, so simulate the refusal where the file is opened.
    import preview.mot
    from preview.cli.main import main

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied", str(args[0]))

    monkeypatch.setattr(preview.mot.read, "open", refuse, raising=False)
    assert main(["info", str(sample_file(write_file))]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "walk.mot: cannot read: Permission denied" in err[0]


def test_info_and_dump_do_not_load_the_renderer(write_file):
    # Start-up time of the inspecting commands: no GL, pyrender, trimesh, scikit-image or scipy, although
    # the parser they build takes its defaults from preview.render, preview.checks.compare and preview.convert.encode.
    path = sample_file(write_file)
    code = ("import sys; from preview.cli.main import main; main(['info', sys.argv[1]]); main(['dump', sys.argv[1]]);"
            "heavy = sorted({m.split('.')[0] for m in sys.modules} & {'pyrender', 'trimesh', 'OpenGL', 'skimage',"
            " 'PIL', 'imageio', 'jsonschema', 'scipy'}); print('HEAVY', heavy, file=sys.stderr)")
    import subprocess
    import sys
    proc = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True,
                          cwd=str(ROOT))
    assert proc.returncode == 0, proc.stderr
    assert "HEAVY []" in proc.stderr
