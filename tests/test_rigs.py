"""Rigs as other tools write them: glTF scene graphs above the skin, several skins, Z-up and centimetre rigs.

Every expected position comes from an independent scene-graph product computed here (plain numpy over the
glTF node tree, quaternions turned into matrices by the textbook formula), never from preview.posing.pose.
"""

from __future__ import annotations

import json

import numpy as np
import pygltflib
import pytest

from conftest import ROOT, TERMINATOR, assert_one_line_error, header, run_main
from preview.convert.gltf import motion_to_gltf
from preview.mot.motion import Motion
from preview.posing.posed import pose_motion
from preview.skeletons.limits import NO_INDEX
from preview.skeletons.loader import load_skeleton
from preview.skeletons.schema import parse_skeleton
from support.gltf_math import trs_matrix
from support.rigs import mixamo_rig, quat_axis, sheared_rig, two_skin_rig

# ----------------------------------------------------------------------------------------------
# The scene graph, computed independently (glTF 2.0 specification, "Transformations")


def local_matrix(node) -> np.ndarray:
    if node.matrix is not None:
        return np.array(node.matrix, dtype=np.float64).reshape(4, 4).T       # column-major in the file
    return trs_matrix(node.translation or (0, 0, 0), node.rotation or (0, 0, 0, 1), node.scale or (1, 1, 1))


def scene_world(gltf) -> dict[str, np.ndarray]:
    """Node name -> world position (3,), by walking each node's chain of parents up to the scene."""
    parent = {c: i for i, n in enumerate(gltf.nodes) for c in (n.children or [])}
    out = {}
    for i, node in enumerate(gltf.nodes):
        m, k = np.eye(4), i
        while True:
            m = local_matrix(gltf.nodes[k]) @ m
            if k not in parent:
                break
            k = parent[k]
        out[node.name or f"node{i}"] = m[:3, 3]
    return out


# ----------------------------------------------------------------------------------------------
# Rigs built from the specification, shaped like the public ones


def z_up_rig() -> pygltflib.GLTF2:
    """A ``Z_UP`` matrix node above an armature with its own transform, as in the Khronos CesiumMan."""
    n = pygltflib.Node
    nodes = [
        n(name="Z_UP", children=[1], matrix=[1, 0, 0, 0, 0, 0, -1, 0, 0, 1, 0, 0, 0, 0, 0, 1]),        # 0
        n(name="Armature", children=[2, 5], translation=[0.5, 0, 0], rotation=quat_axis("z", 90)),  # 1
        n(name="Skeleton_torso_joint_1", children=[3], translation=[0, 0, 0.7]),                      # 2
        n(name="Skeleton_torso_joint_2", children=[4], translation=[0, 0.05, 0.3]),                  # 3
        n(name="Skeleton_neck_joint_1", translation=[0, 0, 0.4]),                                     # 4
        n(name="Cesium_Man", mesh=0, skin=0),                                                         # 5
    ]
    return pygltflib.GLTF2(nodes=nodes, scenes=[pygltflib.Scene(nodes=[0])], scene=0,
                           skins=[pygltflib.Skin(joints=[2, 3, 4])])


RIGS = {"mixamo": mixamo_rig, "z_up": z_up_rig, "sheared": sheared_rig, "two_skins": two_skin_rig}


def save(gltf, path):
    gltf.save(str(path))
    return path


@pytest.fixture
def still_mot(tmp_path):
    """A .mot of one frame and no curves: posing it gives the rest pose."""
    path = tmp_path / "still.mot"
    path.write_bytes(header(1, 1) + TERMINATOR)
    return path


def rest_positions(skeleton) -> np.ndarray:
    return pose_motion(Motion(frame_count=1, loop=False, curves=[]), skeleton, warn=None)[0]


# ----------------------------------------------------------------------------------------------
# The whole scene graph counts


