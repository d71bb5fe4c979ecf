"""Pictures for the writer tests, and animations read back.

    n ──moving_square──▶ frames (H, W, 3) uint8       frames ──failing──▶ a stream that raises Boom midway
    .gif / .webp / .png / .mp4 ──read_gif / gif_info / read_animation / read_video──▶ frames, delays, loop
"""

from __future__ import annotations

import imageio_ffmpeg
import numpy as np
from PIL import Image


def moving_square(n=12, size=(40, 64)):
    frames = []
    for i in range(n):
        f = np.full((*size, 3), 240, np.uint8)
        f[10:20, 2 + 3 * i:12 + 3 * i] = (213, 94, 0)
        f[25:30, 5:60] = (0, 114, 178)
        frames.append(f)
    return frames


def read_gif(path):
    with Image.open(path) as im:
        frames, delays = [], []
        for i in range(im.n_frames):
            im.seek(i)
            delays.append(im.info["duration"])
            frames.append(np.asarray(im.convert("RGB")))
        return frames, delays, im.info.get("loop")


class Boom(Exception):
    pass


def failing(frames, after):
    for i, f in enumerate(frames):
        if i == after:
            raise Boom
        yield f


def gif_info(path):
    with Image.open(path) as im:
        delays = []
        for i in range(im.n_frames):
            im.seek(i)
            delays.append(im.info["duration"])
        return im.n_frames, im.size, delays, im.info.get("loop")


def read_video(path):
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    w, h = meta["size"]
    frames = [np.frombuffer(b, np.uint8).reshape(h, w, 3) for b in reader]
    return meta, frames


def read_animation(path):
    with Image.open(path) as im:
        frames, durations = [], []
        for i in range(getattr(im, "n_frames", 1)):
            im.seek(i)
            frames.append(np.asarray(im.convert("RGB")))   # WebP sets the frame's duration once it is loaded
            durations.append(im.info.get("duration"))
        return frames, durations, im.info.get("loop"), im.format
