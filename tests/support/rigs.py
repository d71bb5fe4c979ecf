"""glTF rigs shaped like the ones other tools write, built from the specification with pygltflib.

    pygltflib nodes + skins ──two_skin_rig, mixamo_rig, sheared_rig──▶ GLTF2 (save it as .glb / .gltf)
"""

from __future__ import annotations

import math

import pygltflib


def quat_axis(axis: str, degrees: float) -> list[float]:
    half = math.radians(degrees) / 2
    v = [0.0, 0.0, 0.0]
    v["xyz".index(axis)] = math.sin(half)
    return v + [math.cos(half)]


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


def mixamo_rig() -> pygltflib.GLTF2:
    """An ``Armature`` node (−90° about X, scale 0.01) above a Z-up rig in centimetres, as Mixamo exports."""
    n = pygltflib.Node
    nodes = [
        n(name="Armature", children=[1, 6], rotation=quat_axis("x", -90), scale=[0.01, 0.01, 0.01]),  # 0
        n(name="mixamorig:Hips", children=[2, 4], translation=[0, 0, 100]),                           # 1
        n(name="mixamorig:Spine", children=[3], translation=[0, 0, 20], rotation=quat_axis("x", 10)),  # 2
        n(name="mixamorig:Head", translation=[0, 1, 40]),                                              # 3
        n(name="mixamorig:LeftUpLeg", children=[5], translation=[10, 0, -5]),                        # 4
        n(name="mixamorig:LeftLeg", translation=[0, -2, -45], rotation=quat_axis("y", 20)),          # 5
        n(name="Body", mesh=0, skin=0),                                                                # 6
    ]
    return pygltflib.GLTF2(nodes=nodes, scenes=[pygltflib.Scene(nodes=[0])], scene=0,
                           skins=[pygltflib.Skin(name="Armature", joints=[1, 2, 3, 4, 5])])


def sheared_rig() -> pygltflib.GLTF2:
    """Non-uniform and negative scale above a rotated root joint: the placement is a sheared matrix."""
    n = pygltflib.Node
    nodes = [
        n(name="Stretch", children=[1], scale=[1, 2, 0.5], rotation=quat_axis("y", 30), translation=[1, 0, 0]),
        n(name="Mirror", children=[2], scale=[-1, 1, 1], rotation=quat_axis("z", 40)),
        n(name="root", children=[3], rotation=quat_axis("x", 20), translation=[0, 0.2, 0]),
        n(name="spine", children=[4], translation=[0.1, 0.5, 0], rotation=quat_axis("z", -35)),
        n(name="head", translation=[0, 0.3, 0.1]),
    ]
    return pygltflib.GLTF2(nodes=nodes, scenes=[pygltflib.Scene(nodes=[0])], scene=0,
                           skins=[pygltflib.Skin(joints=[2, 3, 4])])
