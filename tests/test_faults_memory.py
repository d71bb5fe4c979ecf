"""Memory that stays flat: dump streams, posing goes in chunks, WebP/APNG and huge pictures are bounded up front."""

from __future__ import annotations

import csv
import io
import json
import tracemalloc

import numpy as np
import pytest

from conftest import ROOT, assert_one_line_error, run_main
from preview.mot.motion import Curve, Motion
from preview.mot.read import read_mot
from preview.mot.write import write_mot

WOLF = ROOT / "assets/skeletons/wolf.json"
MOTIONS = sorted((ROOT / "assets/motions").glob("*.mot"))


def old_json(motion, skeleton, compact):
    from preview.convert.dump import dump_document

    doc = dump_document(motion, skeleton, "m.mot")
    return json.dumps(doc, separators=(",", ":") if compact else None, indent=None if compact else 1)


def old_csv(motion, skeleton):
    from preview.convert.dump import dump_document, write_document_csv

    out = io.StringIO()
    write_document_csv(dump_document(motion, skeleton, "m.mot"), out)
    return out.getvalue()


def odd_motions():
    """No curves; a NaN; the bundled motions."""
    yield Motion(0, False, [])
    yield Motion(3, True, [])
    yield Motion(5, False, [Curve.make(-1, "full", "position.x", [0, 4], [0.0, float("nan")])])
    for path in MOTIONS:
        yield read_mot(path)


@pytest.mark.parametrize("compact", [False, True])
@pytest.mark.parametrize("with_skeleton", [False, True])
def test_streamed_dump_prints_exactly_what_the_document_does(compact, with_skeleton):
    from preview.convert.dump import write_json
    from preview.skeletons.loader import load_skeleton

    skeleton = load_skeleton(WOLF) if with_skeleton else None
    for motion in odd_motions():
        out = io.StringIO()
        write_json(motion, out, skeleton, source="m.mot", compact=compact)
        assert out.getvalue() == old_json(motion, skeleton, compact)


@pytest.mark.parametrize("with_skeleton", [False, True])
def test_streamed_csv_prints_exactly_what_the_document_does(with_skeleton, monkeypatch):
    from preview.convert import dump as dumpstream
    from preview.skeletons.loader import load_skeleton

    monkeypatch.setattr(dumpstream, "CSV_BLOCK", 7)     # several blocks, one cut short
    skeleton = load_skeleton(WOLF) if with_skeleton else None
    for motion in odd_motions():
        out = io.StringIO()
        dumpstream.write_csv(motion, out, skeleton, source="m.mot")
        assert out.getvalue() == old_csv(motion, skeleton)
        assert len(list(csv.reader(io.StringIO(out.getvalue())))) == max(motion.frame_count, 1) + 1


class Sink:
    """Counts what is written and keeps none of it."""

    def __init__(self):
        self.chars = 0

    def write(self, text):
        self.chars += len(text)


def claiming_file(curves: int, frames: int = 65_534) -> Motion:
    """Many 2-key curves spanning a long motion: tiny on disk, a value per frame each when dumped."""
    return read_mot_bytes(write_mot(Motion(frames, True, [
        Curve.make(i % 100, "full", ["position.x", "position.y", "position.z", "rotation.x", "rotation.y",
                                     "rotation.z", "scale.x", "scale.y", "scale.z"][i % 9], [0, frames - 1],
                   [0.0, 1.0]) for i in range(curves)])))


def read_mot_bytes(data: bytes) -> Motion:
    import tempfile

    with tempfile.NamedTemporaryFile(suffix=".mot") as fh:
        fh.write(data)
        fh.flush()
        return read_mot(fh.name)


@pytest.mark.slow
def test_dump_holds_one_channel_not_the_whole_document():
    from preview.convert.dump import write_json

    motion = claiming_file(48, 2048)
    sink = Sink()
    tracemalloc.start()
    try:
        write_json(motion, sink)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert sink.chars > 1_500_000
    # The document would hold 48 × 2048 Python floats in lists (32 bytes each: 3 MiB); one channel
    # is under 0.5 MiB (the peak grows with the frame count, not with the number of curves).
    assert peak < 2**20, peak


def test_posing_memory_does_not_grow_with_the_frame_count(monkeypatch):
    from preview.posing import posed as posing
    from preview.posing.posed import pose_motion
    from preview.skeletons.schema import parse_skeleton
    from support.chains import chain

    skeleton = parse_skeleton(chain(128))
    # Chunks of 128 frames (of 128 bones), pinned here whatever the default: both lengths are
    # several chunks long and posing them takes a second, not ten.
    monkeypatch.setattr(posing, "STREAM_CHUNK_JOINTS", 2**14)
    peaks = []
    for frames in (256, 2048):
        motion = Motion(frames, True, [Curve.make(b, "full", "rotation.z", [0, frames - 1], [0.0, 1.0])
                                       for b in range(0, 127, 8)])
        tracemalloc.start()
        try:
            positions = pose_motion(motion, skeleton, warn=None)
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        peaks.append(peak - positions.nbytes)
    # Beyond the (F, B, 3) result: the chunk's pose and matrices (about 7 MiB), the same for both
    # lengths. All frames at once would need (F, B, 4, 4) twice over: 64 MiB at 2048 frames.
    assert peaks[1] < 1.5 * peaks[0] + 8 * 2**20, peaks


