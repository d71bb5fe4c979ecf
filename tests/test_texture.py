"""``--texture INDEX=IMAGE``: the image read with Pillow (DDS included), on the meshes whose header names that
texture index, in the glTF export; bad specs and images are one line and no output."""

from __future__ import annotations

import io

import numpy as np
import pygltflib
import pytest
from PIL import Image

from conftest import ROOT, assert_one_line_error, run_main
from preview.errors import TextureError
from preview.model.texture import parse_texture_spec, read_texture

GAME = ROOT / "assets" / "game"
MOTION = f"{GAME}/creature.dat:MOT_1"


def pattern(alpha: bool = False) -> np.ndarray:
    y, x = np.mgrid[0:32, 0:16]
    channels = [x * 16, y * 8, ((x // 4 + y // 4) % 2) * 255] + ([255 - y * 8] if alpha else [])
    return np.stack(channels, axis=-1).astype(np.uint8)


def export(tmp_path, *textures):
    out = tmp_path / "creature.glb"
    args = [a for t in textures for a in ("--texture", t)]
    return run_main("export", MOTION, "--model", GAME / "creature.dat", *args, "-o", out), out


def test_a_texture_spec_is_an_index_and_an_image():
    assert parse_texture_spec("0=skin.dds") == (0, "skin.dds")
    assert parse_texture_spec("12=a=b.png") == (12, "a=b.png")            # the first '=' splits
    for bad in ("skin.dds", "=skin.dds", "0=", "-1=x.png", "a=x.png", "1.5=x.png"):
        with pytest.raises(TextureError, match="INDEX=IMAGE"):
            parse_texture_spec(bad)


@pytest.mark.parametrize("fmt, options", [("PNG", {}), ("TGA", {}), ("DDS", {}), ("DDS", {"pixel_format": "DXT1"})])
def test_images_pillow_reads_come_in_as_rgba_top_row_first(tmp_path, fmt, options):
    path = tmp_path / f"t.{fmt.lower()}"
    Image.fromarray(pattern()).save(path, format=fmt, **options)
    image = read_texture(str(path))
    assert image.shape == (32, 16, 4) and image.dtype == np.uint8 and (image[..., 3] == 255).all()
    # DXT1 keeps two colours per 4 x 4 block, interpolated: the pattern's colours to within a few steps.
    np.testing.assert_allclose(image[..., :3], pattern(), atol=0 if not options else 40)
    assert image[0, -1, 0] > 200 and image[-1, 0, 1] > 200       # red on the right, green at the bottom


def test_an_export_embeds_the_image_on_the_material_of_its_index(tmp_path):
    skin = tmp_path / "skin.png"
    Image.fromarray(pattern(alpha=True)).save(skin)
    proc, out = export(tmp_path, f"0={skin}")
    assert proc.returncode == 0 and "warning" not in proc.stderr, proc.stderr
    gltf = pygltflib.GLTF2().load(str(out))
    by_name = {m.name: m for m in gltf.materials}
    assert by_name["texture 1"].pbrMetallicRoughness.baseColorTexture is None
    info = by_name["texture 0"].pbrMetallicRoughness.baseColorTexture
    (image,) = gltf.images
    assert gltf.textures[info.index].source == 0 and image.mimeType == "image/png"
    view = gltf.bufferViews[image.bufferView]
    png = gltf.binary_blob()[view.byteOffset:view.byteOffset + view.byteLength]
    np.testing.assert_array_equal(np.asarray(Image.open(io.BytesIO(png))), pattern(alpha=True))
    textured = [p for p in gltf.meshes[0].primitives if p.material == list(by_name).index("texture 0")]
    assert len(textured) == 1 and textured[0].attributes.TEXCOORD_0 is not None


def test_without_textures_the_export_has_no_images(tmp_path):
    proc, out = export(tmp_path)
    assert proc.returncode == 0, proc.stderr
    gltf = pygltflib.GLTF2().load(str(out))
    assert not gltf.images and not gltf.textures
    assert all(m.pbrMetallicRoughness.baseColorTexture is None for m in gltf.materials)


def test_an_index_no_mesh_uses_is_a_warning_naming_the_indices_used(tmp_path):
    skin = tmp_path / "skin.png"
    Image.fromarray(pattern()).save(skin)
    proc, out = export(tmp_path, f"7={skin}")
    assert proc.returncode == 0 and out.exists()
    assert f"{skin}: no mesh of the model uses texture index 7 (they use 0, 1)" in proc.stderr


def test_bad_textures_are_one_line_and_nothing_is_written(tmp_path):
    text = tmp_path / "notes.txt"
    text.write_text("not an image")
    skin = tmp_path / "skin.png"
    Image.fromarray(pattern()).save(skin)
    cases = [((f"0={text}",), [str(text), "not an image Pillow can read"]),
             ((f"0={tmp_path / 'missing.png'}",), ["missing.png", "cannot read"]),
             (("zero=skin.png",), ["--texture", "INDEX=IMAGE"]),
             ((f"0={skin}", f"0={skin}"), ["index 0 is given twice"])]
    for textures, needles in cases:
        proc, out = export(tmp_path, *textures)
        assert_one_line_error(proc, *needles)
        assert not out.exists()
    proc = run_main("export", MOTION, "--skeleton", ROOT / "assets" / "skeletons" / "wolf.json",
                    "--texture", f"0={skin}", "-o", tmp_path / "x.glb")
    assert_one_line_error(proc, "--texture", "--model")
