"""A short GIF is drawn once and held (its palette chosen while the rest is drawn): the same file
as the streamed way, which draws the palette's frames twice."""

from __future__ import annotations

import pytest

from conftest import ROOT, run_main
from preview.cli.commands import render
from preview.render.stick import FigureRenderer

WOLF = ROOT / "assets/skeletons/wolf.json"


@pytest.mark.slow
@pytest.mark.parametrize("motion, extra", [("wolf_trot", []), ("wolf_pounce", ["--labels"])])
def test_held_and_streamed_gifs_are_the_same_bytes(tmp_path, monkeypatch, motion, extra):
    args = [ROOT / f"assets/motions/{motion}.mot", "--skeleton", WOLF, "--size", "64x48", *extra]
    drawn, draw = [], FigureRenderer._draw
    monkeypatch.setattr(FigureRenderer, "_draw", lambda self, frame: drawn.append(frame) or draw(self, frame))
    held = run_main(*args, "-o", tmp_path / "held.gif")
    held_frames = drawn[1:]                                   # after the renderer's own first frame
    monkeypatch.setattr(render, "HELD_BYTES", 0)
    drawn.clear()
    streamed = run_main(*args, "-o", tmp_path / "streamed.gif")
    assert sorted(held_frames) == list(range(len(held_frames)))          # each frame drawn once
    assert len(drawn[1:]) == len(held_frames) + 8                        # the palette's eight again
    assert held.returncode == streamed.returncode == 0, held.stderr + streamed.stderr
    assert (tmp_path / "held.gif").read_bytes() == (tmp_path / "streamed.gif").read_bytes()
    assert held.stderr.replace("held.gif", "X") == streamed.stderr.replace("streamed.gif", "X")


def test_a_writer_the_palette_thread_opened_goes_with_a_render_stopped_meanwhile(tmp_path, monkeypatch):
    """The thread that chooses a short GIF's palette opens its writer; a render stopped while it does
    drops what that writer has made, even a file made at its opening (here: its first frame added
    there), however the stop and the opening interleave: the signal comes from inside the opening."""
    import os
    import signal
    import time

    import numpy as np

    from preview import interrupt
    from preview.output import registry as write

    real = write.open_writer

    def opening(target, kind, **options):
        writer = real(target, kind, **options)
        writer.add(np.zeros((48, 64, 3), np.uint8))      # its temporary file is there now
        os.kill(os.getpid(), signal.SIGTERM)
        deadline = time.monotonic() + 60
        while not interrupt.raised() and time.monotonic() < deadline:
            time.sleep(0.001)                            # returns only once the render is stopping
        return writer

    monkeypatch.setattr(write, "open_writer", opening)
    proc = run_main(ROOT / "assets/motions/wolf_trot.mot", "--skeleton", WOLF, "--size", "64x48",
                    "-o", tmp_path / "out.gif")
    assert proc.returncode == 130 and proc.stderr.splitlines() == ["mot-preview: interrupted"], proc.stderr
    assert os.listdir(tmp_path) == []
