"""A small synthetic game creature: an MD model, three motions and a ``.dat`` archive holding them.

    tables below ──creature_model──▶ .md bytes     ──creature_archive──▶ .dat bytes (MD + 3 MOT)
                 ──creature_motions──▶ {name: Motion}

No real game file can be shipped, so the tests, the bundled ``assets/game/``
files and the README's walk-through use this one, built byte by byte with the
project's writers (:mod:`preview.model`, :mod:`preview.mot`,
:mod:`preview.model.archive`). It is a four-legged lizard, 0.5 model units high at
the hips, facing +Z, its left side at +X as in the game's models: 20 bones,
a tube of triangle strips along every bone (about 600 vertices in two
meshes), each vertex weighted to one to three bones, coloured by part
(vertex colours, 128 = full intensity), and mapped (UVs: u around the tube,
v along it).
"""

from __future__ import annotations

import math

import numpy as np

from preview.model.layout import BONE, MD_VERTEX, UV, UV_SCALE, WEIGHT
from preview.model.write import MeshTables, strip_flags, write_container, write_mdb
from preview.mot.motion import Curve, Motion

# bone, parent (-1: the implicit root), offset from the parent (model units), tube radius
BONES = [
    ("pelvis", -1, (0.0, 0.5, 0.0), 0.07),
    ("spine", 0, (0.0, 0.03, 0.22), 0.08),
    ("chest", 1, (0.0, 0.0, 0.22), 0.07),
    ("neck", 2, (0.0, 0.08, 0.14), 0.045),
    ("head", 3, (0.0, 0.04, 0.12), 0.06),
    ("tail1", 0, (0.0, -0.02, -0.22), 0.05),
    ("tail2", 5, (0.0, -0.04, -0.22), 0.035),
    ("tail3", 6, (0.0, -0.04, -0.2), 0.02),
    ("l_thigh", 0, (0.12, 0.0, 0.0), 0.04),
    ("l_shin", 8, (0.04, -0.25, 0.0), 0.035),
    ("l_foot", 9, (0.0, -0.25, 0.04), 0.03),
    ("r_thigh", 0, (-0.12, 0.0, 0.0), 0.04),
    ("r_shin", 11, (-0.04, -0.25, 0.0), 0.035),
    ("r_foot", 12, (0.0, -0.25, 0.04), 0.03),
    ("l_shoulder", 2, (0.12, 0.0, 0.0), 0.04),
    ("l_arm", 14, (0.04, -0.22, 0.0), 0.035),
    ("l_paw", 15, (0.0, -0.25, 0.04), 0.03),
    ("r_shoulder", 2, (-0.12, 0.0, 0.0), 0.04),
    ("r_arm", 17, (-0.04, -0.22, 0.0), 0.035),
    ("r_paw", 18, (0.0, -0.25, 0.04), 0.03),
]
INDEX = {name: i for i, (name, *_) in enumerate(BONES)}
LEGS = {"l_thigh", "l_shin", "l_foot", "r_thigh", "r_shin", "r_foot",
        "l_shoulder", "l_arm", "l_paw", "r_shoulder", "r_arm", "r_paw"}

RING = 5           # vertices around a tube
STATIONS = 3       # rings along each tube: two strips of 2 × (RING + 1) vertices
COLORS = {"body": (70, 110, 60), "belly": (120, 120, 90), "left": (40, 80, 125), "right": (125, 70, 30),
          "head": (110, 60, 60)}   # u8, 128 = full intensity


def creature_bones() -> np.ndarray:
    """The bone table (20,) :data:`preview.model.layout.BONE`: offsets from the parent, game axes."""
    table = np.zeros(len(BONES), BONE)
    for i, (_, parent, offset, _) in enumerate(BONES):
        table[i] = (*offset, parent)
    return table


def _world() -> np.ndarray:
    world = np.zeros((len(BONES), 3))
    for i, (_, parent, offset, _) in enumerate(BONES):           # parents come first
        world[i] = (world[parent] if parent >= 0 else 0) + np.asarray(offset)
    return world


