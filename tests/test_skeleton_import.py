"""Skeletons from other tools: BVH hierarchies, glTF skins and node trees, index maps, `skeleton convert`."""

from __future__ import annotations

import json
import math

import numpy as np
import pygltflib
import pytest
from scipy.spatial.transform import Rotation

from conftest import TERMINATOR, assert_one_line_error, header, run_main, single_record
from preview.errors import SkeletonError
from preview.skeletons.bvh import parse_bvh
from preview.skeletons.limits import NO_INDEX
from preview.skeletons.loader import load_skeleton

# A hand-written hierarchy in the layout motion-capture tools write, with a name that has
# spaces, a brace at the end of a line, blank lines, CRLF line ends and a MOTION section.
BVH = """HIERARCHY
ROOT Hips
{
\tOFFSET 0.0 90.0 0.0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Chest
\t{
\t\tOFFSET 0 10.5 -1
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tJOINT Bip01 L Arm {
\t\t\tOFFSET 15 2 0
\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation

\t\t\tEnd Site
\t\t\t{
\t\t\t\tOFFSET 25 0 0
\t\t\t}
\t\t}
\t\tJOINT Head
\t\t{
\t\t\tOFFSET 0 20 0
\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\t\tEnd Site
\t\t\t{
\t\t\t\tOFFSET 0 12 0
\t\t\t}
\t\t}
\t}
\tJOINT LeftUpLeg
\t{
\t\tOFFSET 9 -3 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 -40 0
\t\t}
\t}
}
MOTION
Frames: 1
Frame Time: 0.033333
0 90 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0
""".replace("\n", "\r\n")

BVH_BONES = [  # name, parent, translation, index
    ("Hips", None, (0, 90, 0), -1),
    ("Chest", "Hips", (0, 10.5, -1), 0),
    ("Bip01 L Arm", "Chest", (15, 2, 0), 1),
    ("Bip01 L Arm_end", "Bip01 L Arm", (25, 0, 0), None),
    ("Head", "Chest", (0, 20, 0), 2),
    ("Head_end", "Head", (0, 12, 0), None),
    ("LeftUpLeg", "Hips", (9, -3, 0), 3),
    ("LeftUpLeg_end", "LeftUpLeg", (0, -40, 0), None),
]


def check_bones(skeleton, bones):
    assert skeleton.names == [b[0] for b in bones]
    parents = [None if p < 0 else skeleton.names[p] for p in skeleton.parents]
    assert parents == [b[1] for b in bones]
    np.testing.assert_allclose(skeleton.rest[:, 0:3], [b[2] for b in bones])
    assert [None if i == NO_INDEX else int(i) for i in skeleton.indices] == [b[3] for b in bones]


@pytest.fixture
def bvh_file(tmp_path):
    path = tmp_path / "walker.bvh"
    path.write_bytes(BVH.encode())
    return path


def test_bvh_hierarchy(bvh_file):
    skeleton = load_skeleton(bvh_file)
    check_bones(skeleton, BVH_BONES)
    assert skeleton.name == "walker"
    assert np.all(skeleton.rest[:, 3:6] == 0) and np.all(skeleton.rest[:, 6:9] == 1)
    assert skeleton.sides[skeleton.names.index("Bip01 L Arm")] == "left"
    assert skeleton.sides[skeleton.names.index("LeftUpLeg")] == "left"


def test_end_site_names_never_take_a_joint_name():
    text = BVH.replace("JOINT Head", "JOINT Bip01 L Arm_end")
    bones = parse_bvh(text)["bones"]
    names = [b["name"] for b in bones]
    assert "Bip01 L Arm_end2" in names and len(set(names)) == len(names)


def test_a_deep_chain_is_not_a_recursion_problem():
    depth = 3000
    text = "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\n" + "".join(
        f"JOINT j{i}\n{{\nOFFSET 0 1 0\n" for i in range(1, depth)) + "}\n" * depth
    bones = parse_bvh(text)["bones"]
    assert len(bones) == depth and bones[-1]["parent"] == f"j{depth - 2}"
    assert bones[128]["index"] == 127 and "index" not in bones[129]  # a .mot addresses -1..127 only


