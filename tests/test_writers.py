"""The Writer contract and the kind → class table: every output kind checks the same things the same way."""

from __future__ import annotations

import os

import numpy as np
import pytest
from PIL import Image

from conftest import ROOT, assert_one_line_error, run_main
from preview.errors import OutputError
from preview.output import registry as write
from preview.output import writer as writer_contract
from preview.output.gif import gif_delays_cs
from preview.output.registry import (
    WRITERS,
    check_output_fits,
    check_output_path,
    open_writer,
    output_kind,
    write_frames,
)
from preview.output.writer import Writer
from support.images import Boom, failing, moving_square, read_gif

WOLF = ROOT / "assets/skeletons/wolf.json"
TROT = ROOT / "assets/motions/wolf_trot.mot"

#: A target for each kind in a fresh directory.
TARGETS = {"gif": "a.gif", "png-dir": "frames", "png-pattern": "f_%04d.png", "png": "still.png", "apng": "a.png",
           "webp": "a.webp", "mp4": "a.mp4", "sheet": "sheet.png"}


def frames(n=3, size=(24, 32)):
    out = []
    for i in range(n):
        f = np.full((*size, 3), 230, np.uint8)
        f[4:10, 2 + 2 * i:8 + 2 * i] = (213, 94, 0)
        out.append(f)
    return out


def writer(kind, tmp_path, n=3):
    return open_writer(str(tmp_path / TARGETS[kind]), kind, fps=30, loop=True, palette_frames=frames(1),
                       labels=[f"frame {i}" for i in range(n)])


def test_the_table_holds_every_kind_and_the_format_choices_and_extensions_are_as_before():
    assert sorted(WRITERS) == sorted(TARGETS)
    assert all(issubclass(cls, Writer) and cls.kind == kind for kind, cls in WRITERS.items())
    assert write.FORMATS == {"gif": ".gif", "png-dir": "", "png-pattern": "_%04d.png", "png": ".png",
                             "apng": ".png", "webp": ".webp", "mp4": ".mp4"}
    assert [k for k, c in WRITERS.items() if c.loops] == ["gif", "apng", "webp"]
    assert [k for k, c in WRITERS.items() if c.palette_samples] == ["gif"]


@pytest.mark.parametrize("kind", sorted(TARGETS))
def test_an_output_without_frames_is_refused_and_leaves_nothing(tmp_path, kind):
    with pytest.raises(OutputError, match="no frames to write") as caught:
        write_frames([], writer(kind, tmp_path))
    assert caught.value.file == str(tmp_path / TARGETS[kind])
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("kind", sorted(set(TARGETS) - {"png"}))        # a still picture takes one frame
def test_a_frame_of_another_size_is_refused_and_leaves_nothing(tmp_path, kind):
    two = frames(1) + frames(1, size=(24, 30))
    with pytest.raises(OutputError, match="frame 1 is 30×24, the first was 32×24"):
        write_frames(two, writer(kind, tmp_path))
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("kind", sorted(TARGETS))
def test_used_as_a_context_manager_it_commits_or_aborts(tmp_path, kind):
    n = 1 if kind == "png" else 2
    with writer(kind, tmp_path, n) as w:
        for frame in frames(n):
            w.add(frame)
    written = ["f_0000.png", "f_0001.png"] if kind == "png-pattern" else [TARGETS[kind]]
    assert sorted(os.listdir(tmp_path)) == written and w.count == n
    assert not [p for _, _, names in os.walk(tmp_path) for p in names if p.endswith(".part")]
    other = tmp_path / "other"
    other.mkdir()
    with pytest.raises(KeyboardInterrupt):
        with open_writer(str(other / TARGETS[kind]), kind, fps=30, loop=True, palette_frames=frames(1),
                         labels=["a", "b"]) as w:
            w.add(frames(1)[0])
            raise KeyboardInterrupt
    assert os.listdir(other) == []


def test_more_frames_than_a_kind_holds(tmp_path):
    with pytest.raises(OutputError, match="one .png holds one frame"):
        write_frames(frames(2), writer("png", tmp_path))
    with pytest.raises(OutputError, match="more frames than the 2 captions"):
        write_frames(frames(3), writer("sheet", tmp_path, 2))
    assert os.listdir(tmp_path) == []
    with pytest.raises(OutputError, match="one .png holds one frame"):
        check_output_fits("png", 32, 24, 2, "still.png")       # before rendering
    check_output_fits("png", 32, 24, 1, "still.png")


def test_summaries():
    gif = write.GifWriter("a.gif", 30, True, frames(1))
    gif.count, gif.size = 25, (480, 480)
    assert gif.summary(30, True) == "25 frames, 480×480, 0.83 s, loops"
    mp4 = write.Mp4Writer("a.mp4", 30)
    mp4.count, mp4.size = 30, (64, 48)
    assert mp4.summary(30, True) == "30 frames, 64×48, 1.00 s"
    sheet = write.SheetWriter("s.png", ["a"] * 9)
    sheet.count, sheet.size = 9, (240, 240)
    assert sheet.summary(30, True) == "9 frames of 240×240 in a 3×3 grid"