def _tubes():
    """Each tube: (start, end, radius, bones along it [(bone, weight) at start, middle, end], colour key)."""
    world = _world()
    children = {i: [c for c, (_, p, _, _) in enumerate(BONES) if p == i] for i in range(len(BONES))}
    tubes = []
    for c, (name, p, offset, radius) in enumerate(BONES):
        if p < 0:
            continue
        # The segment from joint p to joint c moves rigidly with bone p; its
        # ends blend towards the neighbouring bones, as a skinned limb does.
        grand = BONES[p][1]
        start = [(grand, 0.3), (p, 0.6), (c, 0.1)] if grand >= 0 else [(p, 1.0)]
        tubes.append((world[p], world[c], BONES[p][3], [start, [(p, 1.0)], [(p, 0.7), (c, 0.3)]], _part(BONES[p][0])))
        if not children[c]:   # a tip: a short tube beyond the last joint, on its own bone
            tip = world[c] + 0.6 * np.asarray(offset)
            tubes.append((world[c], tip, radius, [[(p, 0.3), (c, 0.7)], [(c, 1.0)], [(c, 1.0)]], _part(name)))
    return tubes


def _part(name: str) -> str:
    if name.startswith("l_"):
        return "left"
    if name.startswith("r_"):
        return "right"
    return "head" if name in ("neck", "head") else "body"