@pytest.mark.parametrize("text, needles", [
    ("", ["empty", "HIERARCHY"]),
    ('{"name": "wolf"}', ["line 1", "expected HIERARCHY"]),
    ("HIERARCHY\nROOT a\n{\nOFFSET 0 0\n}\n", ["line 4", "OFFSET needs 3 numbers"]),
    ("HIERARCHY\nROOT a\n{\nOFFSET 0 0 x\n}\n", ["line 4", "3 numbers", "0 0 x"]),
    ("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nJOINT b\n{\nOFFSET 0 1 0\n", ["line 7", "ends inside", "'b'"]),
    ("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nJOINT a\n{\nOFFSET 0 1 0\n}\n}\n", ["line 5", "second joint named 'a'"]),
    ("HIERARCHY\nROOT a\n{\nJOINT b\n{\nOFFSET 0 1 0\n}\n}\n", ["line 8", "'a' (line 2) has no OFFSET"]),
    ("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 2 Xrotation\n}\n", ["line 5", "CHANNELS says 2"]),
    ("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Wrotation\n}\n", ["line 5", "unknown channel"]),
    ("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nROTATE 1\n}\n", ["line 5", "expected OFFSET, CHANNELS"]),
    ("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\n}\nROOT b\n", ["line 6", "second ROOT"]),
    ("HIERARCHY\nROOT a\nOFFSET 0 0 0\n", ["line 3", "expected '{'"]),
    ("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nEnd Site\n{\nCHANNELS 1 Xrotation\n}\n}\n",
     ["line 7", "End Site of 'a'"]),
    ("HIERARCHY\nROOT a\n{\nOFFSET 0 nan 0\n}\n", ["line 4", "finite"]),
])
def test_bvh_errors_are_one_line_with_the_line(tmp_path, text, needles):
    path = tmp_path / "bad.bvh"
    path.write_text(text)
    out = tmp_path / "out.json"
    proc = run_main("skeleton", "convert", path, "-o", out)
    assert_one_line_error(proc, str(path), *needles)
    assert not out.exists()


# ----------------------------------------------------------------------------------------------
# glTF, built with pygltflib here


def quat(euler):
    return Rotation.from_euler("xyz", euler).as_quat().tolist()


def rig_gltf(*, skin=True, extras=False) -> pygltflib.GLTF2:
    """An armature node (not a joint) holding two top joints, a matrix node, scale, and a mesh node."""
    m = np.eye(4)
    m[:3, :3] = Rotation.from_euler("xyz", [0, 0, 0.5]).as_matrix() * [2.0, 2.0, 2.0]
    m[:3, 3] = [0, 0, 0.3]
    nodes = [
        pygltflib.Node(name="Armature", children=[1, 2], rotation=quat([-math.pi / 2, 0, 0])),   # 0
        pygltflib.Node(name="hip_l", children=[3], translation=[0.1, 0, 0]),                    # 1
        pygltflib.Node(name="hip_r", children=[4], translation=[-0.1, 0, 0], scale=[1, 1.5, 1]),  # 2
        pygltflib.Node(name="knee_l", translation=[0, -0.4, 0.02], rotation=quat([0.2, -0.1, 0.3])),  # 3
        pygltflib.Node(name=None, matrix=m.T.reshape(16).tolist()),                              # 4
        pygltflib.Node(name="body", mesh=0, skin=0 if skin else None),                            # 5
    ]
    if extras:
        nodes[1].extras = {"mot_index": 7}
        nodes[3].extras = {"mot_index": 8}
    gltf = pygltflib.GLTF2(nodes=nodes, scenes=[pygltflib.Scene(nodes=[0] if not skin else [0, 5])], scene=0)
    if skin:
        gltf.skins = [pygltflib.Skin(joints=[1, 3, 2, 4])]
    return gltf


RIG_BONES = [  # name, parent, translation, index
    ("Armature", None, (0, 0, 0), -1),
    ("hip_l", "Armature", (0.1, 0, 0), 0),
    ("hip_r", "Armature", (-0.1, 0, 0), 1),
    ("knee_l", "hip_l", (0, -0.4, 0.02), 2),
    ("node4", "hip_r", (0, 0, 0.3), 3),
]


def save(gltf, path):
    gltf.save(str(path))
    return path


@pytest.mark.parametrize("suffix", [".glb", ".gltf"])
def test_gltf_skin_joined_through_its_common_ancestor(tmp_path, suffix):
    skeleton = load_skeleton(save(rig_gltf(), tmp_path / f"rig{suffix}"))
    check_bones(skeleton, RIG_BONES)
    rotation = Rotation.from_euler("xyz", skeleton.rest[:, 3:6])
    np.testing.assert_allclose(rotation[0].as_matrix(), Rotation.from_euler("xyz", [-math.pi / 2, 0, 0]).as_matrix(),
                               atol=1e-12)
    np.testing.assert_allclose(skeleton.rest[3, 3:6], [0.2, -0.1, 0.3], atol=1e-12)
    np.testing.assert_allclose(skeleton.rest[4, 3:6], [0, 0, 0.5], atol=1e-12)      # from the matrix
    np.testing.assert_allclose(skeleton.rest[4, 6:9], [2, 2, 2], atol=1e-12)
    np.testing.assert_allclose(skeleton.rest[2, 6:9], [1, 1.5, 1])
    assert skeleton.units == "metres"


