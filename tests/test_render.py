"""Rendering through OSMesa (and EGL where it loads): conventions seen in pixels, memory, refusals.

GL state is per process, so anything that needs another platform or a broken
library runs in a subprocess.
"""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from bench.node_renderer import NodeRenderer  # the benchmark's baseline, a cross-check of the pictures
from preview.errors import RenderError
from preview.render import base as render_base
from preview.render.platform import load_pyrender
from preview.render.stick import FigureRenderer
from preview.view import plan as render_module
from preview.view.options import RenderOptions
from support.rendering import render_frames
from support.synthetic import walker

ROOT = Path(__file__).resolve().parents[1]
SMALL = (128, 128)


def figure_mask(img, background=None):
    bg = np.round(np.asarray(RenderOptions().background if background is None else background) * 255)
    return np.abs(img.astype(int) - bg).max(axis=2) > 10


def centroid(img):
    """(x, y) of the figure's pixels, x to the right and y down, in pixels."""
    ys, xs = np.nonzero(figure_mask(img))
    assert len(xs) > 30, "the figure should cover some pixels"
    return xs.mean(), ys.mean()


def translated(direction, frames=8, step=0.3):
    """Frame 0 of the walk, moved by ``step`` metres along ``direction`` per frame."""
    positions, parents, colors = walker(1, 21)
    shift = np.arange(frames)[:, None, None] * step * np.asarray(direction, dtype=float)
    return positions + shift, parents, colors


def run_python(code: str, env=None, timeout=60):
    full_env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), str(ROOT / "tests")]))   # preview, support.*
    full_env.pop("PYOPENGL_PLATFORM", None)
    full_env.update(env or {})
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=ROOT, env=full_env,
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("azimuth,direction,axis,sign", [
    (0.0, (1, 0, 0), 0, +1),       # front view: +X goes right
    (0.0, (0, 1, 0), 1, -1),       # +Y goes up (rows count down)
    (90.0, (0, 0, -1), 0, +1),     # camera on +X: -Z goes right
    (-90.0, (0, 0, 1), 0, +1),     # camera on -X: +Z goes right
])
def test_camera_convention_in_pixels(azimuth, direction, axis, sign):
    positions, parents, colors = translated(direction)
    options = RenderOptions(size=SMALL, azimuth=azimuth, elevation=0.0, ground=False, follow=False)
    with FigureRenderer(positions, parents, colors, options=options) as r:
        first, last = centroid(r.render(0)), centroid(r.render(len(positions) - 1))
    assert sign * (last[axis] - first[axis]) > 20
    assert abs(last[1 - axis] - first[1 - axis]) < 10


def test_whole_motion_stays_in_the_picture():
    positions, parents, colors = walker(60, 21)
    options = RenderOptions(size=SMALL, azimuth=-90.0, ground=False)
    with FigureRenderer(positions, parents, colors, options=options) as r:
        for img in r.frames(range(0, 60, 6)):
            mask = figure_mask(img)
            assert mask.any()
            assert not (mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any())


def test_follow_keeps_the_figure_centred():
    positions, parents, colors = translated((1, 0, 0), frames=10, step=0.5)
    for follow, expect_centred in ((True, True), (False, False)):
        options = RenderOptions(size=SMALL, follow=follow, ground=False)
        with FigureRenderer(positions, parents, colors, options=options) as r:
            xs = [centroid(r.render(f))[0] for f in (0, 9)]
        centred = all(abs(x - SMALL[0] / 2) < 10 for x in xs)
        assert centred == expect_centred


