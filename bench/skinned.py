"""Benchmark: the skinned mesh (``--model``) against the stick figure, on the same poses in the same run.

    python bench/skinned.py            # 600 frames, 60 bones, about 4 000 vertices, 480x480
    python bench/skinned.py --quick    # 120 frames

The model is :func:`tube_mesh` around the benchmark's
60-bone skeleton (``bench/run.py``'s ``make_skeleton``): a closed tube of
6 rings × 12 sides per bone, every vertex weighted to two bones. Printed,
as medians per frame: the stick figure (``FigureRenderer``), the mesh
(``MeshRenderer``; the tubes are closed, so back faces are culled), the
same drawn from both sides (as an open mesh is) and the mesh with
``--bones``, all with floor and shadow, timed in alternating rounds over the
same frames; the ratios to the stick figure (the target is at most 2×); and what the mesh's CPU work costs
on its own (skinning, normals). Setting up the mesh renderer skins every
frame once for the camera's bound; that is printed too. Numbers only:
nothing asserts a time.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from preview.model.mesh import Model, ModelMesh  # noqa: E402
from preview.posing.pose import Pose  # noqa: E402
from preview.posing.skin import skin_vertices  # noqa: E402
from preview.render.mesh import MeshRenderer  # noqa: E402
from preview.render.motion import drawn_figure, figure_renderer, model_skin, pose_model  # noqa: E402
from preview.view.options import RenderOptions  # noqa: E402


def tube_mesh(skeleton, *, rings: int = 6, sides: int = 12, radius_of_length: float = 0.28,
              min_radius: float = 0.025, max_radius: float = 0.09) -> dict:
    """A closed tube around every bone whose parent is not the root (and that has a length), in the rest pose.

    Returns a dict of ``positions`` (V, 3) float64, ``triangles`` (T, 3)
    int64 (counter-clockwise seen from outside), ``colors`` (V, 4) float32,
    ``joints`` (V, 3) int64 and ``weights`` (V, 3) float32, as
    ``preview.model.read.ModelMesh`` holds them (colours white). Per tube: ``rings`` rings of
    ``sides`` vertices (rows ``r · sides + k``), then the centres of its
    two end caps; V = tubes · (rings · sides + 2). Ring r of the tube from
    parent p to child c lies at s = r / (rings − 1) of the way; its weight
    on c rises smoothly from 0 at s = 0.6 to 0.5 at s = 1, the rest on p.
    """
    rest = Pose.rest(skeleton, placed=False).joints()[0]
    # Bones of no length (a socket on its parent) get no tube: it would have no axis.
    children = [b for b in range(len(skeleton)) if skeleton.parents[b] > 0
                and np.linalg.norm(rest[b] - rest[skeleton.parents[b]]) > 1e-9]
    s = np.linspace(0.0, 1.0, rings)                                   # (R,)
    angle = np.arange(sides) * (2.0 * np.pi / sides)                   # (S,)
    t = np.clip((s - 0.6) / 0.4, 0.0, 1.0)
    w_child = 0.5 * t * t * (3.0 - 2.0 * t)                            # (R,) smoothstep
    w_child = np.concatenate([np.repeat(w_child, sides), w_child[[0, -1]]])          # per vertex of a tube
    per_tube = rings * sides + 2
    positions, joints, weights, colors = [], [], [], []
    for c in children:
        p = int(skeleton.parents[c])
        head, tail = rest[p], rest[c]
        axis = tail - head
        y = axis / np.linalg.norm(axis)
        helper = np.array([1.0, 0.0, 0.0]) if abs(y[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
        x = np.cross(helper, y)
        x /= np.linalg.norm(x)
        z = np.cross(x, y)                      # (x, y, z) right-handed; the ring turns from z to x
        radius = np.clip(radius_of_length * np.linalg.norm(axis), min_radius, max_radius) * (1.0 - 0.25 * s)
        ring = np.cos(angle)[:, None] * z + np.sin(angle)[:, None] * x                            # (S, 3)
        pts = head + s[:, None, None] * axis + radius[:, None, None] * ring[None]                 # (R, S, 3)
        positions.append(np.concatenate([pts.reshape(-1, 3), [head, tail]]))
        weights.append(np.column_stack([1.0 - w_child, w_child, np.zeros(per_tube)]))
        j = np.tile([p, c, -1], (per_tube, 1))
        j[w_child == 0, 1] = -1                 # an unused slot is -1 with weight 0, as in a model file
        joints.append(j)
        colors.append(np.ones((per_tube, 4)))
    # Quads between neighbouring rings, two triangles each: going round a ring (z towards x) crossed
    # with going along the bone (+y) points outward, so (a, b, a') with b the next vertex round and
    # a' the same one on the next ring is counter-clockwise seen from outside.
    r, k = np.meshgrid(np.arange(rings - 1), np.arange(sides), indexing="ij")
    a = r * sides + k
    b = r * sides + (k + 1) % sides
    a2, b2 = a + sides, b + sides
    quads = np.stack([np.stack([a, b, a2], -1), np.stack([b, b2, a2], -1)], axis=2).reshape(-1, 3)
    # End caps: fans round the centres; (centre, k, k + 1) faces +y, so the head's cap turns the other way.
    k = np.arange(sides)
    last = (rings - 1) * sides
    caps = np.concatenate([np.stack([np.full(sides, rings * sides), (k + 1) % sides, k], -1),
                           np.stack([np.full(sides, rings * sides + 1), last + k, last + (k + 1) % sides], -1)])
    one = np.concatenate([quads, caps])
    triangles = np.concatenate([one + i * per_tube for i in range(len(children))])
    return {"positions": np.concatenate(positions), "triangles": triangles.astype(np.int64),
            "colors": np.concatenate(colors).astype(np.float32), "joints": np.concatenate(joints).astype(np.int64),
            "weights": np.concatenate(weights).astype(np.float32)}


def median_ms_each(fn, indices) -> list[float]:
    """Milliseconds of ``fn(i)`` for each of ``indices``."""
    times = []
    for i in indices:
        t0 = time.perf_counter()
        fn(i)
        times.append(1000.0 * (time.perf_counter() - t0))
    return times


def median_ms(fn, count: int) -> float:
    return statistics.median(median_ms_each(fn, range(count)))


def compare(motion, skeleton, size: int, *, rings: int = 6, sides: int = 12, rounds: int = 6, out=print) -> dict:
    """Time the stick figure and the skinned tube mesh over every frame of ``motion``; print and return ms/frame."""
    model = Model(skeleton=skeleton, meshes=(ModelMesh(texture=0, **tube_mesh(skeleton, rings=rings, sides=sides)),),
                  name="bench")
    skin = model_skin(model, warn=None)
    matrices, positions = pose_model(motion, model, warn=None)
    frames = len(positions)
    options = RenderOptions(size=(size, size))
    out(f"\nskinned mesh: {skin.vertex_count} vertices, {len(skin.triangles)} triangles ("
        f"{'closed' if skin.closed else 'open'}), {len(skeleton)} bones, {frames} frames, {size}x{size}")
    result = {}
    samples = {"stick figure": [], "mesh": [], "mesh, both sides": [], "mesh + bones": []}
    t0 = time.perf_counter()
    with MeshRenderer(skin, matrices, options, root=positions[:, 0]) as mesh:
        result["setup"] = 1000.0 * (time.perf_counter() - t0)
        with figure_renderer(positions, skeleton, options) as figure, \
                MeshRenderer(skin, matrices, options, root=positions[:, 0], two_sided=True) as open_, \
                MeshRenderer(skin, matrices, options, root=positions[:, 0],
                             figure=drawn_figure(positions, skeleton)) as both:
            renderers = {"stick figure": figure, "mesh": mesh, "mesh, both sides": open_, "mesh + bones": both}
            for renderer in renderers.values():
                renderer.frames(range(min(10, frames)))                 # warm caches
            # Rounds taken in turn, so that load from elsewhere on the machine falls on all of them alike.
            for start in range(0, frames, max(1, frames // rounds)):
                chunk = range(start, min(start + max(1, frames // rounds), frames))
                for name, renderer in renderers.items():
                    samples[name] += median_ms_each(renderer.render, chunk)
    for name, times in samples.items():
        result[name] = statistics.median(times)
    result["skinning"] = median_ms(lambda i: skin_vertices(skin, matrices[i]), frames)
    both_steps = median_ms(lambda i: skin.normals(skin_vertices(skin, matrices[i])), frames)
    result["normals"] = both_steps - result["skinning"]
    out("  per frame (median ms)")
    for name in samples:
        out(f"    {name:26s} {result[name]:8.2f}")
    out(f"    of which skinning          {result['skinning']:8.2f}")
    out(f"    of which normals           {result['normals']:8.2f}")
    out(f"  mesh renderer set-up (bounds of {frames} skinned frames, GL): {result['setup']:.0f} ms")
    out(f"  ratio mesh / stick figure: {result['mesh'] / result['stick figure']:.2f}x (target: at most 2x); "
        f"drawn from both sides, as an open mesh is: {result['mesh, both sides'] / result['stick figure']:.2f}x")
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="120 frames")
    ap.add_argument("--frames", type=int, help="motion length (default 600, 120 with --quick)")
    ap.add_argument("--bones", type=int, default=60)
    ap.add_argument("--size", type=int, default=480)
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT / "bench"))
    from run import make_motion, make_skeleton

    from preview.skeletons.schema import parse_skeleton

    doc = make_skeleton(args.bones)
    frames = args.frames or (120 if args.quick else 600)
    compare(make_motion(doc, frames, np.random.default_rng(1)), parse_skeleton(doc), args.size)
    return 0


if __name__ == "__main__":
    sys.exit(main())
