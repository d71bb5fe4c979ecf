"""Game files on the command line: skeletons from models, motions from archives, the synthetic creature."""

from __future__ import annotations

import json
import math
import struct

import numpy as np
import pytest

from conftest import ROOT, assert_one_line_error, run_main
from preview.model.read import read_model
from preview.mot.motion import Curve, Motion
from preview.mot.write import write_mot
from preview.skeletons.loader import load_skeleton
from support.creature import creature_archive, creature_model, creature_motions
from support.gamefiles import hand_container, hand_mdb


@pytest.fixture
def game(tmp_path):
    """creature.md and creature.dat (0000.md, then the walk, look and wag motions) in tmp_path."""
    (tmp_path / "creature.md").write_bytes(creature_model())
    (tmp_path / "creature.dat").write_bytes(creature_archive())
    return tmp_path


def bone_table_from_bytes(data: bytes):
    """Offsets and parents straight from the bytes: MD entry 0 -> its MDB -> the bone table."""
    entry = struct.unpack_from("<I", data, 16)[0]
    mdb = entry + struct.unpack_from("<i", data, entry)[0]
    bones_at, count = struct.unpack_from("<IH", data, mdb + 4)
    rows = [struct.unpack_from("<fffi", data, mdb + bones_at + 16 * i) for i in range(count)]
    return np.array([r[:3] for r in rows], dtype=float), [r[3] for r in rows]


def test_dump_joint_positions_are_the_bone_tables_chains_of_offsets(game):
    offsets, parents = bone_table_from_bytes((game / "creature.md").read_bytes())
    world = np.zeros_like(offsets)
    for i, p in enumerate(parents):            # the creature lists parents first
        world[i] = (world[p] if p >= 0 else 0) + offsets[i]
    # The root (.mot bone -1) moved by 1 along x; bone 0 (the pelvis) turned 90° about y.
    motion = Motion(2, False, [Curve.make(-1, "single", "position.x", [0], [1.0]),
                               Curve.make(0, "single", "rotation.y", [0], [math.pi / 2])])
    (game / "turn.mot").write_bytes(write_mot(motion))
    proc = run_main("dump", game / "turn.mot", "--skeleton", game / "creature.md")
    assert proc.returncode == 0, proc.stderr
    joints = {j["name"]: np.array(j["positions"][1]) for j in json.loads(proc.stdout)["joints"]}
    turn = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], dtype=float)     # Ry(90°): +z goes to +x
    expected = np.array([1.0, 0, 0]) + world[0] + (world - world[0]) @ turn.T  # every bone hangs below bone 0
    np.testing.assert_allclose(joints["root"], [1, 0, 0], atol=1e-6)
    for i in range(len(offsets)):
        np.testing.assert_allclose(joints[str(i)], expected[i], atol=1e-5, err_msg=f"bone {i}")


def test_dump_through_the_archive_matches_the_loose_files(game):
    loose = game / "walk.mot"
    loose.write_bytes(write_mot(creature_motions()["walk"]))
    a = run_main("dump", loose, "--skeleton", game / "creature.md", "--compact")
    b = run_main("dump", f"{game}/creature.dat:0001.mot", "--skeleton", f"{game}/creature.dat:0", "--compact")
    assert a.returncode == b.returncode == 0, (a.stderr, b.stderr)
    assert json.loads(a.stdout)["joints"] == json.loads(b.stdout)["joints"]


def test_skeleton_convert_writes_the_models_skeleton(game):
    out = game / "bones.json"
    proc = run_main("skeleton", "convert", game / "creature.md", "-o", out)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    names = [b["name"] for b in doc["bones"]]
    assert names == ["root"] + [str(i) for i in range(20)] and doc["name"] == "creature"
    direct = load_skeleton(game / "creature.md")
    again = load_skeleton(out)
    assert again.names == direct.names and again.sides == direct.sides
    np.testing.assert_array_equal(again.rest, direct.rest)
    # bone 8 is the left thigh (+x), 11 the right (-x), 0 the pelvis on the centre line
    side = dict(zip(again.names, again.sides))
    assert (side["8"], side["11"], side["0"]) == ("left", "right", "centre")


def test_entry_picks_another_skeleton(tmp_path):
    small = hand_mdb([(0, 1, 0, -1)], [(0, 0, 0, 0x8000)])
    big = hand_mdb([(0, 1, 0, -1), (0, 1, 0, 0), (0, 1, 0, 1)], [(0, 0, 0, 0x8000)])
    path = tmp_path / "two.md"
    path.write_bytes(hand_container([small, big]))
    out = tmp_path / "b.json"
    assert run_main("skeleton", "convert", path, "-o", out, "--entry", "1").returncode == 0
    assert len(json.loads(out.read_text())["bones"]) == 4
    assert len(load_skeleton(path)) == 2
    proc = run_main("skeleton", "convert", path, "-o", out)
    assert proc.returncode == 0
    assert proc.stderr.startswith(f"mot-preview: warning: {path}: byte ")
    assert "entry 1's bone table differs from entry 0's" in proc.stderr
    assert_one_line_error(run_main("skeleton", "convert", path, "-o", out, "--entry", "2"),
                          "--entry 2", "holds 2 entries")


