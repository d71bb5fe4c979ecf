"""Curve sampling: cubic Hermite per mot-format.md, held outside the keys."""

from __future__ import annotations

import numpy as np
import pytest

from preview.mot.motion import Curve, Motion
from preview.posing.sample import frame_times, hermite, sample_channels, sample_curve


def direct(t, p0, m1_0, p1, m0_1):
    """The spec's formula, written out for one t."""
    return ((2 * t**3 - 3 * t**2 + 1) * p0 + (t**3 - 2 * t**2 + t) * m1_0
            + (-2 * t**3 + 3 * t**2) * p1 + (t**3 - t**2) * m0_1)


CURVE = Curve.make(0, "full", "position.x", frames=[2, 10, 14], values=[1.0, 3.0, -1.0],
                   tangent_in=[9.0, -2.0, 4.0], tangent_out=[0.5, 6.0, 9.0])


@pytest.mark.parametrize("frame", [2.0, 3.25, 6.0, 9.999, 10.0, 11.5, 13.0])
def test_hermite_matches_the_direct_formula(frame):
    if frame <= 10:
        t, expected = (frame - 2) / 8, None
        expected = direct(t, 1.0, 0.5, 3.0, -2.0)  # m1 of key 0, m0 of key 1
    else:
        t = (frame - 10) / 4
        expected = direct(t, 3.0, 6.0, -1.0, 4.0)
    assert sample_curve(CURVE, frame) == pytest.approx(expected, abs=1e-12)


def test_hermite_hits_the_keys_and_uses_tangents_per_unit_t():
    assert sample_curve(CURVE, [2, 10, 14]).tolist() == [1.0, 3.0, -1.0]
    # Derivative at the start of a segment is m1 per unit t, i.e. m1 / span per frame.
    eps = 1e-6
    slope = (sample_curve(CURVE, 2 + eps) - sample_curve(CURVE, 2)) / eps
    assert slope == pytest.approx(0.5 / 8, rel=1e-4)


def test_values_are_held_before_the_first_and_after_the_last_key():
    assert sample_curve(CURVE, [-5, 0, 1.9]).tolist() == [1.0, 1.0, 1.0]
    assert sample_curve(CURVE, [14.1, 100]).tolist() == [-1.0, -1.0]


def test_single_pose_and_one_key_curves_are_constant():
    single = Curve.make(0, "single", "scale.y", [0], [1.5])
    one_key = Curve.make(0, "semi", "scale.y", [4], [2.5], [7.0], [7.0])
    assert sample_curve(single, [0, 3.5, 99]).tolist() == [1.5] * 3
    assert sample_curve(one_key, [0, 4, 99]).tolist() == [2.5] * 3


def test_vectorised_over_any_shape():
    frames = np.linspace(0, 16, 24).reshape(4, 6)
    out = hermite(CURVE.frames, CURVE.values, CURVE.tangent_in, CURVE.tangent_out, frames)
    assert out.shape == (4, 6)
    assert out[1, 2] == sample_curve(CURVE, frames[1, 2])


def test_sample_channels_skips_unknown_codes_and_keeps_order():
    unknown = Curve(0, 33, np.zeros(0, np.int64), np.zeros(0), np.zeros(0), np.zeros(0), keys=2)
    motion = Motion(20, True, [CURVE, unknown, Curve.make(-1, "single", "rotation.y", [0], [0.3])])
    ch = sample_channels(motion)
    assert ch.keys == [(0, 0), (-1, 4)]
    assert ch.values.shape == (20, 2) and ch.frames.tolist() == list(range(20))
    assert np.all(ch.values[:, 1] == 0.3)
    half = sample_channels(motion, [0.5, 1.5])
    assert half.values.shape == (2, 2)


def test_frame_times_default_is_every_frame_once():
    assert frame_times(5).tolist() == [0, 1, 2, 3, 4]
    assert frame_times(0).tolist() == [0]


def test_frame_times_range_fps_and_speed():
    assert frame_times(100, start=10, end=14).tolist() == [10, 11, 12, 13, 14]
    assert frame_times(7, fps=60).tolist() == [i / 2 for i in range(13)]  # resampled between frames
    assert frame_times(7, fps=15).tolist() == [0, 2, 4, 6]
    assert frame_times(9, speed=2).tolist() == [0, 2, 4, 6, 8]
    assert frame_times(9, speed=0.5, fps=15).tolist() == list(range(9))


@pytest.mark.parametrize("kwargs", [dict(start=5, end=2), dict(fps=0), dict(speed=-1), dict(fps=1e9),
                                    dict(start=float("nan"))])
def test_frame_times_refuses_bad_ranges(kwargs):
    with pytest.raises(ValueError):
        frame_times(30, **kwargs)
