"""Skeleton files: parsing, ordering, index lookup, sides and colours, every validation error."""

from __future__ import annotations

import copy
import json
import math
import os
import random
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from preview.errors import SkeletonError
from preview.posing.pose import joint_positions, local_matrices, world_matrices
from preview.skeletons.limits import MAX_BONES, MAX_SKELETON_BYTES, NO_INDEX
from preview.skeletons.loader import load_skeleton
from preview.skeletons.schema import parse_skeleton
from preview.skeletons.skeleton import SIDE_COLORS, guess_side

ROOT = Path(__file__).resolve().parent.parent
SCHEMA = ROOT / "preview" / "skeletons" / "skeleton.schema.json"
ASSETS = ROOT / "assets" / "skeletons"

EXAMPLE = """{"name": "wolf",
 "bones": [
   {"name": "root",  "index": -1, "parent": null,   "translation": [0, 0, 0]},
   {"name": "spine", "index": 0,  "parent": "root", "translation": [0, 0.6, 0],
    "rotation": [0, 0, 0], "scale": [1, 1, 1]}]}
"""


def bone(name, parent, translation=(0.0, 0.0, 0.0), **extra) -> dict:
    return {"name": name, "parent": parent, "translation": list(translation), **extra}


def three_bones() -> dict:
    return {"name": "t", "bones": [
        bone("root", None, index=-1),
        bone("spine", "root", (0, 0.5, 0), index=0),
        bone("head", "spine", (0, 0.3, 0), index=1),
    ]}


def load_text(tmp_path, text: str | bytes):
    path = tmp_path / "s.json"
    if isinstance(text, str):
        text = text.encode()
    path.write_bytes(text)
    return load_skeleton(path)


def rest_positions(skeleton) -> np.ndarray:
    """(B, 3) joint positions of the rest pose."""
    return joint_positions(world_matrices(local_matrices(skeleton.rest[None]), skeleton.parents))[0]


# --------------------------------------------------------------------------
# The happy path.


def test_example_file_gives_the_documented_arrays(tmp_path):
    s = load_text(tmp_path, EXAMPLE)
    assert s.name == "wolf"
    assert s.names == ["root", "spine"]
    assert s.parents.dtype == np.int64 and s.parents.tolist() == [-1, 0]
    assert s.indices.dtype == np.int64 and s.indices.tolist() == [-1, 0]
    assert s.rest.dtype == np.float64 and s.rest.shape == (2, 9)
    np.testing.assert_array_equal(s.rest[0], [0, 0, 0, 0, 0, 0, 1, 1, 1])
    np.testing.assert_array_equal(s.rest[1], [0, 0.6, 0, 0, 0, 0, 1, 1, 1])
    assert s.sides == ["centre", "centre"]
    np.testing.assert_array_equal(s.colors, [SIDE_COLORS["centre"]] * 2)
    assert np.isnan(s.radii).all() and s.radii.shape == (2,)
    assert s.units is None and len(s) == 2


def test_arrays_are_read_only():
    s = parse_skeleton(three_bones())
    with pytest.raises(ValueError):
        s.rest[0, 0] = 1.0


def test_optional_fields_are_read():
    obj = {"name": "t", "units": "metres", "up": "y", "bones": [
        bone("root", None, (1, 2, 3), rotation=[0.1, 0.2, 0.3], scale=[2, 3, 4], radius=0.05),
        bone("tip", "root", color="#ff8000", side="left"),
    ]}
    s = parse_skeleton(obj)
    np.testing.assert_array_equal(s.rest[0], [1, 2, 3, 0.1, 0.2, 0.3, 2, 3, 4])
    assert s.radii[0] == 0.05 and np.isnan(s.radii[1])
    assert s.indices.tolist() == [NO_INDEX, NO_INDEX]
    np.testing.assert_allclose(s.colors[1], [1.0, 128 / 255, 0.0])
    assert s.sides == ["centre", "left"]
    assert s.units == "metres"


def test_file_order_is_kept_when_it_is_already_parents_first():
    obj = {"name": "t", "bones": [bone("root", None), bone("a", "root"), bone("b", "root"),
                                  bone("a1", "a"), bone("c", "root")]}
    assert parse_skeleton(obj).names == ["root", "a", "b", "a1", "c"]


