"""The streaming GIF stores each frame's changed rectangle only, read back from the file's own image
descriptors (parsed here from the GIF89a layout, not through Pillow), and decodes to every frame."""

import struct

import numpy as np

from preview.output.gif import GifWriter
from support.images import read_gif


def image_rectangles(data: bytes) -> list[tuple[int, int, int, int]]:
    """(left, top, width, height) of every image descriptor, walking the blocks of a GIF89a file."""
    assert data[:6] == b"GIF89a"
    flags = data[10]
    at = 13 + (3 * 2 ** ((flags & 7) + 1) if flags & 0x80 else 0)     # screen descriptor, global table
    rectangles = []

    def skip_sub_blocks(at):
        while data[at]:
            at += 1 + data[at]
        return at + 1

    while data[at] != 0x3B:                                           # the trailer
        if data[at] == 0x21:                                          # an extension: label, sub-blocks
            at = skip_sub_blocks(at + 2)
        else:
            assert data[at] == 0x2C, at
            rectangles.append(struct.unpack("<4H", data[at + 1:at + 9]))
            local = data[at + 9]
            at += 10 + (3 * 2 ** ((local & 7) + 1) if local & 0x80 else 0)
            at = skip_sub_blocks(at + 1)                              # LZW minimum code size, data
    return rectangles


def test_each_frame_stores_the_rectangle_that_changed(tmp_path):
    frames = [np.full((40, 60, 3), 200, np.uint8) for _ in range(4)]
    frames[1][5:9, 10:20] = (20, 40, 200)          # a bar appears
    frames[2][5:9, 10:20] = (20, 40, 200)
    frames[2][30, 59] = (250, 10, 10)              # one pixel changes at the far corner
    frames[3][:] = frames[2]                       # nothing changes
    target = tmp_path / "a.gif"
    writer = GifWriter(str(target), 30, True, frames[1:3])
    for frame in frames:
        writer.add(frame)
    writer.commit()
    assert image_rectangles(target.read_bytes()) == [(0, 0, 60, 40), (10, 5, 10, 4), (59, 30, 1, 1), (0, 0, 1, 1)]
    decoded, _, _ = read_gif(target)
    assert all(np.array_equal(d, f) for d, f in zip(decoded, frames)) and len(decoded) == 4


def test_a_reused_input_array_is_not_the_previous_frame(tmp_path):
    """The writer keeps its own copy of the last frame: a caller may draw the next one in place."""
    target = tmp_path / "a.gif"
    frame = np.full((16, 16, 3), 100, np.uint8)
    writer = GifWriter(str(target), 30, True, [frame, np.full((16, 16, 3), 30, np.uint8)])
    writer.add(frame)
    frame[4:8, 4:8] = 30
    writer.add(frame)
    writer.commit()
    assert image_rectangles(target.read_bytes())[1] == (4, 4, 4, 4)
