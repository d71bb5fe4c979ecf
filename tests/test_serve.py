"""``watch --serve``: the latest output on a page of 127.0.0.1 that loads each new one by itself."""

from __future__ import annotations

import json
import os
import re
import threading
import time
import urllib.error
import urllib.request

import numpy as np
import pytest
from PIL import Image
from test_report import CHROMIUM, chromium

from preview.errors import UsageError
from preview.watch.serve import LatestPage


def picture(path, width, height, colour):
    part = path.with_name(".part.png")
    Image.fromarray(np.full((height, width, 3), colour, np.uint8)).save(part)
    os.replace(part, path)                     # as a render lands: whole, by a rename


def get(page, path, host=None):
    request = urllib.request.Request(page.url + path.lstrip("/"), headers={"Host": host} if host else {})
    with urllib.request.urlopen(request, timeout=10) as response:
        return response.status, response.headers["Content-Type"], response.read()


@pytest.fixture
def page(tmp_path):
    out = tmp_path / "out.png"
    picture(out, 48, 40, (200, 80, 0))
    with LatestPage(str(out), "png", 0) as served:
        yield served


def test_state_counts_the_outputs_that_landed_and_a_failure_changes_only_the_line(page):
    assert json.loads(get(page, "/state")[2]) == {"version": 0, "line": "waiting for the first render", "ok": True}
    page.publish("started: wrote out.png", True)
    page.publish("a.mot: byte 8: cut short; out.png is kept as it was", False)
    assert json.loads(get(page, "/state")[2]) == {"version": 1, "ok": False,
                                                "line": "a.mot: byte 8: cut short; out.png is kept as it was"}
    status, kind, body = get(page, "/output?v=1")
    assert (status, kind) == (200, "image/png") and body == open(page.output, "rb").read()
    status, kind, body = get(page, "/")
    assert kind.startswith("text/html") and b"<h1>out.png</h1>" in body


def test_it_listens_on_127_0_0_1_only_and_answers_only_requests_addressed_there(page):
    assert page.url == f"http://127.0.0.1:{page.port}/"
    assert get(page, "/state", host=f"localhost:{page.port}")[0] == 200
    with pytest.raises(urllib.error.HTTPError) as refused:
        get(page, "/state", host=f"attacker.example:{page.port}")    # another site's name for this address
    assert refused.value.code == 403
    with pytest.raises(urllib.error.HTTPError) as missing:
        get(page, "/../out.png")
    assert missing.value.code == 404
    assert page.address == ("127.0.0.1", page.port)                   # bound there, not to every address


def test_a_taken_port_and_an_output_it_cannot_show_are_refused_in_words(page, tmp_path):
    with pytest.raises(UsageError, match=rf"--serve {page.port}: cannot listen on 127.0.0.1:{page.port}"):
        LatestPage(page.output, "png", page.port)
    with pytest.raises(UsageError, match="--serve shows one file"):
        LatestPage(str(tmp_path / "frames"), "png-dir", 0)
    page.close()
    page.close()                                                      # twice is fine
    with LatestPage(page.output, "png", page.port):                   # the port is free again
        pass


# Appended to the page: what the output element shows, once a second, for --dump-dom to find.
PROBE = (b'<script>setInterval(function () { var o = document.getElementById("output"),'
         b' p = document.getElementById("probe") || document.body.appendChild(document.createElement("pre"));'
         b' p.id = "probe"; p.textContent = o ? o.getAttribute("src") + " " + o.naturalWidth + "x" + o.naturalHeight'
         b' + " " + document.getElementById("line").className : "none"; }, 1000);</script></body>')


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (./tasks installs Debian's chromium)")
def test_the_page_loads_each_new_output_by_itself_in_chromium(page, tmp_path):
    out = tmp_path / "out.png"
    page.page = page.page.replace(b"</body>", PROBE)
    page.publish("started: wrote out.png", True)

    def renders():
        # The page has asked once (and shows the first output): a second render lands, then one fails.
        deadline = time.monotonic() + 60
        while page.polls < 1 and time.monotonic() < deadline:
            time.sleep(0.001)
        picture(out, 32, 24, (0, 110, 230))
        page.publish("a.mot changed: wrote out.png", True)
        while page.polls < 4 and time.monotonic() < deadline:
            time.sleep(0.001)
        page.publish("a.mot: byte 8: cut short; out.png is kept as it was", False)

    landing = threading.Thread(target=renders, daemon=True)
    landing.start()
    dom = chromium(tmp_path, "--virtual-time-budget=20000", "--dump-dom", page.url)
    landing.join(timeout=10)
    assert page.polls >= 5, dom.stderr[-2000:]
    assert re.search(r'<body data-shown="2"', dom.stdout), dom.stdout[-2000:]
    found = re.search(r'<pre id="probe">([^<]*)</pre>', dom.stdout)
    assert found, dom.stdout[-2000:]
    assert found.group(1) == "output?v=2 32x24 failed"            # the second picture, the failure's line
    assert "a.mot: byte 8: cut short; out.png is kept as it was" in dom.stdout


def test_a_browser_gone_mid_answer_is_no_error_and_anything_else_is_one_line(page, capsys):
    for exc in (BrokenPipeError(32, "Broken pipe"), ConnectionResetError(104, "reset"), ValueError("odd")):
        try:
            raise exc
        except Exception:                      # as socketserver calls it: inside the except block
            page._server.handle_error(None, ("127.0.0.1", 1))
    assert capsys.readouterr().err.splitlines() == ["mot-preview: --serve: ValueError: odd"]
