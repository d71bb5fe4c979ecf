"""Benchmark: mot-preview against the straightforward pyrender loop, measured in the same run.

    python bench/run.py            # per-frame parts at 600 frames, whole commands 3 times (15-20 minutes)
    python bench/run.py --quick    # per-frame parts at 120 frames, whole commands once (about 5 minutes)
    python bench/run.py --whole-only MP4,WebP --repeats 7     # those whole commands only, alternated

The workload is built with the project's own writer: a 60-bone skeleton and
a motion whose curves use all four families. Printed, as medians over
repeated runs:

- decode + sample + FK: ``read_mot`` → ``sample_channels`` → world joints;
- render ms/frame: ours (``FigureRenderer``) and the baseline
  (``NodeRenderer``: one pyrender node per joint and per bone, stock
  offscreen renderer, shader-cache mend applied where needed) over the same poses;
- smooth edges: CPU ms/frame of ours with and without antialiasing, and
  their ratio (the default picture's cost);
- encode ms/frame: ours (streaming GIF with one palette, unfiltered PNG at
  zlib level 1) and the baseline (imageio's default GIF and PNG writers);
- whole command at 600 frames (``--whole-frames``), whatever ``--quick``
  says, for every output (GIF, PNG directory, MP4, WebP, a 9-frame contact
  sheet): wall time, CPU time and peak resident memory of ``mot-preview``
  against a script doing the straightforward thing (``bench/baseline.py``),
  the two alternated, and their ratios (docs/benchmark.md);
- the ``--model`` path as a whole command: the bundled creature's walk slowed to
  600 frames, as a GIF, against the stick figure of the same motion (the
  baseline cannot draw a model);
- the skinned mesh of ``--model`` against the stick figure, per frame (``bench/skinned.py``);
- without ``--quick``, peak memory of ours for GIF, PNG and MP4 at 1800
  frames, to set beside the 600-frame rows (flat in frame count).

What it measured, run by run, is in docs/benchmark.md ("Measured") and
docs/speed.md ("Where that leaves a whole command"), not repeated here.

Numbers only: nothing here asserts a time. The machine may be shared: every
ratio is of two medians measured in the same run; CPU time moves less than
wall time when other work competes for the cores, and the load average is
printed before and after the whole commands.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from precompile import compile_package  # noqa: E402  (bench/precompile.py)

from preview.mot.motion import Curve, Motion  # noqa: E402
from preview.mot.read import read_mot  # noqa: E402
from preview.mot.write import write_mot  # noqa: E402
from preview.posing.posed import pose_motion  # noqa: E402
from preview.posing.sample import sample_channels  # noqa: E402
from preview.render.motion import drawn_figure  # noqa: E402
from preview.skeletons.loader import load_skeleton  # noqa: E402

FAMILIES = ("quantized", "semi", "full", "single")
#: The outputs of the whole commands, as --whole-only names them.
KINDS = ("GIF", "PNG", "MP4", "WebP", "sheet")
#: Default address-space limit, GB: every process here peaks under 2 GB of resident memory (the
#: baseline holds its 600 frames, 0.4 GB, and stacks them); llvmpipe and ffmpeg map more than they
#: touch. A run that grew to 23 GB (the baseline's shader cache missing) now stops at this.
MEMORY_CAP_GB = 8.0


def make_skeleton(bones: int = 60) -> dict:
    """A humanoid-like tree: spine, head, four limbs, and chains of fingers/toes up to ``bones``."""
    spec = [("root", None, (0, 0.95, 0))]
    spine = ["spine1", "spine2", "chest", "neck", "head"]
    parent = "root"
    for name in spine:
        spec.append((name, parent, (0, 0.12, 0)))
        parent = name
    for side, sx in (("l", 1), ("r", -1)):
        spec += [(f"{side}_upper_arm", "chest", (0.18 * sx, 0.05, 0)), (f"{side}_lower_arm", f"{side}_upper_arm",
                                                                         (0.28 * sx, 0, 0)),
                 (f"{side}_hand", f"{side}_lower_arm", (0.25 * sx, 0, 0)),
                 (f"{side}_upper_leg", "root", (0.1 * sx, -0.05, 0)), (f"{side}_lower_leg", f"{side}_upper_leg",
                                                                        (0, -0.42, 0)),
                 (f"{side}_foot", f"{side}_lower_leg", (0, -0.42, 0.02))]
    k = 0
    while len(spec) < bones:
        side, sx = (("l", 1), ("r", -1))[k % 2]
        finger = k // 2
        base = f"{side}_hand"
        for seg in range(3):
            if len(spec) >= bones:
                break
            name = f"{side}_finger{finger}_{seg}"
            spec.append((name, base, (0.04 * sx, 0, 0.02 * (finger - 2)) if seg == 0 else (0.03 * sx, 0, 0)))
            base = name
        k += 1
    return {"name": "bench", "bones": [
        {"name": n, "index": i - 1, "parent": p, "translation": list(t)} for i, (n, p, t) in enumerate(spec)]}


def make_motion(skeleton: dict, frames: int, rng: np.random.Generator) -> Motion:
    """Three rotation curves per bone (up to the format's 254), cycling through the four families."""
    curves = []
    for b, bone in enumerate(skeleton["bones"]):
        for axis in range(3):
            if len(curves) >= 250:
                break
            family = FAMILIES[(3 * b + axis) % 4]
            if family == "single":
                curves.append(Curve.make(bone["index"], "single", 3 + axis, [0], [rng.normal(scale=0.1)]))
                continue
            key_frames = np.arange(0, frames, 10)
            values = 0.4 * np.sin(key_frames / frames * 2 * np.pi * 4 + b + axis)
            tangents = np.gradient(values) if len(values) > 1 else np.zeros(1)
            curves.append(Curve.make(bone["index"], family, 3 + axis, key_frames, values, tangents, tangents))
    if skeleton["bones"]:
        curves.append(Curve.make(-1, "full", "position.x", [0, frames - 1], [0.0, 1.0], [0.0, 0.0], [0.0, 0.0]))
    return Motion(frames, True, curves)


def cap_memory(gb: float) -> None:
    """Limit this process's address space (inherited by the commands it runs) to ``gb`` GB."""
    if gb > 0:
        import resource
        limit = int(gb * 2**30)
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def median(xs):
    return statistics.median(xs) if xs else float("nan")


def run_command(argv: list[str]) -> tuple[float, float, float]:
    """Wall seconds, peak resident MB and CPU seconds of one command, run under bench/peak.py."""
    with tempfile.NamedTemporaryFile(suffix=".peak") as peak:
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, str(ROOT / "bench" / "peak.py"), peak.name, *argv],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            raise SystemExit(f"{' '.join(argv)} failed:\n{proc.stderr}")
        hwm, cpu = open(peak.name).read().split()
        return wall, int(hwm) / 1024.0, float(cpu)


