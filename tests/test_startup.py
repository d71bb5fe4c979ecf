"""A command's start-up: what a render does not use, it does not import."""

from __future__ import annotations

import subprocess
import sys

import pytest

from conftest import ROOT

WOLF = ROOT / "assets/skeletons/wolf.json"
TROT = ROOT / "assets/motions/wolf_trot.mot"


@pytest.mark.slow
def test_a_render_without_a_terminal_imports_no_progress_bar_no_multiprocessing_and_no_server(tmp_path):
    # tqdm only for a bar that shows, multiprocessing only for an output worth a second process,
    # http.server only for watch --serve; none of them is imported by pyrender, trimesh or numpy.
    code = ("import sys; from preview.cli.main import main; code = main(sys.argv[1:]);"
            "unused = sorted({m.split('.')[0] for m in sys.modules} & {'tqdm', 'multiprocessing', 'http'});"
            "print('UNUSED', unused, code, file=sys.stderr)")
    proc = subprocess.run([sys.executable, "-c", code, str(TROT), "--skeleton", str(WOLF), "-o",
                           str(tmp_path / "out.gif"), "--size", "32x32", "--end", "3"],
                          capture_output=True, text=True, cwd=str(ROOT))
    assert proc.returncode == 0, proc.stderr
    assert "UNUSED [] 0" in proc.stderr, proc.stderr
    assert (tmp_path / "out.gif").stat().st_size > 0


def _threads_after_numpy(env_extra: dict) -> tuple[str, int]:
    """OPENBLAS_NUM_THREADS as the command sets it, and the threads of a process that imported the
    command's module and then numpy and scipy (OpenBLAS starts its workers at their import)."""
    import os

    code = ("import os, preview.__main__, numpy, scipy.linalg;"
            "print(os.environ.get('OPENBLAS_NUM_THREADS'), len(os.listdir('/proc/self/task')))")
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=str(ROOT),
                          env={**env, **env_extra})
    assert proc.returncode == 0, proc.stderr
    value, threads = proc.stdout.split()
    return value, int(threads)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="threads counted in /proc")
def test_the_command_starts_numpy_without_blas_worker_threads_unless_asked():
    # OpenBLAS's workers only spin beside the drawing on a frame's small matrix products.
    assert _threads_after_numpy({}) == ("1", 1)
    value, threads = _threads_after_numpy({"OPENBLAS_NUM_THREADS": "2"})
    assert value == "2" and threads > 1                       # the caller's setting is kept