def test_gltf_node_tree_without_a_skin(tmp_path):
    skeleton = load_skeleton(save(rig_gltf(skin=False), tmp_path / "tree.glb"))
    check_bones(skeleton, RIG_BONES)  # the mesh node sits outside the scene's root


def test_gltf_without_a_skin_takes_the_largest_root_tree_or_the_one_given(tmp_path):
    gltf = rig_gltf(skin=False)
    gltf.scenes[0].nodes = [5, 0]                            # the mesh node first, then the armature's tree
    path = save(gltf, tmp_path / "tree.glb")
    said = []
    check_bones(load_skeleton(path, warn=said.append), RIG_BONES)
    assert len(said) == 2 and "have no name" in said[1], said
    assert "node 0 ('Armature') (5 nodes), the largest of 2 root nodes (also 5 ('body'): 1)" in said[0]
    assert "--root NODE picks another" in said[0]
    for key in ("5", "body"):
        assert load_skeleton(path, root=key, warn=None).names == ["body"]
    out = tmp_path / "body.json"
    proc = run_main("skeleton", "convert", path, "--root", "body", "-o", out, "-q")
    assert proc.returncode == 0, proc.stderr
    assert [b["name"] for b in json.loads(out.read_text())["bones"]] == ["body"]
    assert_one_line_error(run_main("skeleton", "convert", path, "--root", "knee", "-o", out), str(path),
                          "--root knee: no node with that index (0..5) or name")
    skinned = save(rig_gltf(), tmp_path / "rig.glb")
    assert_one_line_error(run_main("skeleton", "convert", skinned, "--root", "0", "-o", out), "--skin N picks one")
    assert_one_line_error(run_main("skeleton", "convert", tmp_path / "x.bvh", "--root", "0", "-o", out),
                          "only a glTF file")


def test_gltf_extras_carry_the_mot_index(tmp_path):
    skeleton = load_skeleton(save(rig_gltf(extras=True), tmp_path / "rig.glb"))
    assert [None if i == NO_INDEX else int(i) for i in skeleton.indices] == [None, 7, None, 8, None]


@pytest.mark.parametrize("change, needles", [
    (lambda g: setattr(g.scenes[0], "nodes", []) or setattr(g, "skins", []), ["no root nodes", "skin"]),
    (lambda g: g.nodes[1].children.append(4), ["node 4 is a child of both"]),
    (lambda g: setattr(g.nodes[4], "matrix", [1, 0, 0, 0, 1, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]),
     ["$.nodes[4].matrix", "shears"]),
    (lambda g: setattr(g.nodes[1], "extras", {"mot_index": 300}), ["$.nodes[1].extras.mot_index"]),
    (lambda g: setattr(g.nodes[3], "extras", {"draw": "no"}), ["$.nodes[3].extras.draw", "true or false"]),
    (lambda g: setattr(g.skins[0], "joints", [1, 99]), ["$.skins[0].joints"]),
    (lambda g: setattr(g, "nodes", []), ["no nodes"]),
])
def test_gltf_errors_are_one_line(tmp_path, change, needles):
    gltf = rig_gltf()
    change(gltf)
    path = save(gltf, tmp_path / "rig.gltf")
    proc = run_main("skeleton", "convert", path, "-o", tmp_path / "out.json")
    assert_one_line_error(proc, str(path), *needles)


def test_not_a_gltf_file(tmp_path):
    path = tmp_path / "junk.glb"
    path.write_bytes(b"glTF\x02\x00\x00\x00garbage")
    assert_one_line_error(run_main("skeleton", "convert", path, "-o", tmp_path / "o.json"), str(path),
                          "cannot read as glTF")


# ----------------------------------------------------------------------------------------------
# Index maps and conversion


def test_index_map_replaces_the_numbering(bvh_file, tmp_path):
    mapping = tmp_path / "map.json"
    mapping.write_text(json.dumps({"Hips": -1, "Head": 0, "Bip01 L Arm": 5, "Chest": None}))
    skeleton = load_skeleton(bvh_file, index_map=mapping)
    got = dict(zip(skeleton.names, [None if i == NO_INDEX else int(i) for i in skeleton.indices]))
    assert got == {"Hips": -1, "Chest": None, "Bip01 L Arm": 5, "Bip01 L Arm_end": None, "Head": 0,
                   "Head_end": None, "LeftUpLeg": None, "LeftUpLeg_end": None}
    assert load_skeleton(bvh_file, index_map={"Head": 3}).bone_for_index(3) == skeleton.names.index("Head")