def creature_meshes() -> list[MeshTables]:
    """Two meshes (body and legs, textures 0 and 1) of tubes in triangle strips, weighted and coloured."""
    body, legs = [], []
    for start, end, radius, stations, part in _tubes():
        axis = end - start
        d = axis / np.linalg.norm(axis)
        helper = np.array([0.0, 1.0, 0.0]) if abs(d[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
        u = np.cross(helper, d)
        u /= np.linalg.norm(u)
        v = np.cross(d, u)                                       # u × v = d
        angles = 2 * math.pi * np.arange(RING + 1) / RING        # the seam repeats the first vertex
        ring = np.cos(angles)[:, None] * u + np.sin(angles)[:, None] * v
        rings = [start + t * axis + radius * (1 - 0.25 * t) * ring for t in np.linspace(0, 1, STATIONS)]
        belly = ring[:, 1] < -0.5                                # the downward-facing vertices
        for s in range(STATIONS - 1):
            # The far ring first: (b0, a0, b1), (b1, a0, a1), … face outwards.
            order = np.stack([np.arange(RING + 1), np.arange(RING + 1) + RING + 1], axis=1).ravel()
            points = np.vstack([rings[s + 1], rings[s]])[order]
            station = np.tile([s + 1, s], RING + 1)
            down = np.repeat(belly, 2)
            uv = np.column_stack([np.repeat(np.arange(RING + 1), 2) / RING, station / (STATIONS - 1)])
            target = legs if BONES[stations[1][0][0]][0] in LEGS else body
            target.append((points, [stations[k] for k in station], down, part, uv))
    return [_mesh(body, texture=0), _mesh(legs, texture=1)]


def _mesh(strips, texture: int) -> MeshTables:
    count = sum(len(points) for points, *_ in strips)
    vertices = np.zeros(count, MD_VERTEX)
    weights = np.zeros(count, WEIGHT)
    colors = np.zeros((count, 4), np.uint8)
    uvs = np.zeros(count, UV)
    at = 0
    for points, influences, down, part, uv in strips:
        n = len(points)
        vertices["x"][at:at + n], vertices["y"][at:at + n], vertices["z"][at:at + n] = points.T
        uvs["u"][at:at + n], uvs["v"][at:at + n] = np.round(uv * UV_SCALE).astype(np.int16).T
        for k, pairs in enumerate(influences):
            total = 0
            for slot, (bone, weight) in enumerate(pairs):
                weights["bones"][at + k, slot] = bone
                stored = 255 - total if slot == len(pairs) - 1 else round(weight * 255)
                weights["weights"][at + k, slot] = stored
                total += stored
        colors[at:at + n, :3] = np.where(down[:, None] & (part == "body"), COLORS["belly"], COLORS[part])
        colors[at:at + n, 3] = 128
        at += n
    vertices["flag"] = strip_flags([len(points) for points, *_ in strips])
    return MeshTables(vertices, colors, weights, texture, uvs)


def creature_model() -> bytes:
    """The creature as an MD file: one entry, one MDB with the bone table and two meshes."""
    return write_container([write_mdb(creature_bones(), creature_meshes())])


# --------------------------------------------------------------------------
# Motions (bone index = MDB bone index).


def _curve(bone: str, family: str, channel: str, frames, fn, dfn) -> Curve:
    """Keys of ``fn`` at ``frames`` with Hermite tangents from its derivative (per unit t: × key span)."""
    f = np.asarray(frames, dtype=float)
    span_in = np.diff(f, prepend=f[0] - (f[1] - f[0]))
    span_out = np.diff(f, append=f[-1] + (f[-1] - f[-2]))
    slope = dfn(f)
    return Curve.make(INDEX[bone] if bone != "root" else -1, family, channel, f.astype(int), fn(f),
                      slope * span_in, slope * span_out)


def _wave(amplitude: float, period: int, phase: float = 0.0, offset: float = 0.0):
    w = 2 * math.pi / period
    return (lambda f: offset + amplitude * np.sin(w * f + phase)), (lambda f: amplitude * w * np.cos(w * f + phase))


def creature_motions() -> dict[str, Motion]:
    """``walk`` (quantized curves), ``look`` (semi-precision) and ``wag`` (full precision), each looping."""
    walk_frames, period = list(range(0, 41, 4)), 40
    walk = []
    for leg, phase in (("l_thigh", 0.0), ("r_paw", 0.0), ("r_thigh", math.pi), ("l_paw", math.pi)):
        walk.append(_curve(leg, "quantized", "rotation.x", walk_frames, *_wave(0.5, period, phase)))
    for leg, phase in (("l_shin", 0.5), ("r_shin", 0.5 + math.pi)):
        walk.append(_curve(leg, "quantized", "rotation.x", walk_frames, *_wave(0.3, period, phase, 0.2)))
    walk.append(_curve("pelvis", "quantized", "position.y", walk_frames, *_wave(0.02, period // 2, 0, 0.5)))
    walk.append(_curve("tail1", "quantized", "rotation.y", walk_frames, *_wave(0.3, period)))
    look_frames, period = list(range(0, 61, 6)), 60
    look = [_curve("neck", "semi", "rotation.y", look_frames, *_wave(0.6, period)),
            _curve("head", "semi", "rotation.x", look_frames, *_wave(0.25, period, 1.0)),
            _curve("chest", "semi", "rotation.z", look_frames, *_wave(0.1, period))]
    wag_frames, period = list(range(0, 31, 3)), 30
    wag = [_curve(bone, "full", "rotation.y", wag_frames, *_wave(0.35 + 0.1 * k, period, 0.6 * k))
           for k, bone in enumerate(("tail1", "tail2", "tail3"))]
    wag.append(Curve.make(INDEX["spine"], "single", "rotation.x", [0], [0.05]))
    return {"walk": Motion(41, True, walk), "look": Motion(61, True, look), "wag": Motion(31, True, wag)}


def creature_archive() -> bytes:
    """A ``.dat`` holding the creature's MD (``0000.md``) and its three motions (``0001.mot`` walk,
    ``0002.mot`` look, ``0003.mot`` wag)."""
    from preview.model.archive import write_dat
    from preview.mot.write import write_mot

    motions = creature_motions()
    return write_dat([("MD", creature_model())] + [("MOT", write_mot(motions[k])) for k in ("walk", "look", "wag")])


def half_weighted_creature(tmp_path):
    """The creature with its legs' weight table left out: 288 vertices that stay at rest."""
    meshes = creature_meshes()
    meshes[1] = MeshTables(meshes[1].vertices, meshes[1].colors, None, 1, meshes[1].uvs)
    path = tmp_path / "half.md"
    path.write_bytes(write_container([write_mdb(creature_bones(), meshes)]))
    return path