def test_entry_with_a_json_skeleton_is_a_warning(game):
    (game / "walk.mot").write_bytes(write_mot(creature_motions()["walk"]))
    (game / "bones.json").write_text(json.dumps(load_skeleton(game / "creature.md").to_json()))
    proc = run_main("dump", game / "walk.mot", "--skeleton", game / "bones.json", "--entry", "1")
    assert proc.returncode == 0 and "--entry is ignored" in proc.stderr


def test_models_in_an_archive_are_named_after_archive_and_member(game):
    from preview.model.read import load_model

    for spec in (f"{game}/creature.dat:0000.md", f"{game}/creature.dat:0"):
        model = load_model(spec)
        assert model.name == model.skeleton.name == "creature_0000"
    assert load_model(game / "creature.md").name == "creature"


def test_a_whole_archive_given_as_the_model_or_skeleton_is_its_one_model(game):
    """Where a model is expected, ``creature.dat`` stands for its one MD member, named as the member is."""
    from preview.model.read import load_model

    assert load_model(game / "creature.dat").name == "creature_0000"
    assert load_skeleton(game / "creature.dat").names == load_skeleton(f"{game}/creature.dat:0000.md").names
    by_member = run_main("dump", f"{game}/creature.dat:0001.mot", "--skeleton", f"{game}/creature.dat:0000.md",
                         "--compact")
    whole = run_main("dump", f"{game}/creature.dat:0001.mot", "--skeleton", game / "creature.dat", "--compact")
    assert whole.returncode == 0 and whole.stdout == by_member.stdout, whole.stderr
    out = game / "walk.gif"
    proc = run_main(f"{game}/creature.dat:0001.mot", "--model", game / "creature.dat", "-o", out, "--size", "32x32",
                    "--end", "2", "-q")
    assert proc.returncode == 0 and out.exists(), proc.stderr


@pytest.mark.slow
def test_motions_of_an_archive_without_skeleton_or_model_are_drawn_on_its_own_model(game):
    """As the game draws them; a warning names the model chosen. Same files as naming it."""
    given = run_main(game / "creature.dat", "--model", f"{game}/creature.dat:0000.md", "-o", game / "given",
                     "--size", "32x32", "--end", "3")
    chosen = run_main(game / "creature.dat", "-o", game / "chosen", "--size", "32x32", "--end", "3")
    assert given.returncode == chosen.returncode == 0, chosen.stderr
    assert f"warning: no --skeleton or --model: drawn on the archive's own model, {game}/creature.dat:0000.md" \
        in chosen.stderr
    names = sorted(p.name for p in (game / "given").iterdir())
    assert names == ["0001.gif", "0002.gif", "0003.gif"] == sorted(p.name for p in (game / "chosen").iterdir())
    assert all((game / "given" / n).read_bytes() == (game / "chosen" / n).read_bytes() for n in names)
    check = run_main("check", f"{game}/creature.dat:0001.mot", "--golden", game / "g", "--update", "--size", "32x32",
                     "--frames", "0")
    assert check.returncode == 0 and "drawn on the archive's own model" in check.stderr, check.stderr
    # export takes the model's skeleton the same way.
    named = run_main("export", f"{game}/creature.dat:0001.mot", "--skeleton", f"{game}/creature.dat:0000.md",
                     "-o", game / "named.glb")
    taken = run_main("export", f"{game}/creature.dat:0001.mot", "-o", game / "taken.glb")
    assert named.returncode == taken.returncode == 0, taken.stderr
    assert "the skeleton of the archive's own model" in taken.stderr
    assert (game / "named.glb").read_bytes() == (game / "taken.glb").read_bytes()
    # A loose motion beside them: no one archive to take a model from.
    (game / "walk.mot").write_bytes(write_mot(creature_motions()["walk"]))
    assert_one_line_error(run_main(f"{game}/creature.dat:0001.mot", game / "walk.mot", "-o", game / "mixed"),
                          "rendering needs --skeleton FILE")