@pytest.mark.parametrize("mapping, needles", [
    ({"Haed": 1}, ['$["Haed"]', "no bone named 'Haed'", "did you mean 'Head'"]),
    ({"Head": 1, "Chest": 1}, ['$["Chest"]', "index 1 is also given to 'Head'"]),
    ({"Head": 200}, ['$["Head"]', "-1..127", "200"]),
    ({"Head": "1"}, ['$["Head"]', "the string"]),
    ([1, 2], ["$", "expected an object"]),
])
def test_index_map_errors_name_the_map(bvh_file, tmp_path, mapping, needles):
    path = tmp_path / "map.json"
    path.write_text(json.dumps(mapping))
    proc = run_main("skeleton", "convert", bvh_file, "--index-map", path, "-o", tmp_path / "o.json")
    assert_one_line_error(proc, str(path), *needles)


@pytest.mark.parametrize("source", ["bvh", "glb"])
def test_convert_round_trip_gives_the_same_arrays(bvh_file, tmp_path, source):
    src = bvh_file if source == "bvh" else save(rig_gltf(), tmp_path / "rig.glb")
    out = tmp_path / "bones.json"
    proc = run_main("skeleton", "convert", src, "-o", out)
    assert proc.returncode == 0, proc.stderr
    assert f"wrote {out}" in proc.stderr
    direct, converted = load_skeleton(src), load_skeleton(out)
    assert converted.names == direct.names
    for field in ("parents", "indices", "rest", "colors", "radii"):
        np.testing.assert_array_equal(getattr(converted, field), getattr(direct, field), err_msg=field)
    assert converted.sides == direct.sides
    assert len(out.read_text().splitlines()) == len(direct) + 2  # one bone per line


def test_convert_refuses_to_overwrite_its_input(bvh_file):
    assert_one_line_error(run_main("skeleton", "convert", bvh_file, "-o", bvh_file), "input")


def test_skeleton_without_an_action():
    assert_one_line_error(run_main("skeleton"), "convert")


def test_a_bvh_skeleton_drives_a_motion_directly(bvh_file):
    # Chest (.mot bone 0) turned 90° about Z: its children swing from +Y to −X.
    mot = bvh_file.with_name("turn.mot")
    mot.write_bytes(header(2, 2) + single_record(0, 5, math.pi / 2) + TERMINATOR)
    proc = run_main("dump", mot, "--skeleton", bvh_file)
    assert proc.returncode == 0, proc.stderr
    joints = {j["name"]: np.array(j["positions"]) for j in json.loads(proc.stdout)["joints"]}
    np.testing.assert_allclose(joints["Chest"][1], [0, 100.5, -1], atol=1e-9)
    np.testing.assert_allclose(joints["Head"][1], [-20, 100.5, -1], atol=1e-9)
    np.testing.assert_allclose(joints["LeftUpLeg"][0], [9, 87, 0], atol=1e-9)


def test_errors_from_a_library_call_name_the_file(bvh_file):
    bvh_file.write_text("HIERARCHY\nROOT a\n{\n")
    with pytest.raises(SkeletonError) as info:
        load_skeleton(bvh_file)
    assert info.value.file == str(bvh_file) and info.value.where == "line 3"


def test_a_rig_likely_in_the_wrong_units_or_axis_gets_a_hint(tmp_path):
    path = tmp_path / "cm.bvh"
    path.write_text(BVH)           # centimetres: 90 to the hips, 40 down the leg, 12 to the head's tip
    said = []
    load_skeleton(path, warn=said.append)
    # Rest extent by hand: Y from the foot (90 - 3 - 40 = 47) to the head's tip (90 + 10.5 + 20 + 12 = 132.5).
    assert len(said) == 1 and "the rest pose is 85.5 m across, taller than a building" in said[0], said
    assert "--scale 0.01 makes it 0.855 m" in said[0] and str(path) in said[0]
    said.clear()
    load_skeleton(path, scale=0.01, warn=said.append)
    assert said == []
    load_skeleton(path, scale=1e-5, warn=said.append)
    assert len(said) == 1 and "smaller than a coin" in said[0] and "--scale 0.01 makes it" not in said[0]
    # The same rig modelled Z up: its Y becomes Z, so read as Y up it lies on its back.
    lying = tmp_path / "zup.bvh"
    lying.write_text("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n"
                     "JOINT b\n{\nOFFSET 0.1 0.05 0.9\nEnd Site\n{\nOFFSET 0 0 0.8\n}\n}\n}\n")
    said.clear()
    load_skeleton(lying, warn=said.append)
    assert len(said) == 1 and "lies along the ground (0.05 high, 1.7 along Z)" in said[0] and "--up z" in said[0]
    said.clear()
    from preview.posing.pose import Pose

    upright = Pose.rest(load_skeleton(lying, up="z", warn=said.append)).joints()[0]
    assert said == [] and math.isclose(np.ptp(upright[:, 1]), 1.7)
