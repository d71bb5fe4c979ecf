"""The MP4 writer asks x264 for its "veryfast" preset (half the CPU of the default), as the file's own
x264 settings record (the SEI message libx264 writes into every stream)."""

import re

import numpy as np

from preview.output.mp4 import Mp4Writer


def test_the_stream_is_encoded_with_the_veryfast_preset(tmp_path):
    target = tmp_path / "a.mp4"
    writer = Mp4Writer(str(target), 30)
    for i in range(6):
        writer.add(np.full((32, 48, 3), 40 * i, np.uint8))
    writer.commit()
    settings = re.search(rb"x264 - core .*? options: ([^\0]*)", target.read_bytes()).group(1).decode()
    # x264's veryfast: subpixel refinement 2, lookahead 10 (medium: 7 and 40).
    assert "subme=2" in settings.split() and "rc_lookahead=10" in settings.split()
