"""Bone-name labels: where they go, what is left out, and --labels through the command line."""

import math

import numpy as np

from conftest import ROOT, run_main
from preview.render.labels import TEXT, draw_labels, joint_pixels
from preview.view.camera import fit_camera
from support.projection import perspective, project

YFOV = math.radians(35.0)


def dark(img):
    return np.abs(img.astype(int) - TEXT).max(axis=2) < 40


def test_joint_pixels_agree_with_the_projection():
    points = np.random.default_rng(2).normal(size=(12, 3))
    pose = fit_camera(points, azimuth_deg=30, yfov=YFOV, aspect=4 / 3)
    xy, depth = joint_pixels(points, pose, yfov=YFOV, size=(160, 120))
    ndc = project(points, pose, perspective(YFOV, 4 / 3, 0.1, 100.0))
    np.testing.assert_allclose(xy[:, 0], (ndc[:, 0] + 1) / 2 * 160, atol=1e-9)
    np.testing.assert_allclose(xy[:, 1], (1 - ndc[:, 1]) / 2 * 120, atol=1e-9)
    assert (depth > 0).all()


def test_names_go_right_of_their_joint_and_never_overprint():
    img = np.full((60, 200, 3), 230, np.uint8)
    xy = np.array([[10.0, 15.0], [12.0, 16.0], [10.0, 45.0], [100.0, 30.0], [150.0, 30.0]])
    depth = np.array([1.0, 2.0, 1.0, -1.0, 1.0])                # the 4th is behind the camera
    out = draw_labels(img, xy, depth, ["hips", "spine", "knee", "ghost", "x" * 30])
    assert np.array_equal(img, np.full((60, 200, 3), 230, np.uint8))     # the input is kept
    text = dark(out)
    assert text[8:23, 14:60].any() and text[38:53, 14:60].any()          # hips and knee, right of the joints
    assert not text[:, :13].any()                                        # nothing left of them
    assert not text[:, 95:145].any()                                     # the joint behind: no name
    alone = dark(draw_labels(img, xy[:1], depth[:1], ["hips"]))
    assert np.array_equal(text[:30, :90], alone[:30, :90])                # spine overlapped hips: left out
    assert text[:, 154:].any()                                           # cut at the picture's edge, not lost


def test_cli_labels(tmp_path):
    still = ["render", ROOT / "assets/motions/humanoid_wave.mot", "--skeleton", ROOT / "assets/skeletons/humanoid.json",
             "--size", "240x240", "--end", "0", "-q"]
    from PIL import Image

    pictures = []
    for extra, name in (([], "plain.png"), (["--labels"], "labels.png")):
        proc = run_main(*still, "-o", tmp_path / name, *extra)
        assert proc.returncode == 0, proc.stderr
        pictures.append(np.asarray(Image.open(tmp_path / name).convert("RGB")))
    plain, labelled = pictures
    assert dark(labelled).sum() > dark(plain).sum() + 200


# ----------------------------------------------------------------------------
# --labels with --model: the skeleton's bone names over the skinned mesh, at its joints as the
# mesh's own camera sees them.


GAME = ROOT / "assets" / "game"
SIZE = (320, 240)


def test_names_land_just_right_of_the_projected_joints(tmp_path):
    from PIL import Image

    from preview.model.archive import read_member
    from preview.model.read import load_model
    from preview.mot.read import read_mot
    from preview.posing.posed import pose_motion
    from preview.render.motion import drawn_figure, model_renderer
    from preview.view.options import RenderOptions

    still = ["render", f"{GAME}/creature.dat:0001.mot", "--model", f"{GAME}/creature.dat:0000.md",
             "--size", f"{SIZE[0]}x{SIZE[1]}", "--start", "6", "--end", "6", "--azimuth", "30", "-q"]
    pictures = []
    for extra, name in (([], "plain.png"), (["--labels"], "labels.png")):
        proc = run_main(*still, "-o", tmp_path / name, *extra)
        assert proc.returncode == 0, proc.stderr
        pictures.append(np.asarray(Image.open(tmp_path / name).convert("RGB")).astype(int))
    plain, labelled = pictures
    text = (np.abs(labelled - plain).max(axis=2) > 40) & (np.abs(labelled - TEXT).max(axis=2) < 60)
    assert text.sum() > 100

    # Where the joints are, worked out here: the model posed through the library, seen through the
    # camera the renderer planned, projected with the GL projection matrix.
    motion, model = read_mot(read_member(f"{GAME}/creature.dat:0001.mot")), load_model(f"{GAME}/creature.dat:0000.md")
    options = RenderOptions(size=SIZE, azimuth=30.0)
    with model_renderer(motion, model, [6.0], options, warn=None) as renderer:
        view = renderer.view
    joints = drawn_figure(pose_motion(motion, model.skeleton, [6.0], warn=None), model.skeleton, None)[0][0]
    ndc = project(joints, view.poses[0], perspective(view.yfov, SIZE[0] / SIZE[1], view.znear, view.zfar))
    x, y = (ndc[:, 0] + 1) / 2 * SIZE[0], (1 - ndc[:, 1]) / 2 * SIZE[1]
    # Every text pixel is in a name's box: from just right of some joint, a few names' width
    # across, half a line's height up or down.
    rows, cols = np.nonzero(text)
    near = ((cols[:, None] >= x[None, :] + 1) & (cols[:, None] <= x[None, :] + 40)
            & (np.abs(rows[:, None] - y[None, :]) <= 7)).any(axis=1)
    assert near.mean() > 0.98, f"{(~near).sum()} text pixels away from every joint"
    # And most joints in the picture got their name there (the rest were left out, not misplaced).
    named = [text[max(0, int(b) - 6):int(b) + 7, int(a) + 1:int(a) + 30].any() for a, b in zip(x, y)
             if 0 <= a < SIZE[0] - 30 and 6 <= b < SIZE[1] - 6]
    assert np.mean(named) > 0.6, named


def test_labels_are_no_longer_refused_with_a_model(tmp_path):
    proc = run_main("render", f"{GAME}/creature.dat:0001.mot", "--model", f"{GAME}/creature.dat:0000.md",
                    "--bones", "--labels", "--size", "64x64", "--end", "0", "-q", "-o", tmp_path / "a.png")
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