def time_per_frame(fn, count: int, clock=time.perf_counter) -> list[float]:
    out = []
    for i in range(count):
        t0 = clock()
        fn(i)
        out.append(clock() - t0)
    return out


def long_and_large(work: Path, skel_path: Path, skeleton_json: dict, args, repeats: int) -> None:
    """Memory of long GIF, PNG and MP4 runs (not with ``--quick``), and decode + sample time of a file
    with many long curves."""
    size = f"{args.size}x{args.size}"
    if not args.quick:
        long_frames = 1800
        long_path = work / "long.mot"
        long_path.write_bytes(write_mot(make_motion(skeleton_json, long_frames, np.random.default_rng(2))))
        print(f"\nlong input: {long_frames} frames, {size}            wall s   peak RSS MB")
        for kind, out in (("GIF", str(work / "long.gif")), ("PNG", str(work / "longpng") + "/"),
                          ("MP4", str(work / "long.mp4"))):
            wall, rss, _ = run_command(["-m", "preview", str(long_path), "--skeleton", str(skel_path), "-o", out,
                                        "--size", size, "-q"])
            print(f"  ours {kind:33s} {wall:7.2f} {rss:11.0f}")

    rng = np.random.default_rng(3)
    curves = []
    for i in range(250):
        family = ("quantized", "semi", "full")[i % 3]
        key_frames = np.arange(10_000) * (1 if family == "quantized" else 6)
        curves.append(Curve.make(i % 100, family, i % 9, key_frames, *rng.normal(size=(3, 10_000))))
    big = work / "big.mot"
    big.write_bytes(write_mot(Motion(60_000, True, curves)))
    times = []
    for _ in range(max(3, repeats)):
        t0 = time.perf_counter()
        sample_channels(read_mot(big), np.arange(1800))
        times.append(time.perf_counter() - t0)
    print(f"  decode + sample, 250 curves x 10 000 keys ({big.stat().st_size / 1e6:.0f} MB) at 1800 frames: "
          f"{1000 * median(times):.0f} ms")