def test_children_listed_before_parents_are_moved_after_them_and_siblings_keep_file_order():
    obj = {"name": "t", "bones": [bone("a1", "a"), bone("c", "root"), bone("a", "root"), bone("root", None)]}
    s = parse_skeleton(obj)
    # root first; its children c, a in file order; a1 as soon as its parent is placed.
    assert s.names == ["root", "c", "a", "a1"]
    assert s.parents.tolist() == [-1, 0, 0, 2]


def test_bones_in_any_order_give_the_same_skeleton():
    obj = {"name": "t", "bones": [
        bone("root", None, (0, 1, 0), index=-1, rotation=[0, 0, 0.5]),
        bone("spine", "root", (0, 0.5, 0), index=0, rotation=[0.3, 0, 0]),
        bone("arm_l", "spine", (0.2, 0.3, 0), index=1, scale=[2, 1, 1]),
        bone("hand_l", "arm_l", (0.3, 0, 0), index=2),
        bone("arm_r", "spine", (-0.2, 0.3, 0), index=3),
        bone("hand_r", "arm_r", (-0.3, 0, 0)),
    ]}
    reference = parse_skeleton(obj)
    expected = dict(zip(reference.names, rest_positions(reference)))
    rng = random.Random(7)
    for _ in range(5):
        shuffled = copy.deepcopy(obj)
        rng.shuffle(shuffled["bones"])
        s = parse_skeleton(shuffled)
        assert sorted(s.names) == sorted(reference.names)
        for i, name in enumerate(s.names):
            j = reference.names.index(name)
            np.testing.assert_array_equal(s.rest[i], reference.rest[j])
            assert s.indices[i] == reference.indices[j]
            parent = s.names[s.parents[i]] if s.parents[i] >= 0 else None
            assert parent == (reference.names[reference.parents[j]] if reference.parents[j] >= 0 else None)
        for name, position in zip(s.names, rest_positions(s)):
            np.testing.assert_allclose(position, expected[name], atol=1e-12)


def test_index_lookup():
    obj = three_bones()
    obj["bones"].insert(0, bone("tip", "head"))  # no index: must not answer for NO_INDEX
    s = parse_skeleton(obj)
    assert s.names == ["root", "spine", "head", "tip"]
    assert s.bone_for_index(-1) == 0
    assert s.bone_for_index(1) == 2
    assert s.bone_for_index(5) is None
    assert s.bone_for_index(NO_INDEX) is None
    np.testing.assert_array_equal(s.bones_for_indices([[0, 7], [-1, NO_INDEX]]), [[1, -1], [0, -1]])


def test_index_lookup_without_any_indexed_bone():
    s = parse_skeleton({"name": "t", "bones": [bone("root", None)]})
    assert s.bone_for_index(-1) is None


@pytest.mark.slow
def test_ten_thousand_bone_chain_listed_backwards_parses():
    # Recursion (a depth-first sort, or a recursive parent walk) would hit
    # Python's limit of ~1000 frames long before this.
    n = 10_000
    bones = [bone(f"b{i}", f"b{i - 1}" if i else None, (0, 1, 0)) for i in range(n)]
    s = parse_skeleton({"name": "chain", "bones": bones[::-1]})
    assert s.names[:3] == ["b0", "b1", "b2"] and s.names[-1] == f"b{n - 1}"
    np.testing.assert_array_equal(s.parents, np.arange(n) - 1)


# --------------------------------------------------------------------------
# Sides and colours.


@pytest.mark.parametrize("name", ["l_arm", "arm_l", "arm.L", "Arm_L", "L_Hand", "LeftArm", "leftarm", "left",
                                  "hand_left", "Bip01 L Thigh", "LThigh", "mixamorig:LeftUpLeg", "front_upper_l",
                                  "LEFTARM", "leg-l"])
def test_left_names(name):
    assert guess_side(name) == "left"


@pytest.mark.parametrize("name", ["r_arm", "arm_r", "arm.R", "R_Hand", "RightArm", "rightarm", "hand_right",
                                  "Bip01 R Thigh", "RThigh", "hind_foot_r"])