@pytest.mark.parametrize("models, needles", [
    (0, ("creature.dat", "holds no model", "mot-preview list")),
    (2, ("creature.dat", "holds 2 models (0000.md, 0002.md)", "name one, as", "creature.dat:0000.md")),
])
def test_an_archive_with_no_model_or_several_is_one_line_saying_which(game, models, needles):
    from support.gamefiles import hand_dat

    walk = write_mot(creature_motions()["walk"])
    members = [(b"MD", creature_model()), (b"MOT", walk), (b"MD", creature_model())][:models + 1] if models else \
        [(b"MOT", walk)]
    (game / "creature.dat").write_bytes(hand_dat(members))
    (game / "walk.mot").write_bytes(walk)
    assert_one_line_error(run_main("dump", game / "walk.mot", "--skeleton", game / "creature.dat"), *needles)
    assert_one_line_error(run_main(game / "walk.mot", "--model", game / "creature.dat", "-o", game / "w.gif"),
                          *needles)
    assert not (game / "w.gif").exists()
    # Nor is there a model to draw its motions on without --skeleton or --model.
    assert_one_line_error(run_main(f"{game}/creature.dat:{'0001' if models else '0000'}.mot", "-o", game / "w.gif"),
                          "rendering needs --skeleton FILE", "; creature.dat holds")


def test_a_broken_model_is_one_line_with_its_byte_offset(game):
    data = bytearray(creature_model())
    entry = struct.unpack_from("<I", data, 16)[0]
    mdb = entry + struct.unpack_from("<i", data, entry)[0]
    struct.pack_into("<i", data, mdb + 48 + 16 * 3 + 12, 99)       # bone 3's parent
    (game / "bad.md").write_bytes(bytes(data))
    (game / "walk.mot").write_bytes(write_mot(creature_motions()["walk"]))
    where = f"byte {mdb + 48 + 16 * 3 + 12}"
    assert_one_line_error(run_main("dump", game / "walk.mot", "--skeleton", game / "bad.md"),
                          f"{game / 'bad.md'}: {where}: bone 3: parent 99")
    assert_one_line_error(run_main(game / "walk.mot", "--skeleton", game / "bad.md", "-o", game / "x.gif"),
                          where)
    assert not (game / "x.gif").exists()


def test_render_an_archive_renders_every_motion_named_after_its_members(game):
    out = game / "out"
    proc = run_main("render", game / "creature.dat", "--skeleton", f"{game}/creature.dat:0000.md", "-o", out,
                    "--size", "48x48", "--end", "2", "-q")
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.iterdir()) == ["0001.gif", "0002.gif", "0003.gif"]
    assert proc.stdout.splitlines()[0].startswith(f"{game}/creature.dat:0001.mot: ok (wrote {out}/0001.gif")


def test_an_archive_without_motions_is_one_line(game):
    from preview.model.archive import write_dat

    (game / "models.dat").write_bytes(write_dat([("MD", creature_model())]))
    assert_one_line_error(run_main("render", game / "models.dat", "--skeleton", game / "creature.md",
                                   "-o", game / "out"), "holds no motions")


# --------------------------------------------------------------------------
# The creature itself: what the issue asks of it, and that it is well made.

def test_creature_is_a_skinned_model_of_a_few_hundred_vertices_in_strips():
    model = read_model(creature_model(), file="creature.md")
    assert len(model.skeleton) - 1 >= 10 and not model.warnings
    vertices = sum(len(m.positions) for m in model.meshes)
    assert 200 <= vertices <= 1000
    for mesh in model.meshes:
        used = (mesh.joints >= 0).sum(axis=1)
        assert used.min() >= 1 and used.max() == 3                # one to three bones a vertex
        np.testing.assert_allclose(mesh.weights.sum(axis=1), 1, atol=1e-6)
        assert mesh.colors is not None and len(np.unique(mesh.colors, axis=0)) >= 2    # left and right at least


def test_creature_triangles_face_outwards():
    from support.creature import _tubes

    model = read_model(creature_model(), file="creature.md")
    axes = np.array([(a, b) for a, b, *_ in _tubes()])
    start, along = axes[:, 0], axes[:, 1] - axes[:, 0]
    outward = total = 0
    for mesh in model.meshes:
        p = mesh.positions[mesh.triangles]
        normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        centre = p.mean(axis=1)
        t = np.clip(np.einsum("tsk,sk->ts", centre[:, None] - start, along) / (along ** 2).sum(axis=1), 0, 1)
        nearest = start + t[..., None] * along
        k = np.linalg.norm(centre[:, None] - nearest, axis=2).argmin(axis=1)
        away = centre - nearest[np.arange(len(centre)), k]
        outward += int((np.einsum("tk,tk->t", normal, away) > 0).sum())
        total += len(centre)
    assert outward >= 0.98 * total, (outward, total)     # a joint's overlapping tubes may fool a few


def test_creature_archive_holds_the_model_and_three_motions():
    from preview.model.archive import read_archive

    archive = read_archive(creature_archive())
    assert [m.name for m in archive.members] == ["0000.md", "0001.mot", "0002.mot", "0003.mot"]
    assert archive.member_bytes(archive.members[0]) == creature_model()


def test_bundled_game_files_are_what_the_build_script_writes():
    game = ROOT / "assets" / "game"
    assert (game / "creature.md").read_bytes() == creature_model(), "run python assets/build_game.py"
    assert (game / "creature.dat").read_bytes() == creature_archive(), "run python assets/build_game.py"
