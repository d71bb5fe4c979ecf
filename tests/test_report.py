"""`check --report DIR` writes one HTML page and `--junit FILE` a JUnit file; both say which frames failed."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from PIL import Image

from conftest import ROOT, run_main
from support.motions import turned_neck

ASSETS = ROOT / "assets"
WOLF = ASSETS / "skeletons" / "wolf.json"
SMALL = ["--size", "48x40"]


@pytest.fixture
def checked(tmp_path):
    """A batch check of three motions, one of them changed since its golden set and one broken."""
    idle, alert = tmp_path / "idle.mot", tmp_path / "alert.mot"
    shutil.copy(ASSETS / "motions" / "wolf_idle.mot", idle)
    shutil.copy(ASSETS / "motions" / "wolf_alert.mot", alert)
    golden, report, junit = tmp_path / "golden", tmp_path / "report", tmp_path / "junit.xml"
    update = run_main("check", idle, alert, "--skeleton", WOLF, "--golden", golden, "--update",
                      "--frames", "0,20,40", *SMALL)
    assert update.returncode == 0, update.stderr
    turned_neck(idle, idle)
    broken = tmp_path / "broken.mot"
    broken.write_bytes(idle.read_bytes()[:30])
    proc = run_main("check", idle, alert, broken, "--skeleton", WOLF, "--golden", golden, "--report", report,
                    "--junit", junit)
    return proc, report, junit, (idle, alert, broken)


def test_a_changed_motion_fails_with_a_page_and_a_junit_file(checked):
    proc, report, junit, (idle, alert, broken) = checked
    assert proc.returncode == 2, proc.stdout + proc.stderr      # an error outranks the failure
    run = json.loads((report / "report.json").read_text())
    assert run["counts"] == {"ok": 1, "FAIL": 1, "error": 1}
    assert [e["status"] for e in run["motions"]] == ["FAIL", "ok", "error"]
    failed = run["motions"][0]["summary"]
    assert failed["golden"] == str(report.parent / "golden" / "idle") and failed["frames_failed"] >= 1
    # The page: self-contained (pictures inline, nothing fetched), every failing frame three times and in the slider.
    page = (report / "index.html").read_text()
    assert not re.search(r"""(src|href)=["'](?!data:)""", page), "the page refers to another file"
    assert "<link" not in page and "http" not in page
    assert page.count('src="data:image/png;base64,') == 5 * failed["frames_failed"]   # 3 + the slider's pair
    assert '<details open><summary><span class="FAIL">FAIL</span>' in page
    assert f'<details><summary><span class="ok">ok</span> {alert}' in page                # passing: collapsed
    assert 'type="range"' in page
    # JUnit: one suite, a testcase per motion, the failure naming its frames and the report.
    suite = ET.parse(junit).getroot()
    assert suite.tag == "testsuite" and suite.get("tests") == "3"
    assert (suite.get("failures"), suite.get("errors")) == ("1", "1")
    cases = suite.findall("testcase")
    assert [c.get("name") for c in cases] == [str(idle), str(alert), str(broken)]
    failure = cases[0].find("failure")
    frames = [f for f in failed["frames"] if not f["passed"]]
    assert failure.text.count("FAIL frame") == len(frames) and f"FAIL frame {frames[0]['label']}:" in failure.text
    assert str(report / "idle") in failure.text and str(report / "index.html") in failure.text
    assert cases[1].find("failure") is None and cases[1].find("error") is None
    assert "record count" in cases[2].find("error").get("message")


def test_a_passing_check_writes_the_page_and_no_frames(tmp_path):
    idle = ASSETS / "motions" / "wolf_idle.mot"
    golden, report = tmp_path / "golden", tmp_path / "report"
    assert run_main("check", idle, "--skeleton", WOLF, "--golden", golden, "--update", "--frames", "0",
                    *SMALL).returncode == 0
    (report).mkdir()
    (report / "frame_0_actual.png").write_bytes(b"left by an earlier run")
    (report / "summary.json").write_text("{}")
    proc = run_main("check", idle, "--skeleton", WOLF, "--golden", golden, "--report", report)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in report.iterdir()) == ["index.html", "report.json"]
    assert "mot-preview check: match" in (report / "index.html").read_text()