def test_right_names(name):
    assert guess_side(name) == "right"


@pytest.mark.parametrize("name", ["leg", "lower_leg", "Lower", "LowerLeg", "lip", "Leg", "rib", "ribcage",
                                  "upright", "bright", "root", "spine", "pelvis", "l_r", "LeftRight", "tail1", ""])
def test_centre_names(name):
    assert guess_side(name) == "centre"


def test_colours_follow_the_side_unless_given():
    obj = {"name": "t", "bones": [
        bone("root", None), bone("arm_l", "root"), bone("arm_r", "root"),
        bone("odd", "root", side="right"), bone("thumb_l", "root", color=[0.1, 0.2, 0.3]),
        bone("thumb_r", "root", side="left", color="#000000"),
    ]}
    s = parse_skeleton(obj)
    assert s.sides == ["centre", "left", "right", "right", "left", "left"]
    np.testing.assert_array_equal(s.colors[:4], [SIDE_COLORS[k] for k in ("centre", "left", "right", "right")])
    np.testing.assert_array_equal(s.colors[4:], [[0.1, 0.2, 0.3], [0, 0, 0]])


def test_side_palette_is_three_distinct_colours_in_range():
    colors = np.array([SIDE_COLORS[k] for k in ("left", "right", "centre")])
    assert ((colors >= 0) & (colors <= 1)).all()
    assert min(np.abs(a - b).sum() for i, a in enumerate(colors) for b in colors[i + 1:]) > 0.5


# --------------------------------------------------------------------------
# to_json.


def test_to_json_round_trips_and_is_minimal():
    obj = {"name": "t", "units": "metres", "bones": [
        bone("root", None, (0, 1, 0), index=-1, rotation=[0.1, 0, 0]),
        bone("arm_l", "root", (0.25, 0.5, 0), index=3, scale=[1, 2, 1], radius=0.1),
        bone("tip", "arm_l", (0.5, 0, 0), side="left", color="#102030"),
    ]}
    s = parse_skeleton(obj)
    out = s.to_json()
    jsonschema.validate(out, json.loads(SCHEMA.read_text()))
    back = parse_skeleton(json.loads(json.dumps(out)))
    assert back.names == s.names and back.units == "metres"
    for field in ("parents", "indices", "rest", "colors", "radii"):
        np.testing.assert_array_equal(getattr(back, field), getattr(s, field))
    assert back.sides == s.sides
    root, arm, tip = out["bones"]
    assert "rotation" in root and "scale" not in root and "index" not in tip
    assert "side" not in arm and "color" not in arm  # both implied by the name
    assert tip["side"] == "left" and tip["color"] == pytest.approx([16 / 255, 32 / 255, 48 / 255])


# --------------------------------------------------------------------------
# Validation: each error with its JSON path.


def set_in(path: list, value):
    def mutate(obj):
        *head, last = path
        target = obj
        for key in head:
            target = target[key]
        target[last] = value
    return mutate


def remove(path: list):
    def mutate(obj):
        *head, last = path
        target = obj
        for key in head:
            target = target[key]
        del target[last]
    return mutate


def append(*bones):
    def mutate(obj):
        obj["bones"].extend(bones)
    return mutate