def load() -> str:
    """The 1-, 5- and 15-minute load averages, for the record: other work shares the cores."""
    return " ".join(f"{x:.1f}" for x in os.getloadavg())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="120 frames, fewer repeats: under a minute")
    ap.add_argument("--frames", type=int, help="motion length (default 600, 120 with --quick)")
    ap.add_argument("--bones", type=int, default=60)
    ap.add_argument("--size", type=int, default=480)
    ap.add_argument("--repeats", type=int, help="repeats of each whole command (default 3, 1 with --quick)")
    ap.add_argument("--whole-frames", type=int, default=600, help="motion length of the whole commands (600)")
    ap.add_argument("--whole-only", metavar="KINDS", help="only the whole commands of these outputs, comma-separated "
                    f"({', '.join(KINDS)}): no per-frame parts, no --model, no long runs")
    ap.add_argument("--memory-cap", type=float, default=MEMORY_CAP_GB, metavar="GB",
                    help=f"address-space limit of this process and every command it runs ({MEMORY_CAP_GB:g} GB; "
                         "0: none), so that a leak fails a run instead of filling a shared machine")
    args = ap.parse_args(argv)
    cap_memory(args.memory_cap)
    compile_package(ROOT)               # bench/precompile.py: time what an installed package does
    only = None if args.whole_only is None else [k.strip() for k in args.whole_only.split(",")]
    if only is not None and not set(only) <= set(KINDS):
        ap.error(f"--whole-only: expected some of {', '.join(KINDS)}")
    frames = args.frames or (120 if args.quick else 600)
    repeats = args.repeats or (1 if args.quick else 3)
    size = (args.size, args.size)

    work = Path(tempfile.mkdtemp(prefix="mot-preview-bench-"))
    skeleton_json = make_skeleton(args.bones)
    skel_path = work / "bench.json"
    import json
    skel_path.write_text(json.dumps(skeleton_json))
    motion = make_motion(skeleton_json, frames, np.random.default_rng(1))
    mot_path = work / "bench.mot"
    mot_path.write_bytes(write_mot(motion))
    families = sorted({c.family for c in read_mot(mot_path).curves})
    print(f"workload: {args.bones} bones, {frames} frames, {len(motion.curves)} curves ({', '.join(families)}), "
          f"{args.size}x{args.size}")
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"Python {platform.python_version()}, numpy {np.__version__}")

    if only is None:
        per_frame_parts(mot_path, skel_path, work, frames, repeats, size)

    # Whole commands in fresh processes, every output format, ours and the baseline alternated,
    # on a motion of --whole-frames frames (the per-frame parts above may use a shorter one).
    whole_frames = args.whole_frames
    whole_path = mot_path
    if whole_frames != frames:
        whole_path = work / "whole.mot"
        whole_path.write_bytes(write_mot(make_motion(skeleton_json, whole_frames, np.random.default_rng(1))))
    env_note = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = str(ROOT) + (os.pathsep + env_note if env_note else "")
    sheet = 9
    outputs = [(label, name) for key, label, name in (
        ("GIF", "GIF", "c.gif"), ("PNG", "PNG dir", "cpng/"), ("MP4", "MP4", "c.mp4"), ("WebP", "WebP", "c.webp"),
        ("sheet", f"sheet {sheet}", "sheet.png")) if only is None or key in only]
    whole, walls = {}, {}
    load_before = load()
    for kind, name in outputs:
        out, is_sheet = f"{work}/{name}", kind.startswith("sheet")      # a Path would drop the trailing /
        ours = ["-m", "preview", str(whole_path), "--skeleton", str(skel_path), "-o", out,
                "--size", f"{args.size}x{args.size}", "-q"] + (["--sheet", str(sheet)] if is_sheet else [])
        base = [str(ROOT / "bench" / "baseline.py"), str(whole_path), str(skel_path), f"{work}/b{name}",
                str(args.size)] + ([str(sheet)] if is_sheet else [])
        runs = {"baseline": [], "ours": []}
        for _ in range(repeats):
            for who, cmd in (("baseline", base), ("ours", ours)):
                runs[who].append(run_command(cmd))
        for who, rs in runs.items():
            whole[who, kind] = (median([r[0] for r in rs]), max(r[1] for r in rs), median([r[2] for r in rs]))
            walls[who, kind] = [r[0] for r in rs]
    model_runs = None if only is not None else model_path(work, whole_frames, args.size, repeats)
    print(f"\nwhole command, {whole_frames} frames, {args.size}x{args.size} (median of {repeats}; load average "
          f"{load_before} before, {load()} after)")
    print("                                          wall s   CPU s   ms/frame   peak RSS MB")
    for (who, kind), (wall, rss, cpu) in whole.items():
        print(f"  {who + ' ' + kind:38s} {wall:7.2f} {cpu:7.2f} {1000 * wall / whole_frames:9.2f} {rss:11.0f}"
              f"   ({', '.join(f'{w:.2f}' for w in walls[who, kind])})")
    print(f"ratio baseline / ours, whole command, {whole_frames} frames     wall             CPU")
    for kind, _ in outputs:
        (bw, _, bc), (ow, _, oc) = whole["baseline", kind], whole["ours", kind]
        print(f"  {kind:12s} {bw:7.2f} / {ow:6.2f} s = {bw / ow:5.1f}x   {bc:7.2f} / {oc:6.2f} s = {bc / oc:5.1f}x")
    if model_runs is not None:
        stick, model = ({k: median([r[i] for r in model_runs[who]]) for i, k in ((0, "wall"), (2, "cpu"))}
                        for who in ("stick", "model"))
        print(f"  --model GIF (the bundled creature's walk, {whole_frames} frames): {model['wall']:.2f} s wall, "
              f"{model['cpu']:.2f} s CPU; its stick figure {stick['wall']:.2f} s, {stick['cpu']:.2f} s: "
              f"{model['wall'] / stick['wall']:.2f}x wall, {model['cpu'] / stick['cpu']:.2f}x CPU")
        from skinned import compare as compare_skinned  # bench/skinned.py: the --model mesh on the same poses
        motion = read_mot(mot_path)
        compare_skinned(motion, load_skeleton(skel_path), args.size)
        long_and_large(work, skel_path, skeleton_json, args, repeats)
    import shutil
    shutil.rmtree(work, ignore_errors=True)
    return 0


