"""The WebP writer's last step, on files built by hand from the WebP Container Specification: the last
frame's duration is set so that the animation ends on the exact timeline. And the ffmpeg writers
(WebP, MP4) when ffmpeg cannot start."""

from __future__ import annotations

import struct

import pytest

from preview.errors import OutputError
from preview.output.webp import end_last_frame_at


def chunk(fourcc: bytes, payload: bytes) -> bytes:
    """FourCC, u32 little-endian payload size, payload, a pad byte when the size is odd."""
    return fourcc + struct.pack("<I", len(payload)) + payload + b"\0" * (len(payload) % 2)


def anmf(duration: int, data: bytes) -> bytes:
    """An ANMF chunk: X, Y, width − 1, height − 1, duration (24-bit little-endian each), flags, frame data."""
    fields = b"".join(v.to_bytes(3, "little") for v in (0, 0, 63, 47, duration))
    return chunk(b"ANMF", fields + b"\x02" + chunk(b"VP8L", data))


def riff(*chunks: bytes) -> bytes:
    body = b"WEBP" + b"".join(chunks)
    return b"RIFF" + struct.pack("<I", len(body)) + body


def durations(data: bytes) -> list[int]:
    out, at = [], 12
    while at < len(data):
        fourcc, size = struct.unpack_from("<4sI", data, at)
        if fourcc == b"ANMF":
            out.append(int.from_bytes(data[at + 8 + 12:at + 8 + 15], "little"))
        at += 8 + size + size % 2
    return out


HEADER = (chunk(b"VP8X", bytes([0x12, 0, 0, 0]) + (63).to_bytes(3, "little") + (47).to_bytes(3, "little")),
          chunk(b"ANIM", bytes(4) + struct.pack("<H", 0)))


def test_the_last_frame_ends_at_the_given_time_and_the_others_keep_theirs(tmp_path):
    path = tmp_path / "a.webp"
    # Frame data of odd sizes: the pad bytes must be stepped over.
    path.write_bytes(riff(*HEADER, anmf(42, b"abc"), anmf(41, b"defgh"), anmf(83, b"i"), anmf(41, b"jk")))
    before = path.stat().st_size
    end_last_frame_at(str(path), 292, "a.webp")          # 7 frames at 24 fps end at round(7000 / 24)
    assert durations(path.read_bytes()) == [42, 41, 83, 292 - 166]
    assert path.stat().st_size == before


def test_a_still_image_is_left_alone(tmp_path):
    path = tmp_path / "a.webp"
    data = riff(chunk(b"VP8L", b"\x2f" + bytes(9)))
    path.write_bytes(data)
    end_last_frame_at(str(path), 33, "a.webp")
    assert path.read_bytes() == data


@pytest.mark.parametrize("data, end, needle", [
    (b"GIF89a" + bytes(20), 33, "no WebP RIFF header"),
    (riff(*HEADER, anmf(42, b"ab"), anmf(41, b"c")), 30, "the last WebP frame would last -12 ms"),
])
def test_a_file_not_laid_out_so_is_an_error_naming_the_output(tmp_path, data, end, needle):
    path = tmp_path / "a.webp"
    path.write_bytes(data)
    with pytest.raises(OutputError, match=needle) as caught:
        end_last_frame_at(str(path), end, "out.webp")
    assert caught.value.file == "out.webp"
    assert path.read_bytes() == data


@pytest.mark.parametrize("kind, name", [("webp", "a.webp"), ("mp4", "a.mp4")])
def test_an_ffmpeg_that_cannot_start_is_one_error_naming_the_output_and_leaves_nothing(tmp_path, monkeypatch,
                                                                                       kind, name):
    """imageio-ffmpeg raises RuntimeError when it finds no ffmpeg binary; both ffmpeg kinds say so."""
    import numpy as np

    from preview.output import ffmpeg
    from preview.output.registry import open_writer, write_frames

    def missing(*args, **kwargs):
        raise RuntimeError("No ffmpeg exe could be found. Install ffmpeg on your system.")

    monkeypatch.setattr(ffmpeg, "encoder", missing)
    target = tmp_path / name
    with pytest.raises(OutputError, match="cannot start ffmpeg: No ffmpeg exe could be found") as caught:
        write_frames([np.zeros((16, 16, 3), np.uint8)] * 3, open_writer(str(target), kind, fps=30, loop=True))
    assert caught.value.file == str(target)
    assert list(tmp_path.iterdir()) == []
