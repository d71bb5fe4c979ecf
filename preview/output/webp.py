"""Write frames as an animated WebP through ffmpeg's libwebp_anim encoder, streamed from a pipe.

    pixels (H, W, 3) uint8, one frame at a time ──WebpWriter (ffmpeg, libwebp, lossless)──▶ .webp

The frames go down ffmpeg's pipe as they come (:class:`preview.output.ffmpeg.FfmpegWriter`):
nothing is held here, and libwebp's animation encoder keeps the frames it has
compressed and a canvas or two, so memory grows by the compressed file's
size (9 MB for 600 frames of 480 × 480), not by the raw frames the way a
whole animation handed to Pillow at the end did (807 MB). Both go through libwebp's WebPAnimEncoder, lossless.
"""

from __future__ import annotations

import struct

from preview.errors import OutputError
from preview.output.ffmpeg import FfmpegWriter


class WebpWriter(FfmpegWriter):
    """Animated WebP, lossless (flat figure colours stay exact), through ffmpeg's libwebp_anim.

    Loops forever when ``loop``, else plays once. Frame times are kept on the
    exact timeline in whole milliseconds (33, 34, 33 ms at 30 fps): the
    encoder's time base is one millisecond, into which ffmpeg rounds each
    frame's time (at ffmpeg's default time base of one frame, libwebp_anim
    truncates: 33, 33, 34). ffmpeg does not tell libwebp when the last frame
    ends, and libwebp gives it the average duration of the others, rounded
    down (at 24 fps 41 ms where the timeline has 42): :meth:`finish` sets it
    in the file (:func:`end_last_frame_at`). A frame
    identical to the one before is merged into it, its time added (libwebp),
    so a reader may count fewer frames than were written, over the same time.
    ``method`` 0 is libwebp's fastest (its ``-compression_level``): for flat
    figures the file is 1% larger than at the default 4, for a fraction of
    the time. ``quality`` is, for lossless frames, libwebp's effort too (how
    far back it looks for repeated pixels), not a loss: at 0 the decoded
    frames are the same bit for bit as at 50, the file 1.4% larger (9.38
    against 9.25 MB for the benchmark's 600 frames of 480 × 480) and ffmpeg
    took 1.49 against 1.61 CPU s (medians of 6 alternated whole commands).
    """

    kind, extension, suffix = "webp", ".webp", ".webp"
    loops = True
    #: libwebp's effort for lossless frames (``-quality``) and its method (``-compression_level``).
    quality, method = 0, 0

    def ffmpeg_options(self) -> dict:
        return {"codec": "libwebp_anim", "pix_fmt_out": "bgra",
                "output_params": ["-lossless", "1", "-quality", str(self.quality), "-compression_level",
                                  str(self.method), "-loop", "0" if self.loop else "1", "-enc_time_base", "1/1000",
                                  "-f", "webp"]}

    def finish(self, path: str) -> None:
        end_last_frame_at(path, round(self.count * 1000 / self.fps), self.target)


def end_last_frame_at(path: str, end_ms: int, target: str) -> None:
    """Set the duration of an animated WebP's last frame so that it ends ``end_ms`` after the start.

    WebP Container Specification: a RIFF file, ``RIFF`` u32 size ``WEBP``, then
    chunks of a FourCC, a u32 little-endian payload size and the payload (padded
    to even). Each frame is an ``ANMF`` chunk whose payload starts with X, Y,
    width − 1, height − 1 and the duration in milliseconds, 24-bit
    little-endian each (the duration at payload bytes 12–14). A still image
    (one frame) has no ANMF chunk: nothing to set. ``target``: the output's
    name, for an error about a file that is not laid out so.
    """
    with open(path, "r+b") as fh:
        head = fh.read(12)
        if len(head) != 12 or head[:4] != b"RIFF" or head[8:] != b"WEBP":
            raise OutputError("ffmpeg wrote no WebP RIFF header", file=target)
        total = 8 + struct.unpack_from("<I", head, 4)[0]
        at, start, last = 12, 0, None       # last: (offset of its duration, its start in ms)
        while at + 8 <= total:
            fh.seek(at)
            fourcc, size = struct.unpack("<4sI", fh.read(8))
            if fourcc == b"ANMF":
                if last is not None:
                    start += _duration(fh, last[0])
                last = (at + 8 + 12, start)
            at += 8 + size + size % 2
        if last is None:
            return
        duration = end_ms - last[1]
        if not 0 < duration < 2**24:
            raise OutputError(f"the last WebP frame would last {duration} ms", file=target)
        fh.seek(last[0])
        fh.write(duration.to_bytes(3, "little"))


def _duration(fh, offset: int) -> int:
    fh.seek(offset)
    return int.from_bytes(fh.read(3), "little")