@pytest.mark.slow
def test_program_count_and_memory_stay_flat():
    positions, parents, colors = walker(300, 60)
    with FigureRenderer(positions, parents, colors, options=RenderOptions(size=SMALL)) as r:
        programs = r.program_count
        assert programs >= 1
        for f in range(20):
            r.render(f)
        rss = _rss_mb()
        for f in range(20, 300):
            r.render(f)
            if f % 50 == 0:
                assert r.program_count == programs
        grown = _rss_mb() - rss
        assert r.program_count == programs
    assert grown < 15, f"resident memory grew {grown:.1f} MB over 280 frames"


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def test_pyrenders_own_pass_keeps_its_programs_over_hundreds_of_frames():
    """The flat-count check above draws through the replay (preview.render.drawlist), which looks no
    program up. pyrender's own pass looks one up per primitive per frame: the count must stay flat
    there too, whichever PyOpenGL is installed (the cache is mended only where its key misses)."""
    p, par, col = walker(6, 21)
    with FigureRenderer(p, par, col, options=RenderOptions(size=(32, 32))) as r:
        programs = r.program_count
        for _ in range(200):
            r._gl.renderer.render(r.scene, r._gl.flags)
        assert r.program_count == programs


def test_the_baseline_renderer_alone_keeps_its_programs():
    """bench/node_renderer.py draws through pyrender's OffscreenRenderer, not our GL context: in a
    process where nothing else has mended the shader cache (the benchmark's baseline script), it
    must mend it itself, or every frame compiles a program per node (hundreds of MB a frame)."""
    result = run_python("""
        from bench.node_renderer import NodeRenderer
        from preview.view.options import RenderOptions
        from support.synthetic import walker
        with NodeRenderer(*walker(6, 21), options=RenderOptions(size=(32, 32), shadow=False)) as r:
            programs = r.program_count
            for f in range(6):
                r.render(f)
            print(programs, r.program_count)
    """)
    assert result.returncode == 0, result.stderr
    first, last = result.stdout.split()
    assert first == last


def test_the_shader_cache_is_mended_exactly_where_its_key_misses():
    import OpenGL.contextdata

    from preview.render import compat

    with FigureRenderer(*walker(2, 21), options=RenderOptions(size=(16, 16))) as r:
        r._gl.platform.make_current()
        stable = compat.context_key_is_stable(OpenGL.contextdata.getContext)
        assert r._gl.mended_shader_cache == (not stable)
        assert compat.shader_cache_mended(r._pyrender) == (not stable)
        assert compat.mend_shader_cache(r._pyrender) == (not stable)     # again: nothing changes
    # The detector itself, on keys as PyOpenGL gives them.
    assert compat.context_key_is_stable(lambda: 94102914354064)

    class Pointer:                      # PyOpenGL 3.1's OSMesa pointers: equal hashes, unequal ==
        def __hash__(self):
            return 1

    assert not compat.context_key_is_stable(Pointer)


def test_lighting_shows_the_colour_where_the_light_falls():
    base = np.array([[0.5, 0.2, 0.1]] * 3) ** 2.2
    light = np.array([0.0, 1.0, 0.0])
    lit, side, back = render_module.shade(np.array([[0, 1.0, 0], [1.0, 0, 0], [0, -1.0, 0]]), base, light)
    np.testing.assert_allclose(lit, (base[0] * (render_module.AMBIENT + render_module.KEY_LIGHT)) ** (1 / 2.2))
    np.testing.assert_allclose(side, back)                       # ambient only, whatever the way it faces
    assert np.all(lit > side) and np.all(side > 0)


def test_same_input_gives_identical_pixels():
    positions, parents, colors = walker(20, 30)
    options = RenderOptions(size=(160, 120))
    with FigureRenderer(positions, parents, colors, options=options) as r:
        a = r.render(7)
        r.render(13)
        b = r.render(7)
    with FigureRenderer(positions, parents, colors, options=options) as r:
        c = r.render(7)
    assert a.shape == (120, 160, 3) and a.dtype == np.uint8
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, c)


def test_matches_the_node_per_bone_baseline():
    positions, parents, colors = walker(20, 21)
    # The baseline's pictures come out single-sampled here: compare the drawing, not the smoothing.
    options = RenderOptions(size=(160, 160), shadow=False, azimuth=-60.0, antialias="none")
    with FigureRenderer(positions, parents, colors, options=options) as fast, \
            NodeRenderer(positions, parents, colors, options=options) as slow:
        for f in (0, 11):
            a, b = fast.render(f), slow.render(f)
            differ = (np.abs(a.astype(int) - b).max(axis=2) > 12).mean()
            assert differ < 0.01, f"frame {f}: {differ:.2%} of pixels differ"
            assert figure_mask(a).sum() > 200