def per_frame_parts(mot_path: Path, skel_path: Path, work: Path, frames: int, repeats: int, size) -> None:
    """Decode + sample + FK, then render, smoothing and encoding per frame, ours against the baseline.

    Holds every frame of both renderers (0.7 MB each at 480 x 480) for the encoders: a function of
    its own, so that they are let go before the whole commands run beside this process."""
    from bench.node_renderer import NodeRenderer
    from preview.output.gif import GifWriter
    from preview.output.png import PngWriter
    from preview.render.stick import FigureRenderer
    from preview.view.options import RenderOptions

    # decode + sample + FK
    skeleton = load_skeleton(skel_path)
    decode = []
    for _ in range(max(5, repeats * 3)):
        t0 = time.perf_counter()
        m = read_mot(mot_path)
        positions = pose_motion(m, skeleton, channels=sample_channels(m), warn=None)
        decode.append(time.perf_counter() - t0)
    print(f"\ndecode + sample + FK ({frames} frames): {1000 * median(decode):.1f} ms "
          f"({1000 * median(decode) / frames:.3f} ms/frame)")

    # Render and encode, frame by frame, same poses for both.
    pos, parents, colors, radii = drawn_figure(positions, skeleton)
    rendered = {}
    render_ms = {}
    for name, cls, options in (("baseline", NodeRenderer, RenderOptions(size=size, shadow=False)),
                               ("ours", FigureRenderer, RenderOptions(size=size))):
        with cls(pos, parents, colors, radii, options) as renderer:
            # Timed without keeping the pictures, as a command streams them: holding hundreds
            # of fresh 0.7 MB arrays adds page faults to whichever renderer runs second.
            render_ms[name] = 1000 * median(time_per_frame(renderer.render, frames))
            rendered[name] = [renderer.render(i) for i in range(frames)]  # untimed: input for the encoders

    # The default picture's cost: CPU time per frame (GL's threads included) with and without
    # smoothing, alternated so that both see the same competition for the cores.
    smooth_cpu = {"none": [], "fxaa": []}
    for _ in range(max(2, repeats)):
        for mode in smooth_cpu:
            with FigureRenderer(pos, parents, colors, radii, RenderOptions(size=size, antialias=mode)) as renderer:
                smooth_cpu[mode].append(1000 * median(time_per_frame(renderer.render, frames, clock=time.process_time)))

    ours_frames = rendered["ours"]
    palette = [ours_frames[i] for i in np.linspace(0, frames - 1, 8).astype(int)]
    gif = GifWriter(str(work / "ours.gif"), 30, True, palette)
    gif_ms = 1000 * median(time_per_frame(lambda i: gif.add(ours_frames[i]), frames))
    gif.commit()
    png = PngWriter(str(work / "png"), "png-dir")
    png_ms = 1000 * median(time_per_frame(lambda i: png.add(ours_frames[i]), frames))
    png.commit()

    import imageio.v3 as iio
    base_frames = rendered["baseline"]
    t0 = time.perf_counter()
    iio.imwrite(work / "baseline.gif", np.stack(base_frames), duration=1000 / 30, loop=0)
    base_gif_ms = 1000 * (time.perf_counter() - t0) / frames
    os.makedirs(work / "bpng", exist_ok=True)
    base_png_ms = 1000 * median(time_per_frame(
        lambda i: iio.imwrite(work / "bpng" / f"frame_{i:04d}.png", base_frames[i]), frames))

    print("\nper frame (median ms)          baseline      ours")
    print(f"  render                      {render_ms['baseline']:9.2f} {render_ms['ours']:9.2f}")
    print(f"  encode GIF                  {base_gif_ms:9.2f} {gif_ms:9.2f}")
    print(f"  encode PNG                  {base_png_ms:9.2f} {png_ms:9.2f}")
    plain, smooth = median(smooth_cpu["none"]), median(smooth_cpu["fxaa"])
    print(f"\nsmooth edges, ours, CPU ms/frame: {plain:.2f} without, {smooth:.2f} with (default) = "
          f"{smooth / plain:.2f}x")
    ours_gif_frame = render_ms["ours"] + gif_ms
    base_gif_frame = render_ms["baseline"] + base_gif_ms
    print("\nratio baseline / ours, per frame")
    print(f"  render + GIF encode          {base_gif_frame:.2f} / {ours_gif_frame:.2f} ms = "
          f"{base_gif_frame / ours_gif_frame:.1f}x")
    print(f"  render + PNG encode          {render_ms['baseline'] + base_png_ms:.2f} / "
          f"{render_ms['ours'] + png_ms:.2f} ms = "
          f"{(render_ms['baseline'] + base_png_ms) / (render_ms['ours'] + png_ms):.1f}x")


def model_path(work: Path, whole_frames: int, size: int, repeats: int) -> dict:
    """The skinned --model path, whole command: the bundled creature's walk (41 frames) slowed to
    whole_frames output frames, as a GIF, against the stick figure of the same motion and
    skeleton in the same run (the baseline cannot draw a game model)."""
    creature = ROOT / "assets/game/creature.dat"
    slowed = ["--speed", f"{40 / (whole_frames - 0.5):.9f}", "--size", f"{size}x{size}", "-q"]
    model_runs = {"stick": [], "model": []}
    for _ in range(repeats):
        model_runs["stick"].append(run_command(["-m", "preview", f"{creature}:0001.mot", "--skeleton",
                                                f"{creature}:0000.md", "-o", f"{work}/stick.gif", *slowed]))
        model_runs["model"].append(run_command(["-m", "preview", f"{creature}:0001.mot", "--model",
                                                f"{creature}:0000.md", "-o", f"{work}/model.gif", *slowed]))
    return model_runs


if __name__ == "__main__":
    sys.exit(main())