def test_an_odd_size_is_noted_only_for_mp4():
    assert "65×64 is padded to 66×64" in WRITERS["mp4"].note(65, 64)
    assert WRITERS["mp4"].note(64, 64) is None
    assert all(cls.note(65, 63) is None for kind, cls in WRITERS.items() if kind != "mp4")


def test_a_huge_contact_sheet_is_refused_before_rendering(tmp_path):
    # 16 tiles of 8192²: a 32 800 × 32 900 picture, 4 GiB as a Pillow image.
    assert WRITERS["sheet"].held_bytes(8192, 8192, 16) > writer_contract.MAX_BUFFERED_BYTES
    proc = run_main(TROT, "--skeleton", WOLF, "-o", tmp_path / "s.png", "--sheet", "16", "--size", "8192x8192",
                    "-q")
    assert_one_line_error(proc, "s.png", "contact sheet of 16 tiles of 8192×8192", "GiB", "--sheet")
    assert os.listdir(tmp_path) == []


MEASURE = """
import sys
import numpy as np
from preview.output.registry import open_writer, WRITERS

kind, size, n, target = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]


def status(key):
    return next(int(line.split()[1]) * 1024 for line in open("/proc/self/status") if line.startswith(key))


frames = []
for i in range(n):
    f = np.full((size, size, 3), 235, np.uint8)
    f[size // 2:] = (200, 200, 190)
    f[size // 8:size // 4, size // 8 + 4 * i:size // 4 + 4 * i] = (213, 94, 0)
    frames.append(f)
writer = open_writer(target, kind, fps=30, loop=True, labels=[str(i) for i in range(n)])
base = status("VmRSS")
open("/proc/self/clear_refs", "w").write("5")      # the high-water mark starts again from here
for f in frames:
    writer.add(f)
writer.commit()
print(status("VmHWM") - base, WRITERS[kind].held_bytes(size, size, n))
"""


def measure(tmp_path, kind: str, name: str, frames: int) -> tuple[int, int]:
    """(the writer's real peak above its start, what its kind counts as held), for ``frames`` frames of 1024²."""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", MEASURE, kind, "1024", str(frames), str(tmp_path / name)],
                          capture_output=True, text=True, cwd=ROOT)
    if proc.returncode != 0 and "clear_refs" in proc.stderr:
        pytest.skip(f"this kernel does not reset the high-water mark: {proc.stderr.strip().splitlines()[-1]}")
    assert proc.returncode == 0, proc.stderr
    real, counted = map(int, proc.stdout.split())
    return real, counted


@pytest.mark.parametrize("kind, name", [("apng", "a.png"), ("sheet", "s.png")])
def test_what_the_held_kinds_count_covers_what_they_really_hold(tmp_path, kind, name):
    real, counted = measure(tmp_path, kind, name, 4)
    # Counted up front must cover the real peak (the frames held and the encoder's working
    # memory), and not by so much that reasonable outputs are refused.
    assert 0.5 * counted < real <= counted, (real / 2**20, counted / 2**20)


@pytest.mark.slow
def test_the_streamed_webp_holds_no_more_for_more_frames(tmp_path):
    """Its frames go down ffmpeg's pipe: 16 frames of 1024² cost the writer what 4 do (give or take
    a frame of 3 MiB), and however long a WebP is, it is not refused for memory."""
    (real_4, counted_4), (real_16, counted_16) = (measure(tmp_path, "webp", f"{n}.webp", n) for n in (4, 16))
    assert counted_4 == counted_16 == 0
    assert real_16 < real_4 + 2 * 1024 * 1024 * 3, (real_4 / 2**20, real_16 / 2**20)
    write.check_output_fits("webp", 4096, 4096, 100_000, "long.webp")       # does not raise


class Collect(Writer):
    """Keeps the frames' first pixels, writes nothing."""

    kind = "collect"

    def __init__(self):
        self.target, self.seen = "collected", []

    def _add(self, frame):
        self.seen.append(int(frame[0, 0, 0]))

    def _commit(self):
        pass


@pytest.mark.parametrize("queue_bytes, depth", [(None, 4), (2 * 24 * 32 * 3, 2), (100, 1)])
def test_at_most_queue_bytes_of_frames_wait_for_the_encoder_but_at_least_one(monkeypatch, queue_bytes, depth):
    import queue

    if queue_bytes is not None:
        monkeypatch.setattr(write, "QUEUE_BYTES", queue_bytes)
    made, real = [], queue.Queue
    monkeypatch.setattr(write.queue, "Queue", lambda maxsize=0: made.append(maxsize) or real(maxsize))
    shots = [np.full((24, 32, 3), i, np.uint8) for i in range(7)]
    writer = Collect()
    assert write_frames(shots, writer) == 7 and writer.seen == list(range(7))     # in order, all of them
    assert made == [depth]


# ----------------------------------------------------------------------------
# Frame writers: GIF timing, loop flag, palette, PNG sequences, and outputs that are never half-written.