INVALID = {
    "name missing": (remove(["name"]), "$", "missing key 'name'"),
    "bones not a list": (set_in(["bones"], {}), "$.bones", "expected an array"),
    "no bones": (set_in(["bones"], []), "$.bones", "at least 1"),
    "unknown top-level key": (set_in(["bone"], []), "$", "did you mean 'bones'"),
    "up neither y nor z": (set_in(["up"], "x"), "$.up", "expected one of 'y', 'z'"),
    "units not a string": (set_in(["units"], 1), "$.units", "expected a string"),
    "bone not an object": (set_in(["bones", 1], "spine"), "$.bones[1]", "expected an object"),
    "name not a string": (set_in(["bones", 1, "name"], 3), "$.bones[1].name", "expected a string"),
    "empty name": (set_in(["bones", 1, "name"], ""), "$.bones[1].name", "must not be empty"),
    "blank name": (set_in(["bones", 2, "name"], "  "), "$.bones[2].name", "must not be empty"),
    "parent missing": (remove(["bones", 1, "parent"]), "$.bones[1]", "missing key 'parent'"),
    "parent not a string": (set_in(["bones", 1, "parent"], 0), "$.bones[1].parent", "expected a string or null"),
    "translation missing": (remove(["bones", 2, "translation"]), "$.bones[2]", "missing key 'translation'"),
    "translation a string": (set_in(["bones", 1, "translation"], "0 0 0"), "$.bones[1].translation",
                             "expected an array"),
    "translation too short": (set_in(["bones", 1, "translation"], [0, 1]), "$.bones[1].translation",
                              "exactly 3 numbers, found 2"),
    "rotation too long": (set_in(["bones", 2, "rotation"], [0, 0, 0, 0]), "$.bones[2].rotation",
                          "exactly 3 numbers, found 4"),
    "scale element a string": (set_in(["bones", 1, "scale"], [1, "1", 1]), "$.bones[1].scale[1]",
                               "expected a number, found the string"),
    "boolean as a number": (set_in(["bones", 1, "translation"], [True, 0, 0]), "$.bones[1].translation[0]",
                            "found true"),
    "typo in a key": (set_in(["bones", 2, "rotaton"], [0, 0, 0]), "$.bones[2]", "did you mean 'rotation'"),
    "index fractional": (set_in(["bones", 1, "index"], 1.5), "$.bones[1].index", "expected an integer or null"),
    "index past a signed byte": (set_in(["bones", 1, "index"], 128), "$.bones[1].index", "at most 127"),
    "index below the root's": (set_in(["bones", 1, "index"], -2), "$.bones[1].index", "at least -1"),
    "colour out of range": (set_in(["bones", 1, "color"], [0.5, 1.5, 0]), "$.bones[1].color[1]", "at most 1"),
    "colour too short": (set_in(["bones", 1, "color"], [0.5, 0.5]), "$.bones[1].color", "exactly 3"),
    "colour bad hex": (set_in(["bones", 1, "color"], "#12345"), "$.bones[1].color", "#rrggbb"),
    "colour a number": (set_in(["bones", 1, "color"], 7), "$.bones[1].color", "expected an array or a string"),
    "side misspelt": (set_in(["bones", 1, "side"], "center"), "$.bones[1].side", "'left', 'right', 'centre'"),
    "radius zero": (set_in(["bones", 1, "radius"], 0), "$.bones[1].radius", "more than 0"),
    "radius negative": (set_in(["bones", 1, "radius"], -1.0), "$.bones[1].radius", "more than 0"),
    "NaN translation": (set_in(["bones", 2, "translation"], [0, math.nan, 0]), "$.bones[2].translation[1]",
                        "finite number, found NaN"),
    "infinite rotation": (set_in(["bones", 1, "rotation"], [0, 0, -math.inf]), "$.bones[1].rotation[2]",
                          "finite number, found -Infinity"),
    "NaN scale": (set_in(["bones", 1, "scale"], [math.nan, 1, 1]), "$.bones[1].scale[0]", "found NaN"),
    "NaN radius": (set_in(["bones", 1, "radius"], math.nan), "$.bones[1].radius", "found NaN"),
    "infinite colour": (set_in(["bones", 1, "color"], [0, math.inf, 0]), "$.bones[1].color[1]", "Infinity"),
    "int beyond float range": (set_in(["bones", 1, "translation"], [0, 10**400, 0]), "$.bones[1].translation[1]",
                               "found Infinity"),
    "duplicate name": (set_in(["bones", 2, "name"], "root"), "$.bones[2].name",
                       "duplicate bone name 'root' (also $.bones[0])"),
    "duplicate index": (set_in(["bones", 2, "index"], 0), "$.bones[2].index", "also the index of 'spine'"),
    "unknown parent": (set_in(["bones", 1, "parent"], "rot"), "$.bones[1].parent",
                       "unknown parent 'rot': no bone has that name; did you mean 'root'?"),
    "two roots": (set_in(["bones", 2, "parent"], None), "$.bones[2].parent", "second root bone"),
    "no root": (set_in(["bones", 0, "parent"], "head"), "$.bones", "no root bone"),
    "own parent": (append(bone("loop", "loop")), "$.bones[3].parent", "'loop' → 'loop'"),
    "cycle beside the tree": (append(bone("a", "c"), bone("b", "a"), bone("c", "b"), bone("d", "a")),
                              "$.bones[3].parent", "'a' → 'c' → 'b' → 'a'"),
}


