"""glTF export: re-read with pygltflib and trimesh, and pose the file's nodes with an evaluator of our own."""

from __future__ import annotations

import json
import math
import struct

import numpy as np
import pygltflib
import pytest
import trimesh

from conftest import ROOT, TERMINATOR, assert_one_line_error, header, run_cli, run_main, single_record
from preview.convert.gltf import motion_to_gltf
from preview.convert.gltf_document import continuous_quaternions, save_gltf
from preview.errors import SkeletonError
from preview.mot.read import read_mot
from preview.skeletons.loader import load_skeleton
from preview.skeletons.schema import parse_skeleton
from support.creature import half_weighted_creature
from support.gltf_math import trs_matrix

ASSETS = ROOT / "assets"
FPS = 30


# ----------------------------------------------------------------------------------------------
# A small glTF evaluator, written from the specification and sharing no code with the exporter.

COMPONENTS = {5126: "<f4", 5123: "<u2", 5125: "<u4", 5121: "u1"}
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def accessor_array(gltf: pygltflib.GLTF2, index: int) -> np.ndarray:
    accessor = gltf.accessors[index]
    view = gltf.bufferViews[accessor.bufferView]
    blob = gltf.binary_blob()
    start = (view.byteOffset or 0) + (accessor.byteOffset or 0)
    dtype = np.dtype(COMPONENTS[accessor.componentType])
    n = accessor.count * WIDTH[accessor.type]
    data = np.frombuffer(blob, dtype=dtype, count=n, offset=start).astype(np.float64)
    return data.reshape(accessor.count, WIDTH[accessor.type]) if WIDTH[accessor.type] > 1 else data


def sample_linear(times, values, t):
    """glTF LINEAR at time t (keys are only ever asked for here, plus clamping)."""
    k = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 1))
    if k == len(times) - 1 or times[k] == t:
        return values[k]
    u = (t - times[k]) / (times[k + 1] - times[k])
    return values[k] * (1 - u) + values[k + 1] * u


def node_world_matrices(gltf: pygltflib.GLTF2, t: float) -> dict[int, np.ndarray]:
    """World matrix of every node of the default scene at animation time t (seconds)."""
    trs = {i: [n.translation or [0, 0, 0], n.rotation or [0, 0, 0, 1], n.scale or [1, 1, 1]]
           for i, n in enumerate(gltf.nodes)}
    fixed = {i: np.array(n.matrix, dtype=np.float64).reshape(4, 4).T for i, n in enumerate(gltf.nodes) if n.matrix}
    for animation in gltf.animations:
        for channel in animation.channels:
            sampler = animation.samplers[channel.sampler]
            assert sampler.interpolation == "LINEAR"
            times = accessor_array(gltf, sampler.input)
            values = accessor_array(gltf, sampler.output)
            slot = {"translation": 0, "rotation": 1, "scale": 2}[channel.target.path]
            trs[channel.target.node][slot] = sample_linear(times, values, t)
    world: dict[int, np.ndarray] = {}

    def visit(i, above):
        world[i] = above @ (fixed[i] if i in fixed else trs_matrix(*trs[i]))
        for child in gltf.nodes[i].children or []:
            visit(child, world[i])

    for root in gltf.scenes[gltf.scene].nodes:
        visit(root, np.eye(4))
    return world


def dump_joints(motion, skeleton) -> dict[str, np.ndarray]:
    proc = run_main("dump", motion, "--skeleton", skeleton, "--compact")
    assert proc.returncode == 0, proc.stderr
    return {j["name"]: np.array(j["positions"], dtype=np.float64) for j in json.loads(proc.stdout)["joints"]}


def curve_groups(motion) -> set[tuple[int, int]]:
    """(.mot bone, property group 0/1/2) of every known curve, from `info --json`."""
    proc = run_main("info", motion, "--json")
    assert proc.returncode == 0, proc.stderr
    groups = {"position": 0, "rotation": 1, "scale": 2}
    return {(c["bone"], groups[c["channel"].split(".")[0]]) for c in json.loads(proc.stdout)["curves"]
            if c["channel"]}