@pytest.mark.parametrize("rig", list(RIGS))
def test_joints_sit_where_the_scene_graph_puts_them(tmp_path, rig):
    gltf = RIGS[rig]()
    skeleton = load_skeleton(save(gltf, tmp_path / "rig.glb"), warn=lambda m: None)
    expected = scene_world(gltf)
    got = rest_positions(skeleton)
    for b, name in enumerate(skeleton.names):
        np.testing.assert_allclose(got[b], expected[name], atol=1e-12, err_msg=name)


def test_mixamo_rig_stands_upright_in_metres(tmp_path):
    skeleton = load_skeleton(save(mixamo_rig(), tmp_path / "rig.glb"))
    p = dict(zip(skeleton.names, rest_positions(skeleton)))
    np.testing.assert_allclose(p["mixamorig:Hips"], [0, 1.0, 0], atol=1e-12)
    assert 1.5 < p["mixamorig:Head"][1] < 1.7                        # a person's height, Y up
    assert p["mixamorig:LeftLeg"][1] < 0.6                           # legs below the hips
    assert skeleton.names[0] == "mixamorig:Hips"                     # the Armature is not a bone


def test_z_up_matrix_node_turns_the_rig_upright(tmp_path):
    skeleton = load_skeleton(save(z_up_rig(), tmp_path / "rig.gltf"))
    p = rest_positions(skeleton)
    assert np.all(np.diff(p[:, 1]) > 0.25)                            # each joint higher than the one before


def test_dump_joints_equal_the_scene_graph(tmp_path, still_mot):
    gltf = sheared_rig()
    proc = run_main("dump", still_mot, "--skeleton", save(gltf, tmp_path / "rig.glb"))
    assert proc.returncode == 0, proc.stderr
    expected = scene_world(gltf)
    joints = json.loads(proc.stdout)["joints"]
    assert [j["name"] for j in joints] == ["root", "spine", "head"]
    for joint in joints:
        np.testing.assert_allclose(joint["positions"][0], expected[joint["name"]], rtol=1e-9, atol=1e-12)


def test_placement_round_trips_through_export_and_convert(tmp_path, still_mot):
    skeleton = load_skeleton(save(sheared_rig(), tmp_path / "rig.glb"))
    assert skeleton.placement is not None
    before = rest_positions(skeleton)

    again = parse_skeleton(json.loads(json.dumps(skeleton.to_json())))
    np.testing.assert_array_equal(again.placement, skeleton.placement)

    out = tmp_path / "out.json"
    assert run_main("skeleton", "convert", tmp_path / "rig.glb", "-o", out, "-q").returncode == 0
    assert json.loads(out.read_text())["placement"] == skeleton.placement.tolist()

    motion = Motion(frame_count=1, loop=False, curves=[])
    save(motion_to_gltf(motion, skeleton, warn=None), tmp_path / "exported.glb")
    back = load_skeleton(tmp_path / "exported.glb")
    assert back.names == skeleton.names
    np.testing.assert_allclose(rest_positions(back), before, atol=1e-6)      # float32 in the file
    np.testing.assert_allclose(back.world_placement, skeleton.world_placement, atol=1e-7)


# ----------------------------------------------------------------------------------------------
# Every choice made for the user is one line on stderr


def test_two_skins_name_the_other_and_skin_picks_it(tmp_path, still_mot):
    path = save(two_skin_rig(), tmp_path / "rig.glb")
    proc = run_main("dump", still_mot, "--skeleton", path)
    assert proc.returncode == 0, proc.stderr
    warnings = [line for line in proc.stderr.splitlines() if "skins" in line]
    assert len(warnings) == 1 and "using skin 0 ('hero')" in warnings[0] and "1 ('pet')" in warnings[0]
    assert "--skin N" in warnings[0]
    assert [j["name"] for j in json.loads(proc.stdout)["joints"]] == ["hero_root", "hero_spine", "hero_head"]

    proc = run_main("dump", still_mot, "--skeleton", path, "--skin", "1")
    assert proc.returncode == 0 and "skins" not in proc.stderr, proc.stderr
    joints = json.loads(proc.stdout)["joints"]
    expected = scene_world(two_skin_rig())
    assert [j["name"] for j in joints] == ["pet_root", "pet_tail"]
    for joint in joints:
        np.testing.assert_allclose(joint["positions"][0], expected[joint["name"]], atol=1e-12)

    assert_one_line_error(run_main("dump", still_mot, "--skeleton", path, "--skin", "2"), "--skin 2",
                          "2 skins", "0..1")