@pytest.mark.parametrize("case", INVALID, ids=list(INVALID))
def test_invalid_skeleton(case):
    mutate, path, fragment = INVALID[case]
    obj = three_bones()
    mutate(obj)
    with pytest.raises(SkeletonError) as info:
        parse_skeleton(obj, file="s.json")
    err = info.value
    assert err.path == path, str(err)
    assert fragment in err.message, str(err)
    assert str(err) == f"s.json: {path}: {err.message}"


def test_a_top_level_array_is_not_a_skeleton():
    with pytest.raises(SkeletonError) as info:
        parse_skeleton([], file="s.json")
    assert info.value.path == "$" and "expected an object, found an array" in info.value.message


def test_the_first_error_in_the_file_is_reported():
    obj = three_bones()
    obj["bones"][2]["translation"] = [0]
    obj["bones"][1]["scale"] = "big"
    with pytest.raises(SkeletonError) as info:
        parse_skeleton(obj)
    assert info.value.path == "$.bones[1].scale"


def test_too_many_bones_is_refused_before_validating_them():
    # Empty objects: had the schema run first, the error would be about a missing key.
    with pytest.raises(SkeletonError) as info:
        parse_skeleton({"name": "t", "bones": [{}] * (MAX_BONES + 1)})
    assert info.value.path == "$.bones" and f"at most {MAX_BONES}" in info.value.message


# --------------------------------------------------------------------------
# Problems only a file can have.


def test_invalid_json_names_line_and_column(tmp_path):
    with pytest.raises(SkeletonError) as info:
        load_text(tmp_path, '{"name": "t",\n "bones": [\n   {"name": "root" "parent": null}]}')
    err = info.value
    assert err.file == str(tmp_path / "s.json") and err.path is None
    assert "invalid JSON at line 3 column 20" in err.message


@pytest.mark.parametrize("literal, path, shown", [
    ("NaN", "$.bones[1].translation[1]", "NaN"),
    ("Infinity", "$.bones[1].translation[1]", "Infinity"),
    ("-Infinity", "$.bones[1].translation[1]", "-Infinity"),
    ("1e999", "$.bones[1].translation[1]", "Infinity"),
])
def test_non_finite_literals_are_refused_with_their_path(tmp_path, literal, path, shown):
    text = EXAMPLE.replace("[0, 0.6, 0]", f"[0, {literal}, 0]")
    with pytest.raises(SkeletonError) as info:
        load_text(tmp_path, text)
    assert info.value.path == path and info.value.message.endswith(f"found {shown}")


def test_a_huge_integer_fails_with_a_path_not_a_traceback(tmp_path):
    # Python's json raises a bare ValueError past 4300 digits.
    text = EXAMPLE.replace("[0, 0.6, 0]", "[0, " + "7" * 1_000_000 + ", 0]")
    with pytest.raises(SkeletonError) as info:
        load_text(tmp_path, text)
    assert info.value.path == "$.bones[1].translation[1]"


def test_a_huge_integer_index_fails_with_its_path(tmp_path):
    with pytest.raises(SkeletonError) as info:
        load_text(tmp_path, EXAMPLE.replace('"index": 0', '"index": ' + "1" * 5000))
    assert info.value.path == "$.bones[1].index"


def test_duplicate_keys_are_refused(tmp_path):
    with pytest.raises(SkeletonError) as info:
        load_text(tmp_path, EXAMPLE.replace('"parent": "root"', '"parent": "root", "parent": null'))
    assert "key 'parent' appears twice in one object (in the object named 'spine')" in info.value.message


def test_deep_nesting_is_refused(tmp_path):
    with pytest.raises(SkeletonError) as info:
        load_text(tmp_path, "[" * 100_000 + "]" * 100_000)
    assert "nested too deeply" in info.value.message