# ----------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """wolf_idle (position and scale curves, 91 frames) and humanoid_jump, exported through the CLI."""
    out = {}
    for motion, skeleton in (("wolf_idle", "wolf"), ("humanoid_jump", "humanoid")):
        path = tmp_path_factory.mktemp("gltf") / f"{motion}.glb"
        run = run_cli if motion == "wolf_idle" else run_main  # one through a real process, as a user runs it
        proc = run("export", ASSETS / "motions" / f"{motion}.mot", "--skeleton",
                       ASSETS / "skeletons" / f"{skeleton}.json", "-o", path)
        assert proc.returncode == 0, proc.stderr
        assert f"wrote {path}" in proc.stderr
        out[motion] = (path, ASSETS / "motions" / f"{motion}.mot", ASSETS / "skeletons" / f"{skeleton}.json")
    return out


@pytest.mark.parametrize("motion", ["wolf_idle", "humanoid_jump"])
def test_structure_reads_back(exported, motion):
    path, mot, skel = exported[motion]
    gltf = pygltflib.GLTF2().load(str(path))
    skeleton = load_skeleton(skel)
    frame_count = read_mot(mot).frame_count
    bones = [n for n in gltf.nodes if n.mesh is None]
    assert [n.name for n in bones] == skeleton.names
    assert len(gltf.nodes) == len(skeleton) + 1                                # the bones and one mesh node
    parent_of = {c: p for p, n in enumerate(gltf.nodes) for c in (n.children or [])}
    assert [parent_of.get(i, -1) for i in range(len(skeleton))] == skeleton.parents.tolist()
    assert gltf.skins[0].joints == list(range(len(skeleton)))

    (animation,) = gltf.animations
    index_of = {i: int(skeleton.indices[i]) for i in range(len(skeleton))}
    expected = {(b, g) for b, g in curve_groups(mot) if b in index_of.values()}
    targets = {(index_of[c.target.node], {"translation": 0, "rotation": 1, "scale": 2}[c.target.path])
               for c in animation.channels}
    assert len(animation.channels) == len(expected) and targets == expected
    for sampler in animation.samplers:
        times = gltf.accessors[sampler.input]
        assert sampler.interpolation == "LINEAR"
        assert times.count == frame_count
        assert times.min == [0.0] and times.max[0] == pytest.approx((frame_count - 1) / FPS)