def test_the_skin_with_most_joints_is_the_default(tmp_path):
    gltf = two_skin_rig()
    gltf.skins.reverse()                                             # the pet's two joints come first now
    said = []
    skeleton = load_skeleton(save(gltf, tmp_path / "rig.glb"), warn=said.append)
    assert skeleton.names[0] == "hero_root"
    assert len(said) == 1 and "using skin 1 ('hero') (3 joints), not 0 ('pet') (2 joints)" in said[0]


def test_skins_sharing_joints_need_no_warning(tmp_path):
    gltf = two_skin_rig()
    gltf.skins[1].joints = [1, 2]                    # a second mesh bound to part of the same skeleton
    said = []
    load_skeleton(save(gltf, tmp_path / "rig.glb"), warn=said.append)
    assert said == []


def test_no_skin_says_which_tree_it_uses(tmp_path):
    gltf = sheared_rig()
    gltf.skins = []
    said = []
    skeleton = load_skeleton(save(gltf, tmp_path / "rig.glb"), warn=said.append)
    assert len(said) == 1 and "no skin; using the node tree under node 0 ('Stretch')" in said[0]
    assert skeleton.names[0] == "Stretch"


def test_bones_past_index_127_are_counted(tmp_path):
    nodes = [pygltflib.Node(name=f"b{i}", children=[i + 1] if i < 139 else None, translation=[0, 0.01, 0])
             for i in range(140)]
    gltf = pygltflib.GLTF2(nodes=nodes, scenes=[pygltflib.Scene(nodes=[0])], scene=0,
                           skins=[pygltflib.Skin(joints=list(range(140)))])
    said = []
    skeleton = load_skeleton(save(gltf, tmp_path / "long.glb"), warn=said.append)
    assert int((skeleton.indices == NO_INDEX).sum()) == 11
    assert len(said) == 1 and "11 of 140 bones get no .mot index" in said[0] and "--index-map" in said[0]


def test_nameless_bones_are_named_and_said_so(tmp_path):
    gltf = sheared_rig()
    for node in gltf.nodes:
        node.name = None
    said = []
    skeleton = load_skeleton(save(gltf, tmp_path / "rig.glb"), warn=said.append)
    assert skeleton.names == ["node2", "node3", "node4"]
    assert len(said) == 1 and "3 of 3 bones have no name" in said[0]


def test_vrm_is_read_as_binary_gltf(tmp_path):
    path = tmp_path / "avatar.vrm"
    path.write_bytes(b"".join(mixamo_rig().save_to_bytes()))
    assert load_skeleton(path).names[0] == "mixamorig:Hips"


# ----------------------------------------------------------------------------------------------
# Up axis and units


def z_up_cm_json(**extra) -> dict:
    return {"name": "blender", **extra, "bones": [
        {"name": "hips", "index": -1, "parent": None, "translation": [0, 0, 100]},
        {"name": "head", "index": 0, "parent": "hips", "translation": [0, -5, 60]}]}


def test_up_z_and_centimetres_make_an_upright_figure_in_metres():
    skeleton = parse_skeleton(z_up_cm_json(up="z", units="cm"))
    np.testing.assert_allclose(rest_positions(skeleton), [[0, 1.0, 0], [0, 1.6, 0.05]], atol=1e-12)


def test_up_and_scale_options_override_the_file(tmp_path, still_mot):
    path = tmp_path / "rig.json"
    path.write_text(json.dumps(z_up_cm_json()))
    proc = run_main("dump", still_mot, "--skeleton", path, "--up", "z", "--scale", "0.01")
    assert proc.returncode == 0, proc.stderr
    positions = [j["positions"][0] for j in json.loads(proc.stdout)["joints"]]
    np.testing.assert_allclose(positions, [[0, 1.0, 0], [0, 1.6, 0.05]], atol=1e-12)
    assert_one_line_error(run_main("dump", still_mot, "--skeleton", path, "--scale", "0"), "--scale", "positive")