@pytest.mark.parametrize("antialias", ["fxaa", "msaa", True])
def test_antialiased_picture_is_the_same_picture(antialias):
    positions, parents, colors = walker(5, 21)
    pictures = []
    for mode in ("none", antialias):
        options = RenderOptions(size=(96, 72), antialias=mode)
        with FigureRenderer(positions, parents, colors, options=options) as r:
            pictures.append(r.render(3).astype(int))
    plain, smooth = pictures
    assert smooth.shape == plain.shape == (72, 96, 3)
    assert np.abs(plain - smooth).mean() < 4                     # same place, same colours, softer edges
    changed = np.abs(plain - smooth).max(axis=2) > 0
    assert changed.any()
    assert changed.mean() < 0.2                                   # edges only


def test_antialiasing_is_on_by_default_and_false_means_none():
    positions, parents, colors = walker(2, 21)
    pictures = {}
    for mode in (None, "none", False, "fxaa"):
        options = RenderOptions(size=(64, 64)) if mode is None else RenderOptions(size=(64, 64), antialias=mode)
        with FigureRenderer(positions, parents, colors, options=options) as r:
            pictures[mode] = r.render(1)
    assert np.array_equal(pictures[None], pictures["fxaa"])
    assert np.array_equal(pictures[False], pictures["none"])
    assert not np.array_equal(pictures["none"], pictures["fxaa"])
    with pytest.raises(RenderError, match="antialias must be one of"):
        FigureRenderer(positions, parents, colors, options=RenderOptions(antialias="smooth"))


def test_odd_sizes_are_read_back_whole():
    positions, parents, colors = walker(3, 21)
    with FigureRenderer(positions, parents, colors, options=RenderOptions(size=(101, 67), ground=False)) as r:
        img = r.render(1)
    assert img.shape == (67, 101, 3)
    x, y = centroid(img)
    assert abs(x - 50) < 15 and abs(y - 33) < 15                 # not sheared by row padding


def test_frames_and_render_frames():
    positions, parents, colors = walker(6, 21)
    options = RenderOptions(size=(48, 32))
    pictures = list(render_frames(positions, parents, colors, options=options))
    assert len(pictures) == 6 and all(p.shape == (32, 48, 3) for p in pictures)
    with FigureRenderer(positions, parents, colors, options=options) as r:
        again = list(r.frames([5, 0]))
        np.testing.assert_array_equal(again[0], pictures[5])
        with pytest.raises(IndexError):
            r.render(6)
    r.close()                                                    # twice is fine
    with pytest.raises(RenderError):
        r.render(0)


@pytest.mark.parametrize("size", [(8193, 480), (480, 8193), (15, 480), (0, 0), (-5, 100), (480.5, 480),
                                  ("big", 4), (480,), None])
def test_absurd_sizes_are_refused_before_any_gl(size, monkeypatch):
    def no_gl(*args, **kwargs):
        raise AssertionError("GL must not start for a refused size")

    monkeypatch.setattr(render_base, "load_pyrender", no_gl)    # where the renderer looks it up
    positions, parents, colors = walker(2, 21)
    with pytest.raises(RenderError):
        FigureRenderer(positions, parents, colors, options=RenderOptions(size=size))


def test_bad_input_is_refused():
    positions, parents, colors = walker(2, 21)
    bad = positions.copy()
    bad[1, 3, 0] = np.nan
    for args in [(bad, parents, colors), (positions[:, :20], parents, colors), (positions, parents, colors[:5]),
                 (positions, np.arange(21), colors)]:
        with pytest.raises(RenderError):
            FigureRenderer(*args, options=RenderOptions(size=SMALL))