@pytest.mark.parametrize("motion", ["wolf_idle", "humanoid_jump"])
def test_node_transforms_give_the_dumped_joint_positions(exported, motion):
    path, mot, skel = exported[motion]
    gltf = pygltflib.GLTF2().load(str(path))
    joints = dump_joints(mot, skel)
    names = {n.name: i for i, n in enumerate(gltf.nodes)}
    frame_count = read_mot(mot).frame_count
    for frame in sorted({0, 5, frame_count // 2, frame_count - 1}):
        world = node_world_matrices(gltf, frame / FPS)
        for name, positions in joints.items():
            np.testing.assert_allclose(world[names[name]][:3, 3], positions[frame], atol=1e-5,
                                       err_msg=f"{name} at frame {frame}")


def test_skinned_mesh_stays_attached_to_the_joints(exported):
    path, mot, skel = exported["wolf_idle"]
    gltf = pygltflib.GLTF2().load(str(path))
    (mesh_node,) = [i for i, n in enumerate(gltf.nodes) if n.mesh is not None]
    primitive = gltf.meshes[gltf.nodes[mesh_node].mesh].primitives[0]
    rest = accessor_array(gltf, primitive.attributes.POSITION)
    joint = accessor_array(gltf, primitive.attributes.JOINTS_0)[:, 0].astype(int)
    weights = accessor_array(gltf, primitive.attributes.WEIGHTS_0)
    np.testing.assert_allclose(weights.sum(axis=1), 1.0)
    skin = gltf.skins[gltf.nodes[mesh_node].skin]
    inverse_bind = accessor_array(gltf, skin.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
    skeleton = load_skeleton(skel)
    joints = dump_joints(mot, skel)
    world = node_world_matrices(gltf, 40 / FPS)
    homogeneous = np.column_stack([rest, np.ones(len(rest))])
    posed = np.einsum("vij,vj->vi", np.stack([world[skin.joints[j]] @ inverse_bind[j] for j in joint]),
                      homogeneous)[:, :3]
    for b, name in enumerate(skeleton.names):
        parent = skeleton.parents[b]
        bound = posed[joint == b]
        if not skeleton.drawn[b]:
            assert len(bound) == 0
            continue
        # Each drawn joint's sphere surrounds it, and each bone's tip reaches its child joint exactly.
        distance = np.linalg.norm(bound - joints[name][40], axis=1)
        assert distance.min() < 0.06
        if parent >= 0 and skeleton.drawn[parent] and np.linalg.norm(skeleton.rest[b, :3]) > 1e-6:
            assert distance.min() < 1e-5, name


def test_trimesh_loads_the_geometry(exported):
    path, _, skel = exported["humanoid_jump"]
    scene = trimesh.load(str(path))
    (geometry,) = scene.geometry.values()
    assert len(geometry.faces) > 100 and len(geometry.vertices) > 100
    skeleton = load_skeleton(skel)
    from preview.posing.pose import joint_positions, local_matrices, world_matrices
    rest = joint_positions(world_matrices(local_matrices(np.asarray(skeleton.rest)[None]), skeleton.parents))[0]
    lo, hi = geometry.bounds
    assert np.all(rest.min(axis=0) >= lo - 1e-6) and np.all(rest.max(axis=0) <= hi + 1e-6)
    assert hi[1] - lo[1] == pytest.approx(np.ptp(rest[:, 1]), abs=0.1)  # only the joint spheres stick out


def test_export_reads_back_as_the_same_skeleton(exported):
    path, _, skel = exported["wolf_idle"]
    original, again = load_skeleton(skel), load_skeleton(path)
    assert again.names == original.names
    assert np.array_equal(again.parents, original.parents)
    assert np.array_equal(again.indices, original.indices)  # from the nodes' extras.mot_index
    assert np.array_equal(again.rest, original.rest)
    assert not original.drawn.all() and np.array_equal(again.drawn, original.drawn)   # extras.draw


def test_rest_rotation_and_scale_survive_the_round_trip(tmp_path):
    skeleton = parse_skeleton({"name": "t", "bones": [
        {"name": "root", "index": -1, "parent": None, "translation": [0, 1, 0], "rotation": [0.3, -0.4, 1.2]},
        {"name": "arm", "index": 0, "parent": "root", "translation": [0.5, 0, 0], "scale": [1, 2, 0.5],
         "rotation": [0, 0, -0.7]},
        {"name": "tip", "parent": "arm", "translation": [0.25, 0, 0]}]})
    motion = read_mot(header(3, 2) + single_record(0, 5, 0.5) + TERMINATOR)  # arm: rotation.z
    path = tmp_path / "t.glb"
    save_gltf(motion_to_gltf(motion, skeleton), str(path))
    again = load_skeleton(path)
    np.testing.assert_allclose(again.rest, skeleton.rest, atol=1e-12)
    (animation,) = pygltflib.GLTF2().load(str(path)).animations
    assert [(c.target.node, c.target.path) for c in animation.channels] == [(1, "rotation")]


def test_quaternions_are_made_continuous():
    rng = np.random.default_rng(3)
    q = rng.normal(size=(20, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[1::3] *= -1
    out = continuous_quaternions(q)
    assert np.all(np.einsum("ij,ij->i", out[1:], out[:-1]) > 0)
    signs = np.sign(out[:, 3] / q[:, 3])
    assert np.allclose(out, q * signs[:, None])                          # only signs change
    walk = np.array([[0, 0, math.sin(a / 2), math.cos(a / 2)] for a in np.linspace(0, 6, 30)])
    walk[::2] *= -1
    fixed = continuous_quaternions(walk)
    assert np.all(np.einsum("ij,ij->i", fixed[1:], fixed[:-1]) > 0)


def test_curves_for_missing_bones_are_reported():
    data = header(2, 3) + single_record(0, 5, 0.5) + single_record(9, 5, 0.5) + TERMINATOR
    skeleton = parse_skeleton({"name": "t", "bones": [
        {"name": "root", "index": -1, "parent": None, "translation": [0, 0, 0]},
        {"name": "a", "index": 0, "parent": "root", "translation": [0, 1, 0]}]})
    said = []
    gltf = motion_to_gltf(read_mot(data), skeleton, warn=said.append)
    assert len(gltf.animations[0].channels) == 1
    assert len(said) == 1 and "9" in said[0]


def test_zero_rest_scale_is_refused():
    skeleton = parse_skeleton({"name": "t", "bones": [
        {"name": "root", "parent": None, "translation": [0, 0, 0]},
        {"name": "flat", "parent": "root", "translation": [0, 1, 0], "scale": [1, 0, 1]}]})
    from preview.mot.motion import Motion
    with pytest.raises(SkeletonError, match="'flat'.*zero scale"):
        motion_to_gltf(Motion(frame_count=1, loop=False), skeleton)


@pytest.mark.parametrize("args, needles", [
    (["--skeleton", ASSETS / "skeletons" / "wolf.json", "-o", "out.obj"], ["out.obj", ".glb"]),
    (["-o", "out.glb"], ["--skeleton"]),
    (["--skeleton", ASSETS / "skeletons" / "wolf.json"], ["-o"]),
    (["--skeleton", ASSETS / "skeletons" / "wolf.json", "-o", "missing/out.glb"], ["does not exist"]),
])
def test_export_errors_are_one_line(tmp_path, args, needles):
    proc = run_main("export", ASSETS / "motions" / "wolf_trot.mot", *args, cwd=tmp_path)
    assert_one_line_error(proc, *needles)
    assert not any(tmp_path.iterdir())


def test_gltf_json_output_carries_the_buffer_inline(tmp_path):
    path = tmp_path / "trot.gltf"
    proc = run_main("export", ASSETS / "motions" / "wolf_trot.mot", "--skeleton",
                    ASSETS / "skeletons" / "wolf.json", "-o", path, "-q")
    assert proc.returncode == 0 and proc.stderr == ""
    doc = json.loads(path.read_text())
    assert doc["buffers"][0]["uri"].startswith("data:application/octet-stream;base64,")
    assert struct.unpack("<I", path.read_bytes()[:4])[0] != 0x46546C67  # JSON, not the GLB magic
    assert len(trimesh.load(str(path)).geometry) == 1


# ----------------------------------------------------------------------------------------------
# A game model exported whole: its meshes skinned by the file's own nodes, joints and weights.


def gltf_skinned(gltf: pygltflib.GLTF2, t: float | None) -> np.ndarray:
    """Every vertex of the skinned mesh at animation time t (None: no animation, the bind pose), as the
    specification skins it: Σ w · (mesh node world)⁻¹ · joint world · inverse bind · v."""
    animations = gltf.animations
    if t is None:
        gltf.animations = []
    try:
        world = node_world_matrices(gltf, t or 0.0)
    finally:
        gltf.animations = animations
    (node,) = [i for i, n in enumerate(gltf.nodes) if n.mesh is not None]
    skin = gltf.skins[gltf.nodes[node].skin]
    inverse_bind = accessor_array(gltf, skin.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
    joint = np.stack([np.linalg.inv(world[node]) @ world[j] @ inverse_bind[k] for k, j in enumerate(skin.joints)])
    out = []
    for primitive in gltf.meshes[gltf.nodes[node].mesh].primitives:
        position = accessor_array(gltf, primitive.attributes.POSITION)
        joints = accessor_array(gltf, primitive.attributes.JOINTS_0).astype(int)
        weights = accessor_array(gltf, primitive.attributes.WEIGHTS_0)
        blended = np.einsum("vk,vkij->vij", weights, joint[joints])
        out.append(np.einsum("vij,vj->vi", blended, np.column_stack([position, np.ones(len(position))]))[:, :3])
    return np.concatenate(out)


@pytest.mark.parametrize("which", ["creature", "half"])
def test_a_model_exports_skinned_as_our_renderer_skins_it(tmp_path, which):
    from preview.model.read import read_model
    from preview.posing.skin import skin_vertices
    from preview.render.motion import model_skin, pose_model

    game = ASSETS / "game"
    model_file = game / "creature.md" if which == "creature" else half_weighted_creature(tmp_path)
    out = tmp_path / "creature.glb"
    proc = run_main("export", f"{game}/creature.dat:MOT_1", "--model", model_file, "-o", out)
    assert proc.returncode == 0, proc.stderr
    assert "21 bones, 600 vertices in 2 meshes, 8 animated channels, 41 frames" in proc.stderr
    assert ("288 of 600 vertices carry no bone weight; they stay at rest" in proc.stderr) == (which == "half")
    gltf = pygltflib.GLTF2().load(str(out))
    model = read_model(model_file.read_bytes(), file=str(model_file))
    skin = model_skin(model, warn=None)
    size = float(np.ptp(skin.positions, axis=0).max())
    np.testing.assert_allclose(gltf_skinned(gltf, None), skin.positions, atol=1e-6 * size)     # the bind pose
    from preview.model.archive import read_member

    motion = read_mot(read_member(f"{game}/creature.dat:MOT_1"))
    frames = np.array([0, 7, 13, 33])        # the walk loops in 40 frames, its body in 20: 20 and 40 look like 0
    matrices, _ = pose_model(motion, model, frames, warn=None)
    ours = skin_vertices(skin, matrices)
    for k, frame in enumerate(frames):
        got = gltf_skinned(gltf, frame / FPS)
        np.testing.assert_allclose(got, ours[k], atol=1e-4 * size, err_msg=f"frame {frame}")
        if k:
            assert np.abs(got - ours[0]).max() > 0.02 * size           # the mesh does move
    if which == "half":
        legs = slice(len(model.meshes[0].positions), None)
        np.testing.assert_allclose(gltf_skinned(gltf, 20 / FPS)[legs], skin.positions[legs], atol=1e-6)
    primitives = gltf.meshes[0].primitives
    uv = np.concatenate([accessor_array(gltf, p.attributes.TEXCOORD_0) for p in primitives])
    np.testing.assert_allclose(uv, np.concatenate([m.uvs for m in model.meshes]), atol=1e-7)
    for p in primitives:
        np.testing.assert_allclose(accessor_array(gltf, p.attributes.WEIGHTS_0).sum(axis=1), 1, atol=1e-6)
        np.testing.assert_allclose(np.linalg.norm(accessor_array(gltf, p.attributes.NORMAL), axis=1), 1, atol=1e-6)
    assert [gltf.materials[p.material].name for p in primitives] == ["texture 0", "texture 1"]
    again = load_skeleton(out, warn=None)
    assert again.names == model.skeleton.names and np.allclose(again.rest, model.skeleton.rest)


def test_export_model_refuses_another_skeleton(tmp_path):
    game = ASSETS / "game"
    proc = run_main("export", f"{game}/creature.dat:MOT_1", "--model", game / "creature.md", "--skeleton",
                    ASSETS / "skeletons" / "wolf.json", "-o", tmp_path / "x.glb")
    assert_one_line_error(proc, "--model", "own skeleton")
    assert not (tmp_path / "x.glb").exists()