def test_unknown_units_are_drawn_unscaled_with_a_warning(tmp_path, still_mot):
    path = tmp_path / "rig.json"
    path.write_text(json.dumps(z_up_cm_json(units="furlongs")))
    proc = run_main("dump", still_mot, "--skeleton", path)
    assert proc.returncode == 0 and "units 'furlongs'" in proc.stderr and "--scale" in proc.stderr
    assert json.loads(proc.stdout)["joints"][0]["positions"][0] == [0, 0, 100]


def test_convert_with_scale_writes_metres(tmp_path):
    path, out = tmp_path / "rig.json", tmp_path / "out.json"
    path.write_text(json.dumps(z_up_cm_json(up="z")))
    assert run_main("skeleton", "convert", path, "-o", out, "--scale", "0.01", "-q").returncode == 0
    converted = load_skeleton(out)
    assert converted.units == "m" and converted.up == "z"
    np.testing.assert_allclose(rest_positions(converted), [[0, 1.0, 0], [0, 1.6, 0.05]], atol=1e-12)


@pytest.mark.parametrize("placement, path, needle", [
    ([[1, 0, 0, 0]] * 3 + [[0, 0, 0, 2]], "$.placement[3]", "last row"),
    ([[0, 0, 0, 0]] * 3 + [[0, 0, 0, 1]], "$.placement", "singular"),
    ([[1, 0, 0]] * 4, "$.placement[0]", "exactly 4"),
])
def test_bad_placement_names_its_path(tmp_path, still_mot, placement, path, needle):
    rig = tmp_path / "rig.json"
    rig.write_text(json.dumps(z_up_cm_json(placement=placement)))
    assert_one_line_error(run_main("dump", still_mot, "--skeleton", rig), path, needle)


def test_check_keeps_the_up_axis_in_the_golden_set(tmp_path):
    motion, wolf = ROOT / "assets/motions/wolf_idle.mot", ROOT / "assets/skeletons/wolf.json"
    golden = tmp_path / "golden"
    common = ("check", motion, "--skeleton", wolf, "--golden")
    proc = run_main(*common, golden, "--update", "--size", "48x48", "--frames", "0", "--up", "z")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((golden / "golden.json").read_text())["skeleton_view"] == {"up": "z"}
    proc = run_main(*common, golden, "--report", tmp_path / "rep")
    assert proc.returncode == 0, proc.stdout + proc.stderr               # the check turns the rig the same way
    assert_one_line_error(run_main(*common, golden, "--up", "y"), "--up", "golden.json", "--update")

    upright = tmp_path / "upright"
    assert run_main(*common, upright, "--update", "--size", "48x48", "--frames", "0").returncode == 0
    assert "skeleton_view" not in json.loads((upright / "golden.json").read_text())
    from PIL import Image

    a = np.asarray(Image.open(golden / "frame_0000.png"), dtype=int)
    b = np.asarray(Image.open(upright / "frame_0000.png"), dtype=int)
    assert (np.abs(a - b).max(axis=2) > 16).mean() > 0.02


@pytest.mark.parametrize("key, meant", [("Hips", "mixamorig:Hips"), ("mixamorig:Spin", "mixamorig:Spine"),
                                        ("leftleg", "mixamorig:LeftLeg"), ("LeftUpLg", "mixamorig:LeftUpLeg")])
def test_index_map_names_the_bone_meant(tmp_path, still_mot, key, meant):
    rig, mapping = save(mixamo_rig(), tmp_path / "rig.glb"), tmp_path / "map.json"
    mapping.write_text(json.dumps({key: 0}))
    assert_one_line_error(run_main("dump", still_mot, "--skeleton", rig, "--index-map", mapping),
                          f"no bone named {key!r}", f"did you mean {meant!r}?")


