"""Texture images for a model's meshes: ``--texture INDEX=IMAGE``, read with Pillow.

    "INDEX=IMAGE" ──parse_texture_spec──▶ (index, path) ──read_texture──▶ (H, W, 4) uint8 RGBA, display colours

A mesh header names a texture by index (``ModelMesh.texture``); the game's textures live in
their own files, so the images are the user's to give. Any image Pillow reads is taken (PNG,
JPEG, TGA, BMP, DDS with its BC1–BC7 blocks, …), its first frame, converted to RGBA; rows run
from the top, as the UVs' origin is the top-left corner.
"""

from __future__ import annotations

import numpy as np

from preview.errors import TextureError
from preview.files.bounded import read_bounded

#: The largest texture file read (bytes): an uncompressed 8192 x 8192 RGBA image and its header.
MAX_TEXTURE_BYTES = 8192 * 8192 * 4 + (1 << 20)
#: The largest side of a texture taken (pixels): GL implementations guarantee at least this much
#: (llvmpipe takes 16384), and a game texture is far smaller.
MAX_TEXTURE_SIDE = 8192


def parse_texture_spec(spec: str) -> tuple[int, str]:
    """``"INDEX=IMAGE"`` as ``(index, path)``; :class:`TextureError` naming the spec otherwise."""
    index, sep, path = spec.partition("=")
    if not sep or not path or not index.strip().isdigit():
        raise TextureError(f"--texture {spec!r}: expected INDEX=IMAGE, a texture index (0, 1, …) and an image file")
    return int(index), path


def read_texture(path: str) -> np.ndarray:
    """The image at ``path`` as (H, W, 4) uint8 RGBA (display colours, first row the top).

    Raises :class:`TextureError` naming the file for anything Pillow cannot read, or an image
    with a side over :data:`MAX_TEXTURE_SIDE`.
    """
    import io

    from PIL import Image, UnidentifiedImageError

    data = read_bounded(path, MAX_TEXTURE_BYTES, TextureError,
                        lambda: f"over {MAX_TEXTURE_BYTES >> 20} MiB: too big for a texture image")
    try:
        with Image.open(io.BytesIO(data)) as image:
            if max(image.size) > MAX_TEXTURE_SIDE or min(image.size) < 1:
                raise TextureError(f"a {image.size[0]}x{image.size[1]} image; textures are taken up to "
                                   f"{MAX_TEXTURE_SIDE} pixels a side", file=path)
            image.load()
            return np.asarray(image.convert("RGBA"), dtype=np.uint8).copy()
    except UnidentifiedImageError:
        raise TextureError("not an image Pillow can read", file=path) from None
    except (OSError, ValueError, SyntaxError, Image.DecompressionBombError) as exc:
        raise TextureError(f"a broken image: {exc}", file=path) from None


def load_textures(specs, meshes, warn=None) -> dict[int, np.ndarray]:
    """The images of ``specs`` (``"INDEX=IMAGE"`` each) by texture index, read, for ``meshes`` (the model's
    :class:`~preview.model.read.ModelMesh` list). ``warn`` hears of an image no mesh will show: an index no mesh
    header names, a mesh naming it that has no UVs. :class:`TextureError` for a bad spec, an index given
    twice, or an image that cannot be read."""
    out: dict[int, np.ndarray] = {}
    for spec in specs:
        index, path = parse_texture_spec(spec)
        if index in out:
            raise TextureError(f"--texture {spec!r}: texture index {index} is given twice")
        out[index] = read_texture(path)
        users = [m for m in meshes if m.texture == index]
        if warn is not None and not users:
            named = sorted({m.texture for m in meshes})
            warn(f"{path}: no mesh of the model uses texture index {index} (they use {', '.join(map(str, named))}); "
                 "the image is not shown")
        elif warn is not None and any(m.uvs is None for m in users):
            warn(f"{path}: {sum(m.uvs is None for m in users)} of the {len(users)} meshes using texture index "
                 f"{index} have no UVs; they keep their vertex colours")
    return out
