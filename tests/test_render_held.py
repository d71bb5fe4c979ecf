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
