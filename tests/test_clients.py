"""Our files in the clients users open them in: the Khronos glTF-Validator, Blender 3.4 and three.js.

    export --model / the stick figure ──.glb──▶ gltf-validator (Node)  ──▶ no errors, no warnings
                                       ──.glb──▶ Blender (tests/clients/blender_probe.py, one process)
                                       ──.glb──▶ three.js GLTFLoader + SkinnedMesh (tests/clients/three_probe.mjs)
                                                 ──▶ posed vertices, rest pose against our own skinning
    a BVH whose position channels restate the OFFSET ──Blender's importer──▶ bone lengths against our reader's

The clients are installed by the set-up: Debian's ``blender`` and ``nodejs`` packages, and
``npm ci --prefix tests/clients`` (``tests/clients/package-lock.json``: gltf-validator and three). On a
Debian machine a missing client fails its tests with the line that installs it; only where there is no
Debian package manager, so the set-up cannot install them, do they skip.
"""

from __future__ import annotations

import base64
import io
import json
import re
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

from conftest import ROOT, run_main
from preview.mot.read import read_mot
from preview.skeletons.loader import load_skeleton

pytestmark = pytest.mark.slow

CLIENTS = ROOT / "tests" / "clients"
GAME = ROOT / "assets" / "game"
WOLF = ROOT / "assets" / "motions" / "wolf_idle.mot"
POUNCE = ROOT / "assets" / "motions" / "wolf_pounce.mot"      # moves the first bones of any rig
FPS = 30
MODEL_FRAMES = [0, 7, 13, 33]            # the walk loops in 40 frames, its body in 20
FIGURE_FRAMES = [0, 20, 45]
#: How near a client's vertex must be to ours, as a share of the figure's size.
NEAR = 1e-4


def client(program: str, install: str) -> str:
    found = shutil.which(program)
    if found is None:
        if shutil.which("dpkg") is None:
            pytest.skip(f"{program} comes from Debian's packages, and this machine has no dpkg")
        pytest.fail(f"{program} is not installed: {install}")
    return found


def node_packages() -> str:
    node = client("node", "apt-get install nodejs npm")
    for package in ("gltf-validator", "three"):
        if not (CLIENTS / "node_modules" / package / "package.json").is_file():
            pytest.fail(f"{package} is not installed: npm ci --prefix tests/clients")
    return node


# ----------------------------------------------------------------------------------------------
# The files, and what we make of them


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    from support.creature import half_weighted_creature
    from support.rigs import mixamo_rig, sheared_rig

    out = tmp_path_factory.mktemp("clients")
    rig = out / "mixamo_rig.glb"
    rig.write_bytes(b"".join(mixamo_rig().save_to_bytes()))
    sheared = out / "sheared_rig.glb"
    sheared.write_bytes(b"".join(sheared_rig().save_to_bytes()))
    half = half_weighted_creature(out)
    skin = out / "skin.dds"                            # a texture as games keep them: DDS, in BC1 (DXT1) blocks
    Image.fromarray(texture_image()).save(skin, pixel_format="DXT1")
    made = {
        "creature": ("export", f"{GAME}/creature.dat:MOT_1", "--model", GAME / "creature.dat"),
        "half": ("export", f"{GAME}/creature.dat:MOT_1", "--model", half),
        "creature_placed": ("export", f"{GAME}/creature.dat:MOT_1", "--model", GAME / "creature.dat",
                            "--up", "z", "--scale", "0.01"),
        "textured": ("export", f"{GAME}/creature.dat:MOT_1", "--model", GAME / "creature.dat",
                     "--texture", f"0={skin}"),
        "wolf": ("export", WOLF, "--skeleton", ROOT / "assets" / "skeletons" / "wolf.json"),
        "mixamo": ("export", POUNCE, "--skeleton", rig),
        "sheared": ("export", POUNCE, "--skeleton", sheared),
    }
    paths = {}
    for name, args in made.items():
        paths[name] = out / f"{name}.glb"
        proc = run_main(*args, "-o", paths[name], "-q")
        assert proc.returncode == 0, proc.stderr
    paths["wolf_json"] = out / "wolf.gltf"
    assert run_main(*made["wolf"], "-o", paths["wolf_json"], "-q").returncode == 0
    paths["mixamo_rig"], paths["sheared_rig"], paths["half_model"], paths["skin"] = rig, sheared, half, skin
    return paths


