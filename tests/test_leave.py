"""A command ends without the interpreter's teardown (preview.__main__.leave): everything it wrote to
stdout still arrives, whole, and the exit status is the command's."""

import subprocess
import sys

from conftest import ROOT, run_cli, run_main
from preview.mot.motion import Curve, Motion
from preview.mot.write import write_mot

IDLE = ROOT / "assets/motions/wolf_idle.mot"


def test_stdout_is_flushed_whole_and_the_status_kept():
    real = run_cli("dump", IDLE)                  # a pipe: block-buffered, so only a flush delivers it
    assert real.returncode == 0
    assert len(real.stdout) > 8192 and real.stdout == run_main("dump", IDLE).stdout     # past one buffer
    assert run_cli("info", ROOT / "no-such.mot").returncode == 2


def test_a_reader_that_goes_away_is_not_an_error(tmp_path):
    long = tmp_path / "long.mot"          # a dump of several megabytes: far more than a pipe holds
    long.write_bytes(write_mot(Motion(20_000, True, [Curve.make(-1, "full", "rotation.y", [0, 19_999], [0.0, 9.0])])))
    env = {"PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "preview", "dump", str(long)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=env)
    proc.stdout.read(10)
    proc.stdout.close()                           # as `| head -c 10` does
    assert proc.wait(60) == 0 and proc.stderr.read() == b""


def test_exit_handlers_registered_by_a_tool_still_run(tmp_path):
    """A wrapper's atexit handler (coverage, bench/peak.py) runs before the process ends."""
    marker = tmp_path / "ran"
    script = ("import atexit, runpy, sys\n"
              f"atexit.register(lambda: open({str(marker)!r}, 'w').write('ran'))\n"
              f"sys.argv = ['mot-preview', 'info', {str(IDLE)!r}]\n"
              "runpy.run_module('preview', run_name='__main__', alter_sys=True)\n")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          env={"PYTHONPATH": str(ROOT)}, timeout=60)
    assert proc.returncode == 0 and "91 frames" in proc.stdout, proc.stderr
    assert marker.read_text() == "ran"