def test_delays_average_a_thirtieth_of_a_second():
    delays = gif_delays_cs(30, 30)
    assert sorted(set(delays)) == [3, 4] and sum(delays) == 100
    assert gif_delays_cs(3, 30) in ([3, 3, 4], [3, 4, 3], [4, 3, 3])
    assert gif_delays_cs(4, 10) == [10, 10, 10, 10]
    assert min(gif_delays_cs(10, 200)) == 2  # never below what browsers honour


def test_gif_frames_delays_and_loop(tmp_path):
    frames = moving_square()
    path = str(tmp_path / "a.gif")
    write_frames(frames, open_writer(path, "gif", fps=30, loop=True, palette_frames=frames[::4]))
    back, delays, loop = read_gif(path)
    assert len(back) == len(frames) and loop == 0
    assert sum(delays) / len(delays) == pytest.approx(1000 / 30, abs=0.5) and set(delays) <= {30, 40}
    for original, decoded in zip(frames, back):  # flat colours survive the palette exactly
        assert np.array_equal(original, decoded)


def test_gif_that_plays_once_has_no_loop_extension(tmp_path):
    path = str(tmp_path / "once.gif")
    frames = moving_square(3)
    write_frames(frames, open_writer(path, "gif", fps=30, loop=False, palette_frames=frames))
    _, _, loop = read_gif(path)
    assert loop is None
    assert b"NETSCAPE2.0" not in open(path, "rb").read()


def test_identical_frames_keep_their_time(tmp_path):
    path = str(tmp_path / "still.gif")
    frames = [moving_square(1)[0]] * 6
    write_frames(frames, open_writer(path, "gif", fps=30, loop=True, palette_frames=frames[:1]))
    back, delays, _ = read_gif(path)
    assert len(back) == 6 and sum(delays) == 200


def test_png_directory_and_pattern(tmp_path):
    frames = moving_square(5)
    out = tmp_path / "frames"
    write_frames(frames, open_writer(str(out), "png-dir", fps=30, loop=False))
    assert sorted(os.listdir(out)) == [f"frame_{i:04d}.png" for i in range(5)]
    assert np.array_equal(np.asarray(Image.open(out / "frame_0003.png")), frames[3])
    pattern = str(tmp_path / "f_%03d.png")
    write_frames(frames[:2], open_writer(pattern, "png-pattern", fps=30, loop=False))
    assert (tmp_path / "f_000.png").exists() and (tmp_path / "f_001.png").exists()


@pytest.mark.parametrize("kind, name", [("gif", "out.gif"), ("png-dir", "frames"), ("png-pattern", "f_%02d.png")])
def test_failure_midway_leaves_earlier_output_and_no_temporary_file(tmp_path, kind, name):
    target = str(tmp_path / name)
    frames = moving_square(6)
    write_frames(frames[:3], open_writer(target, kind, fps=30, loop=True, palette_frames=frames))
    before = {p: open(os.path.join(r, p), "rb").read() for r, _, fs in os.walk(tmp_path) for p in fs}
    with pytest.raises(Boom):
        write_frames(failing(frames[::-1], 4), open_writer(target, kind, fps=30, loop=True, palette_frames=frames))
    after = {p: open(os.path.join(r, p), "rb").read() for r, _, fs in os.walk(tmp_path) for p in fs}
    assert after == before  # same files, same bytes, no *.part left


def test_output_kinds():
    assert output_kind("a.GIF") == "gif"
    assert output_kind("x/out_%04d.png") == "png-pattern"
    assert output_kind("still.png") == "png"
    assert output_kind("frames/") == "png-dir"
    assert output_kind("a.gif", "png-dir") == "png-dir"
    with pytest.raises(OutputError, match="extension"):
        output_kind("a.bmpx")


def test_output_path_checks(tmp_path):
    with pytest.raises(OutputError, match="does not exist"):
        check_output_path(str(tmp_path / "missing" / "a.gif"), "gif")
    with pytest.raises(OutputError, match="is a directory"):
        check_output_path(str(tmp_path), "gif")
    motion = tmp_path / "in.gif"
    motion.write_bytes(b"x")
    with pytest.raises(OutputError, match="input"):
        check_output_path(str(motion), "gif", inputs=[str(motion)])
    check_output_path(str(tmp_path / "new.gif"), "gif", inputs=[str(motion)])
    check_output_path(str(tmp_path / "newdir"), "png-dir")


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_unwritable_directory(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    with pytest.raises(OutputError, match="permission"):
        check_output_path(str(locked / "a.gif"), "gif")


def test_unwritable_directory_in_process(tmp_path, monkeypatch):
    # As root every directory is writable; simulate what access() says for an ordinary user.
    monkeypatch.setattr(os, "access", lambda path, mode: False)
    with pytest.raises(OutputError, match="permission denied"):
        check_output_path(str(tmp_path / "a.gif"), "gif")


def test_output_file_mode_follows_the_umask(tmp_path):
    path = str(tmp_path / "m.gif")
    frames = moving_square(2)
    old = os.umask(0o022)
    try:
        write_frames(frames, open_writer(path, "gif", fps=30, loop=True, palette_frames=frames))
    finally:
        os.umask(old)
    assert os.stat(path).st_mode & 0o777 == 0o644
