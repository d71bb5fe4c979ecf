"""The MP4 writer asks x264 for superfast's analysis with veryfast's rate control (the macroblock tree
over a 10-frame lookahead), as the file's own x264 settings record (the SEI message libx264 writes
into every stream)."""

import re

import numpy as np

from preview.output.mp4 import Mp4Writer


def test_the_stream_is_encoded_with_superfast_analysis_and_the_macroblock_tree(tmp_path):
    target = tmp_path / "a.mp4"
    writer = Mp4Writer(str(target), 30)
    for i in range(6):
        writer.add(np.full((32, 48, 3), 40 * i, np.uint8))
    writer.commit()
    settings = re.search(rb"x264 - core .*? options: ([^\0]*)", target.read_bytes()).group(1).decode().split()
    # superfast: diamond search, subpixel refinement 1 (veryfast: hex and 2; medium: hex and 7) ...
    assert "me=dia" in settings and "subme=1" in settings
    # ... with veryfast's rate control: the macroblock tree, 10 frames ahead (superfast: neither).
    assert "mbtree=1" in settings and "rc_lookahead=10" in settings
    assert "crf=18.0" in settings
