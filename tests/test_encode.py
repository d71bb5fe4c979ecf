"""`mot-preview encode`: BVH motion into .mot, checked against the BVH's own forward kinematics.

The expected joint positions come from a forward kinematics written here from the BVH convention
(local = T(offset + position channels) · R_c1 · R_c2 · R_c3 in the listed channel order, degrees),
with plain numpy rotation matrices: not preview.posing.pose, not scipy.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from conftest import assert_one_line_error, run_main
from preview.convert.bvh_motion import encode_bvh, encode_bvh_file
from preview.convert.encode import EncodeError
from preview.mot.read import read_mot
from preview.skeletons.bvh import parse_bvh, parse_bvh_motion
from preview.skeletons.schema import parse_skeleton

# name, parent, offset, channels (a spread of rotation orders, as exporters write them)
WALKER = [
    ("Hips", None, (0, 90, 0), "Xposition Yposition Zposition Zrotation Xrotation Yrotation"),
    ("Spine", "Hips", (0, 12, 1), "Zrotation Yrotation Xrotation"),
    ("Head", "Spine", (0, 40, 0), "Yrotation Xrotation Zrotation"),
    ("LeftUpLeg", "Hips", (9, -4, 0), "Xrotation Yrotation Zrotation"),
    ("LeftLeg", "LeftUpLeg", (0, -42, 1), "Zrotation Xrotation Yrotation"),
    ("RightUpLeg", "Hips", (-9, -4, 0), "Zrotation Yrotation Xrotation"),
    ("RightLeg", "RightUpLeg", (0, -42, 1), "Xrotation Zrotation Yrotation"),
]


def walk_values(frames: int, rate: float, joints=WALKER) -> np.ndarray:
    """A walk: the hips travel and bob, every joint swings on all its axes, the spine turns past ±180°."""
    t = np.arange(frames)[:, None] / rate
    columns = []
    for k, (name, _, _, channels) in enumerate(joints):
        for c, channel in enumerate(channels.split()):
            if channel == "Xposition":
                columns.append(60 * t[:, 0])
            elif channel == "Yposition":
                columns.append(3 * np.sin(2 * math.pi * 2 * t[:, 0]))
            elif channel == "Zposition":
                columns.append(2 * np.cos(2 * math.pi * t[:, 0]))
            elif name == "Spine" and channel == "Yrotation":
                columns.append(150 + 100 * t[:, 0])             # wraps through 180 degrees
            else:
                columns.append((25 + 7 * k) * np.sin(2 * math.pi * (1 + 0.3 * c) * t[:, 0] + k + c))
    return np.column_stack(columns)


def bvh_text(values: np.ndarray, rate: float, joints=WALKER, one_line: bool = False) -> str:
    children = {}
    for name, parent, _, _ in joints:
        children.setdefault(parent, []).append(name)
    spec = {j[0]: j for j in joints}
    lines = ["HIERARCHY"]

    def emit(name, depth):
        _, parent, offset, channels = spec[name]
        pad = "  " * depth
        lines.append(f"{pad}{'ROOT' if parent is None else 'JOINT'} {name}")
        lines.append(pad + "{")
        lines.append(f"{pad}  OFFSET {offset[0]} {offset[1]} {offset[2]}")
        lines.append(f"{pad}  CHANNELS {len(channels.split())} {channels}")
        for child in children.get(name, []):
            emit(child, depth + 1)
        if name not in children:
            lines.extend([f"{pad}  End Site", pad + "  {", f"{pad}    OFFSET 0 -5 0", pad + "  }"])
        lines.append(pad + "}")

    emit(children[None][0], 0)
    lines += ["MOTION", f"Frames: {len(values)}", f"Frame Time: {1 / rate:.7f}"]
    lines += [" ".join(f"{v:.6f}" for v in row) for row in values]
    return (" " if one_line else "\n").join(lines) + "\n"


def axis_matrix(axis: str, degrees: np.ndarray) -> np.ndarray:
    a = np.radians(degrees)
    c, s, o, z = np.cos(a), np.sin(a), np.ones_like(a), np.zeros_like(a)
    rows = {"X": [[o, z, z], [z, c, -s], [z, s, c]],
            "Y": [[c, z, s], [z, o, z], [-s, z, c]],
            "Z": [[c, -s, z], [s, c, z], [z, z, o]]}[axis]
    return np.moveaxis(np.array(rows), (0, 1), (-2, -1))        # (F, 3, 3)


def bvh_fk(values: np.ndarray, joints=WALKER, replace: bool = False) -> dict[str, np.ndarray]:
    """World positions (F, 3) of every joint, straight from the BVH convention; ``replace``: a position
    channel replaces the OFFSET on its axis (Blender's reading) instead of adding to it."""
    frames = len(values)
    world = {}
    column = 0
    for name, parent, offset, channels in joints:
        local = np.repeat(np.eye(4)[None], frames, axis=0)
        local[:, :3, 3] = offset
        rotation = np.repeat(np.eye(3)[None], frames, axis=0)
        for channel in channels.split():
            v = values[:, column]
            column += 1
            if channel.endswith("position"):
                local[:, "XYZ".index(channel[0]), 3] = v + (0 if replace else local[:, "XYZ".index(channel[0]), 3])
            else:
                rotation = rotation @ axis_matrix(channel[0], v)
        local[:, :3, :3] = rotation
        world[name] = local if parent is None else world[parent] @ local
    return {name: m[:, :3, 3] for name, m in world.items()}


def figure_height(joints=WALKER) -> float:
    rest = bvh_fk(np.zeros((1, sum(len(j[3].split()) for j in joints))), joints)
    return float(np.ptp(np.concatenate(list(rest.values())), axis=0).max())


@pytest.fixture
def walk(tmp_path):
    values = walk_values(90, 30.0)
    path = tmp_path / "walk.bvh"
    path.write_text(bvh_text(values, 30.0))
    return path, values


def dumped_joints(mot, bvh) -> dict[str, np.ndarray]:
    proc = run_main("dump", mot, "--skeleton", bvh)
    assert proc.returncode == 0, proc.stderr
    return {j["name"]: np.array(j["positions"], dtype=np.float64) for j in json.loads(proc.stdout)["joints"]}


@pytest.mark.parametrize("family, bound", [("full", 1e-6), ("auto", 2e-4), ("semi", 2e-4), ("quantized", 2e-2)])
def test_dump_of_the_encoded_motion_is_the_bvh_forward_kinematics(walk, tmp_path, family, bound):
    path, values = walk
    out = tmp_path / "walk.mot"
    proc = run_main("encode", path, "-o", out, "--family", family)
    assert proc.returncode == 0, proc.stderr
    expected, got = bvh_fk(values), dumped_joints(out, path)
    worst = max(np.linalg.norm(got[name] - expected[name], axis=1).max() for name in expected)
    assert worst / figure_height() < bound, (family, worst / figure_height())
    assert len(got["Hips"]) == len(values)                       # every frame, 30 fps in, 30 fps out
    assert json.loads(out.with_name("walk.mot.json").read_text()) == {
        name: i - 1 for i, (name, *_) in enumerate(WALKER)}


def test_auto_keeps_every_curve_within_max_error(walk):
    path, _ = walk
    tight = encode_bvh_file(path, family="auto", max_error=1e-4)
    loose = encode_bvh_file(path, family="auto", max_error=0.05)
    assert tight.worst <= 1e-4 and loose.worst <= 0.05
    assert loose.families.get("quantized", 0) > tight.families.get("quantized", 0)
    size = lambda e: len(e.data)  # noqa: E731
    assert size(loose) < size(tight) < size(encode_bvh_file(path, family="full"))
    assert {c.family for c in read_mot(loose.data).curves} <= {"quantized", "semi", "full", "single"}


def test_angles_are_continuous_through_a_half_turn(walk):
    path, _ = walk
    encoded = encode_bvh_file(path, family="full")
    rotations = [c for c in encoded.motion.curves if c.channel_name.startswith("rotation")]
    steps = np.abs(np.diff(np.array([c.values for c in rotations]), axis=1))
    assert steps.max() < math.pi / 2                          # no 2π jumps, no flips to the other triple
    turn = [c for c in rotations if c.bone == 0 and c.channel_name == "rotation.y"][0]
    assert np.ptp(turn.values) > math.radians(290)            # 150° to 450°: through 180° without wrapping
    assert np.abs(np.diff(turn.values)).max() < math.radians(4)


def test_a_60_fps_source_is_resampled_to_30(tmp_path):
    values = walk_values(121, 60.0)
    path, out = tmp_path / "fast.bvh", tmp_path / "fast.mot"
    path.write_text(bvh_text(values, 60.0))
    assert run_main("encode", path, "-o", out, "--family", "full").returncode == 0
    expected, got = bvh_fk(values[::2]), dumped_joints(out, path)
    assert len(got["Head"]) == 61
    for name in expected:
        np.testing.assert_allclose(got[name], expected[name], atol=1e-4 * figure_height())


def test_constant_channels_become_single_pose_records_or_nothing(tmp_path):
    values = walk_values(30, 30.0)
    values[:, 6:9] = 0.0                        # the spine does not move: rest pose, no curve
    values[:, 9:12] = (12.5, 0, -7)              # the head holds a constant angle: single-pose records
    path = tmp_path / "still.bvh"
    path.write_text(bvh_text(values, 30.0))
    curves = encode_bvh_file(path).motion.curves
    assert not [c for c in curves if c.bone == 0]
    head = [c for c in curves if c.bone == 1]
    assert head and all(c.family == "single" for c in head)


def many_joints(count: int, animated) -> list:
    joints = [("root", None, (0, 0, 0), "Xposition Yposition Zposition Zrotation Xrotation Yrotation")]
    for i in range(1, count):
        joints.append((f"j{i}", "root" if i % 10 == 1 else f"j{i - 1}", (0, 1, 0),
                       "Zrotation Xrotation Yrotation"))
    values = np.zeros((10, sum(len(j[3].split()) for j in joints)))
    for i in animated:
        values[:, 6 + 3 * (i - 1)] = np.linspace(0, 30, 10)       # Zrotation of joint i
    return joints, values


def test_150_joints_keep_their_first_129_and_say_so(tmp_path):
    joints, values = many_joints(150, animated=[1, 50, 127, 140])
    path = tmp_path / "big.bvh"
    path.write_text(bvh_text(values, 30.0, joints))
    said = []
    encoded = encode_bvh_file(path, warn=said.append)
    assert len(encoded.motion.curves) == 3                      # joints 1, 50, 127 (.mot 0, 49, 126)
    assert any("1 animated joints have no .mot index" in line and "'j140'" in line for line in said)
    assert any("21 of 150 joints get no .mot index" in line for line in said)


def test_too_many_curves_is_one_clear_error(tmp_path):
    joints, values = many_joints(100, animated=[])
    values[:, 6:] = np.linspace(0, 40, 10)[:, None] * np.arange(1, values.shape[1] - 5)   # all 297 rotate
    path = tmp_path / "busy.bvh"
    path.write_text(bvh_text(values, 30.0, joints))
    proc = run_main("encode", path, "-o", tmp_path / "busy.mot")
    assert_one_line_error(proc, str(path), "curves", "at most 254", "--index-map")
    assert not (tmp_path / "busy.mot").exists()


def test_a_bvh_of_more_channels_than_a_mot_holds_still_previews(tmp_path):
    joints, values = many_joints(100, animated=[])
    values[:, 6:] = np.linspace(0, 40, 10)[:, None] * np.linspace(0.1, 1, values.shape[1] - 6)   # 297 rotate
    path = tmp_path / "busy.bvh"
    path.write_text(bvh_text(values, 30.0, joints))
    proc = run_main("dump", path)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    got = {j["name"]: np.array(j["positions"]) for j in doc["joints"]}
    expected = bvh_fk(np.round(values, 6), joints)
    for name in expected:
        np.testing.assert_allclose(got[name], expected[name], atol=1e-5, err_msg=name)
    assert len(encode_bvh_file(path, family="full", written=False).motion.curves) == 297
    with pytest.raises(EncodeError, match="at most 254"):
        encode_bvh_file(path, family="full")


def test_a_hierarchy_on_one_line_parses(tmp_path):
    values = walk_values(3, 30.0)
    skeleton, motion = parse_bvh_motion(bvh_text(values, 30.0, one_line=True))
    assert [b["name"] for b in skeleton["bones"]] == [b["name"] for b in parse_bvh(bvh_text(values, 30.0))["bones"]]
    np.testing.assert_allclose(motion.values, np.round(values, 6))


@pytest.mark.parametrize("change, needles", [
    (lambda t: t.replace("Frames: 90", "Frames: 91") + "1 2 3", ["2163 numbers", "91 frames of 24 channels need 2184"]),
    (lambda t: t.replace("Frame Time:", "Frame Tim:"), ["Frame Time"]),
    (lambda t: t.split("MOTION")[0], ["no MOTION section"]),
    (lambda t: t.replace("\n0.000000 ", "\nabc ", 1), ["'abc'", "MOTION line 52, frame 0"]),
])
def test_bad_motion_sections_are_one_line(walk, tmp_path, change, needles):
    path, _ = walk
    path.write_text(change(path.read_text()))
    assert_one_line_error(run_main("encode", path, "-o", tmp_path / "o.mot"), str(path), *needles)


def test_a_motion_cut_mid_frame_names_the_line_and_the_frame(walk, tmp_path):
    path, values = walk
    lines = path.read_text().splitlines()
    first = lines.index("Frame Time: 0.0333333") + 2                 # 1-based number of frame 0's line
    assert lines[first - 1].split()[0] == f"{values[0, 0]:.6f}"
    cut = lines[:first - 1 + 40]                                       # frames 0..39 whole
    cut.append(" ".join(lines[first - 1 + 40].split()[:19]))           # frame 40: 19 of its 24 numbers
    path.write_text("\n".join(cut) + "\n")
    assert_one_line_error(run_main("encode", path, "-o", tmp_path / "o.mot"), str(path),
                          f"MOTION line {first + 40}", "the numbers stop in frame 40 after 19 of its 24 channels",
                          "979 numbers", "90 frames of 24 channels need 2160")
    # Frames laid out over two lines each: the line is still where the numbers stop.
    halves = [part for line in lines[first - 1:first + 9] for part in (line.split()[:12], line.split()[12:])]
    path.write_text("\n".join(lines[:first - 1] + [" ".join(h) for h in halves[:-1]]) + "\n")
    assert_one_line_error(run_main("encode", path, "-o", tmp_path / "o.mot"), f"MOTION line {first - 1 + 19}",
                          "the numbers stop in frame 9 after 12 of its 24 channels")
    path.write_text("\n".join(lines) + "\n1 2 3\n")
    assert_one_line_error(run_main("encode", path, "-o", tmp_path / "o.mot"), f"MOTION line {len(lines) + 1}",
                          "numbers go on past the 90 frames announced")


def test_a_frame_count_that_disagrees_with_whole_frames_is_a_warning(walk, tmp_path):
    path, values = walk
    path.write_text(path.read_text().replace("Frames: 90", "Frames: 120"))
    proc = run_main("encode", path, "-o", tmp_path / "o.mot")
    assert proc.returncode == 0 and "'Frames: 120' but the MOTION section holds 90 frames" in proc.stderr
    assert read_mot(tmp_path / "o.mot").frame_count == 90


def test_library_call_on_the_parsed_hierarchy(walk):
    path, values = walk
    obj, motion = parse_bvh_motion(path.read_text())
    encoded = encode_bvh(parse_skeleton(obj), motion, family="full")
    assert encoded.motion.frame_count == len(values) and encoded.joint_error < 1e-6
    with pytest.raises(EncodeError):
        encode_bvh(parse_skeleton(obj), motion, fps=0)


def test_a_bvh_previews_its_own_motion(walk, tmp_path):
    from PIL import Image

    path, values = walk
    out = tmp_path / "walk.gif"
    proc = run_main(path, "-o", out, "--size", "64x64", "--end", "9", "-q")
    assert proc.returncode == 0, proc.stderr
    with Image.open(out) as gif:
        assert gif.n_frames == 10


# Position channels on every joint, each equal to the joint's OFFSET (as some studios' exporters write
# them); the root's channel is where the hips are, OFFSET included.
RESTATED = [(name, parent, offset, "Xposition Yposition Zposition " + " ".join(channels.split()[-3:]))
            for name, parent, offset, channels in WALKER]


def restated_values(frames: int) -> np.ndarray:
    values = walk_values(frames, 30.0, RESTATED)
    for k, (_, _, offset, _) in enumerate(RESTATED):
        values[:, 6 * k:6 * k + 3] = offset
    values[:, 0] += np.linspace(0, 50, frames)                    # the hips travel and bob about the OFFSET
    values[:, 1] += 2 * np.sin(np.linspace(0, 6, frames))
    return values


def encoded_joints(path, **keywords) -> tuple[dict[str, np.ndarray], list[str]]:
    from preview.posing.posed import pose_motion

    said = []
    encoded = encode_bvh_file(path, family="full", warn=said.append, **keywords)
    skeleton = parse_skeleton(parse_bvh(path.read_text()))
    joints = pose_motion(encoded.motion, skeleton, warn=None, drawable=False)
    return {name: joints[:, b] for b, name in enumerate(skeleton.names)}, said


def test_position_channels_that_restate_the_offset_replace_it(tmp_path):
    values = restated_values(20)
    path = tmp_path / "restated.bvh"
    path.write_text(bvh_text(values, 30.0, RESTATED))
    joints, said = encoded_joints(path)
    expected = bvh_fk(values, RESTATED, replace=True)
    for name in expected:
        np.testing.assert_allclose(joints[name], expected[name], atol=1e-4, err_msg=name)
    # Bone lengths are the OFFSETs' (as Blender shows them), the hips at their channel's height, not twice it.
    for name, parent, offset, _ in RESTATED[1:]:
        np.testing.assert_allclose(np.linalg.norm(joints[name] - joints[parent], axis=1), np.linalg.norm(offset),
                                   rtol=1e-6, err_msg=name)
    assert abs(joints["Hips"][0, 1] - 90) < 1e-4
    assert len(said) == 1 and "7 of 7 joints" in said[0] and "replace the OFFSET" in said[0], said
    assert "--bvh-positions add" in said[0] and str(path) in said[0]


def test_bvh_positions_add_overrides_the_detection(tmp_path):
    values = restated_values(10)
    path = tmp_path / "restated.bvh"
    path.write_text(bvh_text(values, 30.0, RESTATED))
    joints, said = encoded_joints(path, positions="add")
    expected = bvh_fk(values, RESTATED)                            # every bone twice its OFFSET
    for name in expected:
        np.testing.assert_allclose(joints[name], expected[name], atol=1e-4, err_msg=name)
    assert abs(joints["Hips"][0, 1] - 180) < 1e-4 and not said
    proc = run_main("encode", path, "-o", tmp_path / "o.mot", "--bvh-positions", "add", "-q")
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    proc = run_main("encode", path, "-o", tmp_path / "o.mot", "--bvh-positions", "both")
    assert proc.returncode == 2 and "invalid choice" in proc.stderr


def test_channels_about_zero_are_added_with_a_warning_and_zero_offsets_need_none(walk, tmp_path):
    path, values = walk                                            # the hips' OFFSET is 90 high, channels bob about 0
    joints, said = encoded_joints(path)
    assert abs(joints["Hips"][0, 1] - (90 + values[0, 1])) < 1e-4
    assert len(said) == 1 and "are added to it" in said[0] and "'Hips'" in said[0]
    assert "--bvh-positions replace" in said[0]
    joints_, values_ = many_joints(3, animated=[1])                # a zero root OFFSET: both readings agree
    still = tmp_path / "zero.bvh"
    still.write_text(bvh_text(values_, 30.0, joints_))
    assert encoded_joints(still)[1] == []


def test_dump_of_a_bvh_alone_gives_its_joints_as_its_own_forward_kinematics(walk):
    path, values = walk
    proc = run_main("dump", path)
    assert proc.returncode == 0, proc.stderr
    joints = {j["name"]: np.array(j["positions"]) for j in json.loads(proc.stdout)["joints"]}
    expected = bvh_fk(np.round(values, 6))
    for name in expected:
        np.testing.assert_allclose(joints[name], expected[name], atol=1e-4 * figure_height(), err_msg=name)