def test_another_backend_in_the_same_process_is_refused():
    load_pyrender("osmesa")
    with pytest.raises(RenderError, match="new process"):
        load_pyrender("egl")
    with pytest.raises(RenderError, match="unknown backend"):
        load_pyrender("vulkan")


@pytest.mark.slow
def test_missing_osmesa_says_what_to_install():
    result = run_python("""
        import ctypes
        real_init = ctypes.CDLL.__init__
        def no_osmesa(self, name, *args, **kwargs):
            if name and "OSMesa" in str(name):
                raise OSError(f"{name}: cannot open shared object file: No such file or directory")
            real_init(self, name, *args, **kwargs)
        ctypes.CDLL.__init__ = no_osmesa
        from preview import RenderError
        from preview.render.stick import FigureRenderer
        from preview.view.options import RenderOptions
        from support.synthetic import walker
        try:
            FigureRenderer(*walker(2, 21), options=RenderOptions(size=(32, 32)))
        except RenderError as exc:
            print(exc)
        else:
            print("rendered anyway")
    """)
    assert result.returncode == 0, result.stderr
    message = result.stdout.strip()
    assert "apt-get install libosmesa6" in message
    assert "\n" not in message


@pytest.mark.slow
def test_a_foreign_pyopengl_platform_variable_is_overridden():
    result = run_python("""
        import os
        from preview.render.stick import FigureRenderer
        from preview.view.options import RenderOptions
        from support.synthetic import walker
        with FigureRenderer(*walker(2, 21), options=RenderOptions(size=(32, 32))) as r:
            print(os.environ["PYOPENGL_PLATFORM"], r.render(1).shape)
    """, env={"PYOPENGL_PLATFORM": "glx"})
    assert result.returncode == 0, result.stderr
    assert result.stdout.split()[0] == "osmesa"


@pytest.mark.slow
def test_egl_backend_draws_the_same_picture(tmp_path):
    positions, parents, colors = walker(4, 21)
    np.save(tmp_path / "positions.npy", positions)
    result = run_python(f"""
        import numpy as np
        from preview import RenderError
        from preview.render.stick import FigureRenderer
        from preview.view.options import RenderOptions
        from support.synthetic import walker
        _, parents, colors = walker(1, 21)
        positions = np.load({str(tmp_path / "positions.npy")!r})
        from preview.render.platform import loaded_backend
        options = RenderOptions(size=(96, 96), backend="egl")
        try:
            with FigureRenderer(positions, parents, colors, options=options) as r:
                np.save({str(tmp_path / "egl.npy")!r}, r.render(2))
                with FigureRenderer(positions, parents, colors, options=options) as second:   # beside it
                    beside = bool((second.render(2) == r.render(2)).all())
            with FigureRenderer(positions, parents, colors, options=options) as third:        # after it
                after = bool((third.render(2) == np.load({str(tmp_path / "egl.npy")!r})).all())
            print("ok", loaded_backend(), beside, after)
        except RenderError as exc:
            print("no EGL:", exc)
    """)
    assert result.returncode == 0, result.stderr
    if result.stdout.startswith("no EGL: cannot load"):
        pytest.skip(result.stdout.strip())
    # A second and a third renderer in the process draw as the first: the backend it recorded is egl.
    assert result.stdout.strip() == "ok egl True True", result.stdout
    egl = np.load(tmp_path / "egl.npy")
    with FigureRenderer(positions, parents, colors, options=RenderOptions(size=(96, 96))) as r:
        osmesa = r.render(2)
    assert (np.abs(egl.astype(int) - osmesa).max(axis=2) > 12).mean() < 0.01


def test_frames_smoothed_while_the_next_is_drawn_are_the_frames_render_gives():
    positions, parents, colors = walker(6, 21)
    with FigureRenderer(positions, parents, colors, options=RenderOptions(size=(64, 48))) as r:
        streamed = list(r.frames([4, 1, 5]))
        single = [r.render(f) for f in (4, 1, 5)]
    assert all(np.array_equal(a, b) for a, b in zip(streamed, single))