def test_non_utf8_is_refused_and_a_bom_is_accepted(tmp_path):
    with pytest.raises(SkeletonError) as info:
        load_text(tmp_path, EXAMPLE.encode().replace(b"spine", b"sp\xffne"))
    assert "not UTF-8" in info.value.message and "0xff" in info.value.message
    assert load_text(tmp_path, b"\xef\xbb\xbf" + EXAMPLE.encode()).names == ["root", "spine"]


def test_missing_file(tmp_path):
    with pytest.raises(SkeletonError) as info:
        load_skeleton(tmp_path / "nope.json")
    assert str(info.value) == f"{tmp_path / 'nope.json'}: cannot read: No such file or directory"


def test_directory(tmp_path):
    with pytest.raises(SkeletonError) as info:
        load_skeleton(tmp_path)
    assert info.value.file == str(tmp_path) and "cannot read: Is a directory" in info.value.message


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root reads anything")
def test_unreadable_file(tmp_path):
    path = tmp_path / "s.json"
    path.write_text(EXAMPLE)
    path.chmod(0)
    with pytest.raises(SkeletonError) as info:
        load_skeleton(path)
    assert "cannot read: Permission denied" in info.value.message


def test_oversized_file_is_refused_without_reading_it(tmp_path):
    path = tmp_path / "big.json"
    with open(path, "wb") as fh:
        fh.truncate(MAX_SKELETON_BYTES + 1)  # sparse: costs no disk
    with pytest.raises(SkeletonError) as info:
        load_skeleton(path)
    assert info.value.file == str(path) and "larger than 64 MiB" in info.value.message


# --------------------------------------------------------------------------
# The schema file and the bundled skeletons.


def test_schema_is_a_valid_draft_2020_12_schema():
    schema = json.loads(SCHEMA.read_text())
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    jsonschema.Draft202012Validator.check_schema(schema)


@pytest.mark.parametrize("name", ["wolf", "humanoid"])
def test_bundled_skeleton_is_valid_by_the_schema_file_itself(name):
    # The loader inlines the schema's $refs for speed; this checks the file as written.
    schema = json.loads(SCHEMA.read_text())
    jsonschema.Draft202012Validator(schema).validate(json.loads((ASSETS / f"{name}.json").read_text()))


@pytest.mark.parametrize("name, left_axis, left_sign", [("wolf", 2, -1), ("humanoid", 0, +1)])
def test_bundled_skeleton_stands_on_the_ground_with_matching_sides(name, left_axis, left_sign):
    s = load_skeleton(ASSETS / f"{name}.json")
    joints = rest_positions(s)
    sides = np.array(s.sides)

    # .mot indices: the root is -1, the others 0..N-1 without gaps.
    indexed = sorted(s.indices[s.indices != NO_INDEX].tolist())
    assert indexed == list(range(-1, len(indexed) - 1))
    assert s.indices[0] == -1 and s.parents[0] == -1

    # Standing: the lowest joint of every leg is on the ground, nothing below it.
    toes = [i for i, n in enumerate(s.names) if "toe" in n]
    assert len(toes) == (4 if name == "wolf" else 2)
    np.testing.assert_allclose(joints[toes, 1], 0.0, atol=0.01)
    assert joints[:, 1].min() > -0.01

    # Sides: as many left as right bones, and the left ones on the figure's left.
    assert (sides == "left").sum() == (sides == "right").sum() > 0
    assert (left_sign * joints[sides == "left", left_axis] > 0).all()
    assert (left_sign * joints[sides == "right", left_axis] < 0).all()


def test_wolf_proportions_and_facing():
    s = load_skeleton(ASSETS / "wolf.json")
    at = dict(zip(s.names, rest_positions(s)))
    assert 0.8 < at["snout"][0] - at["pelvis"][0] < 1.2  # body about 1 m, facing +X
    assert 0.7 < max(p[1] for p in at.values()) < 0.9
    assert at["tail_tip"][0] < at["pelvis"][0]


def test_humanoid_proportions_and_facing():
    s = load_skeleton(ASSETS / "humanoid.json")
    at = dict(zip(s.names, rest_positions(s)))
    assert 1.6 < at["head_top"][1] < 1.8
    assert at["l_toe"][2] > at["l_foot"][2]  # toes point forward: facing +Z
