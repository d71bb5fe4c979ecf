"""glTF rigs shaped like the ones other tools write, built from the specification with pygltflib.

    pygltflib nodes + skins ──two_skin_rig──▶ GLTF2 (save it as .glb / .gltf)
"""

from __future__ import annotations

import pygltflib


def two_skin_rig() -> pygltflib.GLTF2:
    """Two characters, each with its own skin, side by side in one scene."""
    n = pygltflib.Node
    nodes = [
        n(name="Scene", children=[1, 4]),
        n(name="hero_root", children=[2], translation=[-1, 0, 0]),
        n(name="hero_spine", children=[3], translation=[0, 1, 0]),
        n(name="hero_head", translation=[0, 0.5, 0]),
        n(name="Pet", children=[5], translation=[2, 0, 0], scale=[0.5, 0.5, 0.5]),
        n(name="pet_root", children=[6], translation=[0, 0.4, 0]),
        n(name="pet_tail", translation=[0, 0, -0.6]),
    ]
    return pygltflib.GLTF2(nodes=nodes, scenes=[pygltflib.Scene(nodes=[0])], scene=0,
                           skins=[pygltflib.Skin(name="hero", joints=[1, 2, 3]),
                                  pygltflib.Skin(name="pet", joints=[5, 6])])