def test_an_apng_that_would_hold_too_much_is_refused_before_rendering(tmp_path):
    from preview.output.writer import MAX_BUFFERED_BYTES

    name, frames = "a.apng", 350
    motion = tmp_path / "m.mot"
    motion.write_bytes(write_mot(Motion(frames, True, [Curve.make(-1, "full", "rotation.y", [0, frames - 1],
                                                                  [0.0, 1.0])])))
    # 350 frames of 1024² at 8 bytes a pixel held is 2.7 GiB
    assert frames * 1024 * 1024 * 8 > MAX_BUFFERED_BYTES
    proc = run_main(motion, "--skeleton", WOLF, "-o", tmp_path / name, "--size", "1024x1024", "-q")
    assert_one_line_error(proc, name, "GiB", "fewer frames")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.mot"]


def test_the_gif_palette_is_chosen_from_small_samples():
    from preview.cli.common import palette_sample

    row = np.zeros((8192, 3), np.uint8)
    row[4096:] = (213, 94, 0)
    frame = np.broadcast_to(row, (8192, 8192, 3))     # an 8192² frame's values without its 200 MB
    sample = palette_sample(frame)
    assert sample.shape[0] * sample.shape[1] <= 2**18
    assert {tuple(c) for c in sample.reshape(-1, 3)} == {(0, 0, 0), (213, 94, 0)}
    small = np.zeros((64, 64, 3), np.uint8)
    assert palette_sample(small).shape == (64, 64, 3)


# ----------------------------------------------------------------------- golden sets, frame by frame


@pytest.mark.slow
def test_a_golden_json_listing_frames_that_are_not_there_is_refused_before_rendering(tmp_path, monkeypatch):
    """200 000 frames listed in a small golden.json: refused at once, naming the first missing file."""
    import json

    from conftest import ROOT, assert_one_line_error, run_main
    from preview.render import motion as pipeline

    wolf, idle = ROOT / "assets/skeletons/wolf.json", ROOT / "assets/motions/wolf_idle.mot"
    golden = tmp_path / "golden"
    assert run_main("check", idle, "--skeleton", wolf, "--golden", golden, "--update", "--size", "16x16",
                    "--frames", "0,1").returncode == 0
    meta = json.loads((golden / "golden.json").read_text())
    meta["frames"] += [{"time": 0.0, "file": f"frame_{i:06d}.png"} for i in range(2, 200_000)]
    (golden / "golden.json").write_text(json.dumps(meta))

    def render(*args, **kwargs):
        raise AssertionError("rendered before the golden set was checked")
    monkeypatch.setattr(pipeline, "render_motion", render)
    proc = run_main("check", idle, "--skeleton", wolf, "--golden", golden, "--report", tmp_path / "report")
    assert_one_line_error(proc, "frame_000002.png", "$.frames[2].file")


def test_frames_are_compared_one_at_a_time():
    """compare_sequences takes iterables and reads one expected and one actual frame per step, so a
    check holds two frames however long its golden set is."""
    from preview.checks.compare import compare_sequences

    order = []

    def frames(kind):
        for i in range(4):
            order.append(f"{kind}{i}")
            yield np.full((8, 8, 3), i, np.uint8)

    comparison = compare_sequences(frames("e"), frames("a"))
    assert comparison.passed and len(comparison.frames) == 4
    assert order == ["e0", "a0", "e1", "a1", "e2", "a2", "e3", "a3"]


def test_a_count_mismatch_is_still_found_with_iterables():
    from preview.checks.compare import compare_sequences

    comparison = compare_sequences(iter([np.zeros((8, 8, 3), np.uint8)] * 3), iter([np.zeros((8, 8, 3), np.uint8)] * 2))
    assert not comparison.passed and comparison.problem == "expected 3 frames, got 2"


def test_a_model_posed_into_more_skin_matrices_than_the_limit_is_refused_up_front(tmp_path, monkeypatch):
    """--model: frames × the model's joints skin matrices (128 bytes each) are counted before any is
    made, and the refusal names the limit (65 535 frames of a 256-joint model took 3.2 GB)."""
    from conftest import ROOT, assert_one_line_error, run_main
    from preview.posing import posed as posing
    from preview.posing import skin

    creature = ROOT / "assets/game/creature.md"
    monkeypatch.setattr(posing, "MAX_SKIN_MATRICES", 50)

    def made(*args, **kwargs):
        raise AssertionError("skin matrices made before the limit was checked")
    monkeypatch.setattr(skin, "posed_skin_matrices", made)
    proc = run_main(ROOT / "assets/motions/wolf_idle.mot", "--model", creature, "-o", tmp_path / "a.gif",
                    "--size", "16x16")
    assert_one_line_error(proc, "skin matrices", "more than the 50")
    assert not (tmp_path / "a.gif").exists()


def test_running_out_of_memory_is_one_line_not_a_traceback(tmp_path, monkeypatch):
    """Under an address-space cap (ulimit -v) numpy's allocation fails with a MemoryError subclass."""
    from conftest import ROOT, assert_one_line_error, run_main
    from preview.render import motion as pipeline

    def pose(*args, **kwargs):
        raise MemoryError("Unable to allocate 3.20 GiB for an array with shape (65535, 256, 4, 4)")
    monkeypatch.setattr(pipeline, "pose_model", pose)
    out = tmp_path / "a.gif"
    proc = run_main(ROOT / "assets/motions/wolf_idle.mot", "--model", ROOT / "assets/game/creature.md", "-o", out,
                    "--size", "16x16")
    assert_one_line_error(proc, "out of memory", "3.20 GiB")
    assert not out.exists()
