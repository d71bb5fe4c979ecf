"""Image comparison: figures, tolerance, mismatches, diff pictures and reports."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from PIL import Image

from preview.checks.compare import (
    BOX_COLOR,
    compare_images,
    compare_sequences,
    diff_image,
    verdict_lines,
    write_report,
)


def picture(shift=0, colour=(213, 94, 0)):
    f = np.full((64, 64, 3), 245, np.uint8)
    f[20:40, 10 + shift:30 + shift] = colour
    return f


def test_identical_pictures_pass_with_perfect_figures():
    r = compare_images(picture(), picture())
    assert r.passed and r.share == 0 and r.max_diff == 0 and r.ssim == pytest.approx(1.0)


def test_small_drift_within_tolerance_passes():
    rng = np.random.default_rng(0)
    drift = np.clip(picture().astype(int) + rng.integers(-3, 4, size=(64, 64, 3)), 0, 255).astype(np.uint8)
    r = compare_images(picture(), drift)
    assert r.passed and r.max_diff == 3 and r.share == 0


def test_moved_shape_fails_with_the_share_of_changed_pixels():
    r = compare_images(picture(), picture(shift=2))
    assert not r.passed
    assert r.changed_pixels == 2 * 20 * 2  # two 2-pixel-wide columns of 20 rows changed
    assert r.share == pytest.approx(80 / 64 ** 2) and r.max_diff == 245


def test_colour_change_fails():
    assert not compare_images(picture(), picture(colour=(0, 114, 178))).passed


def test_tolerance_and_share_are_options():
    assert compare_images(picture(), picture(shift=2), max_share=0.05, min_ssim=0.5).passed
    assert not compare_images(picture(), picture() + 1, tolerance=0).passed


def test_count_and_size_mismatches_fail_without_raising():
    c = compare_sequences([picture()] * 3, [picture()] * 2)
    assert not c.passed and "expected 3 frames, got 2" in c.problem
    small = np.zeros((32, 64, 3), np.uint8)
    c = compare_sequences([picture()], [small])
    assert not c.passed and "64×64" in c.problem and "64×32" in c.problem


def test_diff_image_marks_changed_pixels_magenta():
    d = diff_image(picture(), picture(shift=2))
    assert tuple(d[30, 11]) == (255, 0, 255)  # the square's left edge moved away
    assert tuple(d[5, 5]) != (255, 0, 255)  # unchanged background


def test_the_changed_pixels_are_boxed_on_the_diff_and_in_the_result():
    expected = np.full((40, 60, 3), 200, np.uint8)
    actual = expected.copy()
    actual[10:14, 30:35] = 0                                   # a small change in one place
    result = compare_images(expected, actual)
    assert result.box == [30, 10, 35, 14]
    d = diff_image(expected, actual)
    assert tuple(d[9, 29]) == tuple(d[14, 35]) == BOX_COLOR     # the box's corners, one pixel outside
    assert tuple(d[12, 32]) == (255, 0, 255) and tuple(d[5, 5]) != BOX_COLOR
    assert compare_images(expected, expected).box is None
    assert "within x 30..34, y 10..13" in verdict_lines(compare_sequences([expected], [actual]))[0]
    actual[30:32, 5:9] = 0                                     # and a second place, far from the first (a shadow)
    result = compare_images(expected, actual)
    assert result.box == [5, 10, 35, 32] and result.boxes == [[30, 10, 35, 14], [5, 30, 9, 32]]
    assert tuple(diff_image(expected, actual)[29, 4]) == BOX_COLOR
    assert "in 2 places: x 30..34, y 10..13; x 5..8, y 30..31" in \
        verdict_lines(compare_sequences([expected], [actual]))[0]


def test_report_writes_expected_actual_diff_and_summaries(tmp_path):
    expected = [picture(), picture(), picture()]
    actual = [picture(), picture(shift=3), picture()]
    c = compare_sequences(expected, actual)
    assert not c.passed and [f.index for f in c.failed] == [1]
    summary = write_report(c, expected, actual, str(tmp_path / "rep"), labels=["0", "15", "30"])
    names = sorted(os.listdir(tmp_path / "rep"))
    assert names == ["frame_15_actual.png", "frame_15_diff.png", "frame_15_expected.png", "summary.json",
                     "summary.txt"]
    assert np.array_equal(np.asarray(Image.open(tmp_path / "rep" / "frame_15_actual.png")), actual[1])
    on_disk = json.loads((tmp_path / "rep" / "summary.json").read_text())
    assert on_disk == summary and on_disk["frames_failed"] == 1 and on_disk["passed"] is False
    text = (tmp_path / "rep" / "summary.txt").read_text()
    assert "FAIL frame 15" in text and "MISMATCH: 2/3" in text
