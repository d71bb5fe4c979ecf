"""A glTF's limits (nodes, accessors and the other arrays, buffer bytes) are checked on its JSON before
anything is decoded: a small file of 200 000 trivial accessors is refused at once, naming the JSON path."""

from __future__ import annotations

import json
import struct

import pygltflib
import pytest

from preview.errors import SkeletonError
from preview.skeletons.loader import load_skeleton


def glb(document: dict) -> bytes:
    chunk = json.dumps(document).encode()
    chunk += b" " * (-len(chunk) % 4)
    return struct.pack("<4sII", b"glTF", 2, 12 + 8 + len(chunk)) + struct.pack("<I4s", len(chunk), b"JSON") + chunk


def two_nodes(**more) -> dict:
    return {"asset": {"version": "2.0"}, "nodes": [{"name": "root", "children": [1]}, {"name": "tip"}],
            "scenes": [{"nodes": [0]}], **more}


@pytest.fixture
def no_decoding(monkeypatch):
    def decode(*args, **kwargs):
        raise AssertionError("the document was decoded before its limits were checked")
    monkeypatch.setattr(pygltflib.GLTF2, "from_json", decode)
    monkeypatch.setattr(pygltflib.GLTF2, "load_from_bytes", decode)


@pytest.mark.parametrize("container", ["gltf", "glb"])
@pytest.mark.parametrize("document, where", [
    (two_nodes(accessors=[{"componentType": 5126, "count": 1, "type": "SCALAR"}] * 200_000), "$.accessors"),
    ({**two_nodes(), "nodes": [{"name": f"n{i}"} for i in range(70_001)]}, "$.nodes"),
    (two_nodes(buffers=[{"byteLength": 2**40}]), "$.buffers[0].byteLength"),
])
def test_a_glTF_past_its_limits_is_refused_before_decoding(tmp_path, no_decoding, container, document, where):
    path = tmp_path / f"rig.{container}"
    path.write_bytes(glb(document) if container == "glb" else json.dumps(document).encode())
    with pytest.raises(SkeletonError) as caught:
        load_skeleton(str(path))
    assert caught.value.where == where and caught.value.file == str(path), str(caught.value)


def test_a_glTF_within_its_limits_still_reads(tmp_path):
    path = tmp_path / "rig.glb"
    path.write_bytes(glb(two_nodes(buffers=[{"byteLength": 16}])))
    assert load_skeleton(str(path)).names == ["root", "tip"]