def texture_image() -> np.ndarray:
    """A 64 x 64 RGB texture that shows which way up it is: red grows to the right, green downwards."""
    y, x = np.mgrid[0:64, 0:64]
    return np.stack([x * 4, y * 4, ((x // 8 + y // 8) % 2) * 255], axis=-1).astype(np.uint8)


def model_reference(model_file, *, placement=None) -> tuple[np.ndarray, dict[int, np.ndarray], float]:
    """Our own skinning of the creature: (rest (V, 3), {frame: posed (V, 3)}, the figure's size)."""
    from preview.model.archive import read_member
    from preview.model.read import read_model
    from preview.posing.skin import skin_vertices
    from preview.render.motion import model_skin, pose_model

    model = read_model(model_file.read_bytes(), file=str(model_file))
    skin = model_skin(model, warn=None)
    motion = read_mot(read_member(f"{GAME}/creature.dat:MOT_1"))
    matrices, _ = pose_model(motion, model, np.array(MODEL_FRAMES), warn=None)
    rest, posed = skin.positions, skin_vertices(skin, matrices)
    if placement is not None:                 # the placement sits above the roots: it carries the result
        rest, posed = rest @ placement[:3, :3].T + placement[:3, 3], posed @ placement[:3, :3].T + placement[:3, 3]
    return rest, dict(zip(MODEL_FRAMES, posed)), float(np.ptp(rest, axis=0).max())


def figure_reference(skeleton_file, motion_file) -> tuple[np.ndarray, dict, float, dict]:
    """Our stick figure, each vertex carried rigidly by its joint: (rest, {frame: posed}, size, rest joints)."""
    from preview.convert.gltf import stick_figure_mesh
    from preview.posing.pose import Pose
    from preview.posing.posed import motion_pose
    from preview.posing.skin import skin_matrices

    skeleton = load_skeleton(skeleton_file, warn=None)
    motion = read_mot(motion_file.read_bytes())
    frames = np.arange(motion.frame_count)
    pose = Pose.of(skeleton, motion_pose(motion, skeleton, frames, warn=None)[0])
    mesh = stick_figure_mesh(skeleton, pose)
    rest_world = Pose.rest(skeleton).world()[0]
    matrices = skin_matrices(pose[FIGURE_FRAMES].world(), rest_world)
    homogeneous = np.column_stack([mesh["position"], np.ones(len(mesh["position"]))])
    posed = np.einsum("fvij,vj->fvi", matrices[:, mesh["joint"]], homogeneous)[..., :3]
    joints = dict(zip(skeleton.names, Pose.rest(skeleton).joints()[0]))
    return mesh["position"], dict(zip(FIGURE_FRAMES, posed)), float(np.ptp(mesh["position"], axis=0).max()), joints


@pytest.fixture(scope="module")
def references(files):
    creature_placement = load_skeleton(GAME / "creature.md", up="z", scale=0.01, warn=None).world_placement
    return {
        "creature": model_reference(GAME / "creature.md"),
        "textured": model_reference(GAME / "creature.md"),
        "half": model_reference(files["half_model"]),
        "creature_placed": model_reference(GAME / "creature.md", placement=np.asarray(creature_placement)),
        "wolf": figure_reference(ROOT / "assets" / "skeletons" / "wolf.json", WOLF),
        "mixamo": figure_reference(files["mixamo_rig"], POUNCE),
        "sheared": figure_reference(files["sheared_rig"], POUNCE),
    }


GLTF_CHECKED = ["creature", "half", "creature_placed", "textured", "wolf", "mixamo", "sheared"]


def frames_of(name: str) -> list[int]:
    return FIGURE_FRAMES if name in ("wolf", "mixamo", "sheared") else MODEL_FRAMES


def assert_poses_match(result: dict, reference, name: str, client_name: str):
    assert result["ok"], f"{client_name} could not read {name}: {result.get('error')}\n{result.get('traceback', '')}"
    rest, posed, size = reference[:3]
    got = np.array(result["rest"])
    assert got.shape == rest.shape, f"{client_name} made {got.shape[0]} vertices of {name}'s {rest.shape[0]}"
    np.testing.assert_allclose(got, rest, atol=NEAR * size, err_msg=f"{client_name}: {name} at rest")
    for frame in frames_of(name):
        got = np.array(result["posed"][str(frame)])
        np.testing.assert_allclose(got, posed[frame], atol=NEAR * size, err_msg=f"{client_name}: {name}, frame {frame}")
        if frame:
            assert np.abs(got - posed[frames_of(name)[0]]).max() > 0.01 * size      # the mesh does move


# ----------------------------------------------------------------------------------------------
# The Khronos validator


@pytest.fixture(scope="module")
def validated(files):
    node = node_packages()
    names = GLTF_CHECKED + ["wolf_json"]
    proc = subprocess.run([node, CLIENTS / "validate.mjs", *(files[n] for n in names)], capture_output=True,
                          text=True, timeout=300, cwd=CLIENTS)
    assert proc.returncode == 0, proc.stderr
    return dict(zip(names, json.loads(proc.stdout)))


@pytest.mark.parametrize("name", GLTF_CHECKED + ["wolf_json"])
def test_the_khronos_validator_finds_no_errors_or_warnings(validated, name):
    report = validated[name]
    assert report["version"].startswith("2.0.0")
    assert report["errors"] == 0 and report["warnings"] == 0, "\n".join(report["messages"])


def test_the_validator_does_find_what_is_wrong(files, tmp_path):
    node = node_packages()
    broken = tmp_path / "broken.gltf"
    document = json.loads(files["wolf_json"].read_text())
    document["skins"][0]["joints"].append(10_000)                # a joint that is no node
    broken.write_text(json.dumps(document))
    proc = subprocess.run([node, CLIENTS / "validate.mjs", broken], capture_output=True, text=True, timeout=120,
                          cwd=CLIENTS)
    (report,) = json.loads(proc.stdout)
    assert report["errors"] >= 1 and any("UNRESOLVED_REFERENCE" in m for m in report["messages"])


# ----------------------------------------------------------------------------------------------
# Blender 3.4: every Blender check in one process

# Position channels on every joint, each equal to its OFFSET, as some studios write them: Blender's
# importer lets the channel replace the OFFSET, so each bone is its OFFSET long, not twice it.
BVH_JOINTS = {"Hips": (None, (0, 90, 0)), "Spine": ("Hips", (0, 12, 1)), "Head": ("Spine", (0, 40, 0)),
              "LeftLeg": ("Hips", (9, -4, 0)), "LeftFoot": ("LeftLeg", (0, -42, 1))}
BVH_TURNS = [[0] * 15, [0, 10, 5, 20, 0, 15, -10, 30, 0, 40, 0, 0, 0, -30, 10],
             [5, -5, 20, -20, 10, 0, 0, -30, 5, -40, 10, 0, 30, 0, 0]]     # Z X Y degrees, joint by joint
BVH_PARENTS = {name: parent for name, (parent, _) in BVH_JOINTS.items() if parent}


def restated_bvh() -> str:
    def joint(name, depth):
        parent, offset = BVH_JOINTS[name]
        pad, children = "  " * depth, [c for c, (p, _) in BVH_JOINTS.items() if p == name]
        text = [f"{pad}{'JOINT' if parent else 'ROOT'} {name}", pad + "{",
                f"{pad}  OFFSET {' '.join(map(str, offset))}",
                f"{pad}  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
        text += [line for child in children for line in joint(child, depth + 1)]
        text += [f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET 0 8 2", f"{pad}  }}"] if not children else []
        return text + [pad + "}"]

    rows = []
    for f, turns in enumerate(BVH_TURNS):
        values = []
        for k, (_, offset) in enumerate(BVH_JOINTS.values()):
            moved = np.add(offset, (5 * f, f, 0)) if k == 0 else offset       # the hips travel
            values += [*moved, *turns[3 * k:3 * k + 3]]
        rows.append(" ".join(map(str, values)))
    return "\n".join(["HIERARCHY", *joint("Hips", 0), "MOTION", f"Frames: {len(rows)}",
                      "Frame Time: 0.0333333", *rows]) + "\n"


@pytest.fixture(scope="module")
def blender(files, tmp_path_factory):
    program = client("blender", "apt-get install blender")
    work = tmp_path_factory.mktemp("blender")
    bvh = work / "restated.bvh"
    bvh.write_text(restated_bvh())
    jobs = [{"kind": "gltf", "file": str(files[n]), "frames": frames_of(n)} for n in GLTF_CHECKED]
    jobs.append({"kind": "bvh", "file": str(bvh), "frames": [0, 1, 2]})
    (work / "jobs.json").write_text(json.dumps(jobs))
    proc = subprocess.run([program, "-b", "--factory-startup", "--python", CLIENTS / "blender_probe.py", "--",
                           work / "jobs.json", work / "out.json"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0 and (work / "out.json").exists(), proc.stdout[-3000:] + proc.stderr[-3000:]
    results = json.loads((work / "out.json").read_text())
    return {**dict(zip(GLTF_CHECKED, results)), "bvh": (bvh, results[-1])}


@pytest.mark.parametrize("name", GLTF_CHECKED)
def test_blender_poses_our_exports_as_we_skin_them(blender, references, name):
    assert_poses_match(blender[name], references[name], name, "Blender")


def test_blender_builds_a_placed_rig_at_its_rest_pose(blender, references):
    # Mixamo's Armature node (turned −90° about X, scale 0.01) above the skin: the bones stand upright.
    result, joints, size = blender["mixamo"], references["mixamo"][3], references["mixamo"][2]
    for name, head in result["bones"].items():
        np.testing.assert_allclose(head, joints[name], atol=NEAR * size, err_msg=name)
    assert set(result["bones"]) == set(joints)


def test_blender_textures_the_mesh_with_the_given_image(blender, files):
    from preview.model.texture import read_texture

    (name,) = blender["textured"]["images"]              # texture 1 was not given: no image
    assert name == "texture 0" and not blender["creature"]["images"]
    image = blender["textured"]["images"][name]
    assert image["size"] == [64, 64]
    pixels = np.array(image["pixels"]).reshape(64, 64, 4)[::-1]       # Blender keeps the bottom row first
    np.testing.assert_allclose(pixels * 255, read_texture(str(files["skin"])), atol=0.01)


def test_blender_reads_restated_bvh_positions_with_the_bone_lengths_we_read(blender):
    from preview.convert.bvh_motion import encode_bvh_file
    from preview.posing.posed import pose_motion

    path, result = blender["bvh"]
    assert result["ok"], result.get("error")
    said = []
    encoded = encode_bvh_file(path, family="full", warn=said.append)
    skeleton = load_skeleton(path, warn=None)
    ours = pose_motion(encoded.motion, skeleton, warn=None, drawable=False)          # (F, B, 3)
    assert any("replace the OFFSET" in w for w in said), said
    index = {name: b for b, name in enumerate(skeleton.names)}
    for frame in (0, 1, 2):
        heads = {name: np.array(p) for name, p in result["heads"][str(frame)].items()}
        for child, parent in BVH_PARENTS.items():
            theirs = np.linalg.norm(heads[child] - heads[parent])
            mine = np.linalg.norm(ours[frame, index[child]] - ours[frame, index[parent]])
            assert mine == pytest.approx(theirs, rel=1e-5), f"{child} at frame {frame}"
            rest = np.linalg.norm(skeleton.rest[index[child], :3])
            assert theirs == pytest.approx(rest, rel=1e-5), f"{child} at frame {frame}: not its OFFSET long"


# ----------------------------------------------------------------------------------------------
# three.js under Node: GLTFLoader, AnimationMixer, SkinnedMesh.getVertexPosition (applyBoneTransform)


@pytest.fixture(scope="module")
def three(files, tmp_path_factory):
    node = node_packages()
    work = tmp_path_factory.mktemp("three")
    (work / "jobs.json").write_text(json.dumps([{"file": str(files[n]), "frames": frames_of(n)}
                                               for n in GLTF_CHECKED]))
    proc = subprocess.run([node, CLIENTS / "three_probe.mjs", work / "jobs.json", work / "out.json"],
                          capture_output=True, text=True, timeout=300, cwd=CLIENTS)
    assert proc.returncode == 0, proc.stderr
    return dict(zip(GLTF_CHECKED, json.loads((work / "out.json").read_text())))


@pytest.mark.parametrize("name", GLTF_CHECKED)
def test_three_js_poses_our_exports_as_we_skin_them(three, references, name):
    assert_poses_match(three[name], references[name], name, "three.js")


def test_three_js_places_a_placed_rig_at_its_rest_pose(three, references):
    joints, size = references["mixamo"][3], references["mixamo"][2]
    bones = three["mixamo"]["bones"]
    for name, position in joints.items():
        # three.js names a node without the characters its property paths reserve ("mixamorig:Hips" → …Hips).
        np.testing.assert_allclose(bones[re.sub(r"[\[\]\.:/]", "", name.replace(" ", "_"))], position,
                                   atol=NEAR * size, err_msg=name)


def test_three_js_maps_the_given_image_with_the_file_uvs(three, files):
    from preview.model.read import read_model
    from preview.model.texture import read_texture

    meshes = three["textured"]["materials"]
    assert [m["material"] for m in meshes] == ["texture 0", "texture 1"] and meshes[1]["map"] is None
    assert all(m["map"] is None for m in three["creature"]["materials"])
    got = np.asarray(Image.open(io.BytesIO(base64.b64decode(meshes[0]["map"]["base64"]))).convert("RGBA"))
    np.testing.assert_array_equal(got, read_texture(str(files["skin"])))
    model = read_model((GAME / "creature.md").read_bytes(), file="creature.md")
    for mesh, theirs in zip(model.meshes, meshes):
        np.testing.assert_allclose(np.reshape(theirs["uv"], (-1, 2)), mesh.uvs, atol=1e-7)
        assert theirs["vertexColors"]                      # the image multiplies the vertex colours
