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
