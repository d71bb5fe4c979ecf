"""The follow camera smooths over time, not over a count of frames: the same walk at 30 and at 60
output frames a second gets the same camera path."""

import numpy as np
import pytest

from preview.view.follow import CATCH_UP_WINDOW, FOLLOW_WINDOW, frames_at
from preview.view.options import RenderOptions
from preview.view.plan import plan_view
from support.synthetic import walker


def test_windows_keep_their_length_in_time():
    assert frames_at(FOLLOW_WINDOW, 30) == FOLLOW_WINDOW == 31
    assert frames_at(FOLLOW_WINDOW, 60) == 61 and frames_at(FOLLOW_WINDOW, 15) == 17
    assert frames_at(CATCH_UP_WINDOW, 60) == 21 and frames_at(CATCH_UP_WINDOW, 1) == 1


@pytest.mark.parametrize("azimuth", [0.0, 90.0])
def test_the_same_walk_at_twice_the_rate_gets_the_same_camera(azimuth):
    slow, parents, colors = walker(150, 21, fps=30.0)      # 5 s
    fast, _, _ = walker(300, 21, fps=60.0)                  # the same 5 s, twice as many frames
    assert np.allclose(fast[::2], slow, atol=1e-9)
    common = dict(azimuth=azimuth, follow=True, size=(160, 160))
    at30 = plan_view(slow, parents, colors, None, RenderOptions(frame_rate=30, **common)).poses
    at60 = plan_view(fast, parents, colors, None, RenderOptions(frame_rate=60, **common)).poses
    counted = plan_view(fast, parents, colors, None, RenderOptions(frame_rate=30, **common)).poses
    # Away from the ends (where a window is cut short), within a few millimetres; smoothing over
    # half the time (the window counted in frames) moves the camera several times as much.
    inner = slice(20, 130)
    same = np.abs(at60[::2, :3, 3] - at30[:, :3, 3])[inner].max()
    half = np.abs(counted[::2, :3, 3] - at30[:, :3, 3])[inner].max()
    assert same < 0.005 and half > 3 * same