def test_junit_needs_a_check_and_a_writable_place(tmp_path):
    idle = ASSETS / "motions" / "wolf_idle.mot"
    proc = run_main("check", idle, "--skeleton", WOLF, "--golden", tmp_path, "--update", "--junit", tmp_path / "j")
    assert proc.returncode == 2 and "--junit" in proc.stderr
    proc = run_main("check", idle, "--skeleton", WOLF, "--golden", tmp_path, "--junit", tmp_path / "no" / "j.xml")
    assert proc.returncode == 2 and "does not exist" in proc.stderr and not (tmp_path / "no").exists()


def test_an_abbreviated_picture_option_is_refused(tmp_path, capsys):
    from preview.cli.main import main

    idle = ASSETS / "motions" / "wolf_idle.mot"
    golden = tmp_path / "golden"
    assert run_main("check", idle, "--skeleton", WOLF, "--golden", golden, "--update", "--frames", "0",
                    *SMALL).returncode == 0
    capsys.readouterr()
    for spelling in (["--azim", "30"], ["--azim=30"], ["--si", "64x64"], ["--no-gr"]):
        with pytest.raises(SystemExit) as exit_:          # argparse's own usage error
            main(["check", str(idle), "--skeleton", str(WOLF), "--golden", str(golden), *spelling])
        out, err = capsys.readouterr()
        assert exit_.value.code == 2, (spelling, out)
        assert "unrecognized arguments" in err and "match" not in out


def test_a_picture_option_that_reaches_the_namespace_is_refused_whatever_its_spelling():
    from preview.cli.parser import build_parser, refuse_picture_options
    from preview.errors import UsageError

    args = build_parser().parse_args(["check", "a.mot", "--golden", "g"])
    args.argv = ["check", "a.mot", "--golden", "g"]
    refuse_picture_options(args)                           # nothing given: fine
    args.azimuth = 30.0                                    # as if some spelling slipped past the argv scan
    with pytest.raises(UsageError, match="--azimuth"):
        refuse_picture_options(args)


# --------------------------------------------------------------------------
# the page in a real browser


CHROMIUM = shutil.which("chromium")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
# Appended to a copy of the page: after the load event, each picture's state, then the first slider's
# overlay width after moving it to 20 % and after pressing its button, for --dump-dom to show.
PROBE = ('<script>window.addEventListener("load", function () { var out = [];'
         ' document.querySelectorAll("img").forEach(function (i) {'
         ' out.push(i.complete + " " + i.naturalWidth + "x" + i.naturalHeight); });'
         ' var c = document.querySelector(".compare"), r = c.querySelector("input"), o = c.querySelector(".over");'
         ' r.value = 20; r.dispatchEvent(new Event("input")); var moved = o.style.width;'
         ' c.querySelector("button").click();'
         ' var p = document.createElement("pre"); p.id = "probe";'
         ' p.textContent = out.join(";") + "|" + moved + "|" + o.style.width;'
         ' document.body.appendChild(p); });</script></body>')


def chromium(tmp_path, *args, timeout=60) -> subprocess.CompletedProcess:
    profile = tmp_path / f"profile{len(list(tmp_path.glob('profile*')))}"
    profile.mkdir()
    return subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (./tasks installs Debian's chromium)")
def test_the_page_loads_in_chromium_with_every_picture_decoded(checked, tmp_path):
    _, report, _, _ = checked
    probe = report / "probe.html"
    probe.write_text((report / "index.html").read_text().replace("</body>", PROBE))
    dom = chromium(tmp_path, "--virtual-time-budget=5000", "--dump-dom", probe.as_uri())
    found = re.search(r'<pre id="probe">([^<]*)</pre>', dom.stdout)
    assert found, dom.stderr[-2000:]
    images, moved, toggled = found.group(1).split("|")
    assert (moved, toggled) == ("20%", "100%")               # the slider and the button move the overlay
    states = images.split(";")
    frames = json.loads((report / "report.json").read_text())["motions"][0]["summary"]["frames_failed"]
    assert len(states) == 5 * frames
    assert all(s == "true 48x40" for s in states), states
    shot = tmp_path / "report.png"
    chromium(tmp_path, "--window-size=1100,900", f"--screenshot={shot}", (report / "index.html").as_uri())
    picture = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    assert picture.shape[:2] == (900, 1100)
    magenta = (picture[..., 0] > 230) & (picture[..., 1] < 30) & (picture[..., 2] > 230)
    assert magenta.sum() > 20, "no diff picture (magenta) on the screenshot"
    figure = (np.abs(picture[..., 0] - picture[..., 2]) > 80) & ~magenta      # orange or blue bones
    assert figure.sum() > 50, "no figure on the screenshot"