def test_sides_of_nameless_bones_come_from_mirror_pairs(tmp_path):
    gltf = mixamo_rig()
    gltf.nodes[5].rotation = None                             # the two legs mirror each other exactly
    gltf.nodes.append(pygltflib.Node(children=[8], translation=[-10, 0, -5]))          # 7: right up leg
    gltf.nodes.append(pygltflib.Node(translation=[0, -2, -45]))                         # 8: right leg
    gltf.nodes[1].children.append(7)
    gltf.skins[0].joints += [7, 8]
    for node in gltf.nodes:
        node.name = None
    skeleton = load_skeleton(save(gltf, tmp_path / "rig.glb"), warn=lambda m: None)
    x = rest_positions(skeleton)[:, 0]
    sides = dict(zip(skeleton.names, skeleton.sides))
    assert [sides[f"node{i}"] for i in (4, 5, 7, 8)] == ["left", "left", "right", "right"]
    assert [sides[f"node{i}"] for i in (1, 2, 3)] == ["centre"] * 3              # on the plane, or unpaired
    assert x[skeleton.names.index("node4")] > 0                 # facing +Z (the toes point there): left is +X
    from preview.skeletons.skeleton import SIDE_COLORS
    assert tuple(skeleton.colors[skeleton.names.index("node8")]) == SIDE_COLORS["right"]
    again = parse_skeleton(skeleton.to_json())
    assert again.sides == skeleton.sides

    gltf.nodes[5].translation = gltf.nodes[8].translation = [0, 2, -45]     # toes to -Z: it faces away
    turned = load_skeleton(save(gltf, tmp_path / "away.glb"), warn=lambda m: None)
    assert [dict(zip(turned.names, turned.sides))[f"node{i}"] for i in (4, 7)] == ["right", "left"]


def test_sides_of_a_figure_facing_along_x(tmp_path):
    obj = {"name": "sideways", "bones": [
        {"name": "node0", "parent": None, "translation": [0, 1, 0]},
        {"name": "node1", "parent": "node0", "translation": [0, -0.5, 0.1]},
        {"name": "node2", "parent": "node1", "translation": [0.15, -0.45, 0]},
        {"name": "node3", "parent": "node0", "translation": [0, -0.5, -0.1]},
        {"name": "node4", "parent": "node3", "translation": [0.15, -0.45, 0]}]}
    sides = parse_skeleton(obj).sides
    assert sides == ["centre", "right", "right", "left", "left"]     # facing +X (the toes): its left is -Z


def test_skeleton_show_draws_the_rest_pose(tmp_path):
    from PIL import Image

    out = tmp_path / "rest.png"
    proc = run_main("skeleton", "show", save(mixamo_rig(), tmp_path / "rig.glb"), "-o", out, "--size", "64x96",
                    "--no-ground")
    assert proc.returncode == 0, proc.stderr
    picture = np.asarray(Image.open(out).convert("RGB"), dtype=int)
    assert picture.shape == (96, 64, 3)
    assert (picture[..., 2] > picture[..., 0] + 60).any()                      # the left leg's blue
    rows, columns = np.nonzero(np.abs(picture - picture[0, 0]).max(axis=2) > 30)
    assert np.ptp(rows) > 2 * np.ptp(columns)                     # standing up, not lying on its back
    assert_one_line_error(run_main("skeleton", "show", tmp_path / "rig.glb", "-o", tmp_path / "x.gif"), ".png")


def test_export_writes_up_and_units_into_the_scene_graph(tmp_path):
    skeleton = parse_skeleton(z_up_cm_json(up="z", units="cm"))
    save(motion_to_gltf(Motion(frame_count=1, loop=False, curves=[]), skeleton, warn=None), tmp_path / "e.glb")
    gltf = pygltflib.GLTF2().load(str(tmp_path / "e.glb"))
    expected = scene_world(gltf)                                       # what any glTF viewer shows
    np.testing.assert_allclose([expected["hips"], expected["head"]], [[0, 1.0, 0], [0, 1.6, 0.05]], atol=1e-6)
    back = load_skeleton(tmp_path / "e.glb")
    np.testing.assert_allclose(rest_positions(back), rest_positions(skeleton), atol=1e-6)
