"""The latest output on a local page that reloads itself: a render ──publish──▶ http://127.0.0.1:PORT/.

    GET /        the page: the output (a picture, or a video for MP4) and the last line said about it
    GET /state   {"version": N, "line": "...", "ok": true}; N counts the outputs that landed
    GET /output  the output file as it is now (always whole: outputs are renamed into place)

The page asks for ``/state`` four times a second and swaps in ``/output?v=N``
once N moves, so it shows each new render without a click; a failed render
changes the line, not the picture. The server listens on 127.0.0.1 only and
answers only requests addressed to it by that name or ``localhost`` (another
site's page cannot reach it through a name of its own), from a thread of the
standard library's ``ThreadingHTTPServer`` (imported when a page is made: the command line
takes :data:`DEFAULT_PORT` from here without it).
"""

from __future__ import annotations

import html
import json
import os
import threading

from preview.errors import UsageError

HOST = "127.0.0.1"
#: The port ``--serve`` takes when given none: a tab left open finds the next watch at the same address.
DEFAULT_PORT = 8765
#: How often the page asks whether a new output landed (milliseconds).
POLL_MS = 250
#: What each output kind is served as, and the element that shows it.
MEDIA = {"gif": ("image/gif", "img"), "png": ("image/png", "img"), "apng": ("image/apng", "img"),
         "sheet": ("image/png", "img"), "webp": ("image/webp", "img"), "mp4": ("video/mp4", "video")}

_PAGE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>mot-preview: {name}</title>
<style>
body {{ font: 14px sans-serif; margin: 1em; background: #eee; color: #222; }}
#view img, #view video {{ max-width: 100%; background: #fff; }}
#line {{ font-family: monospace; }} #line.failed {{ color: #b00; }}
</style></head>
<body data-shown="0"><h1>{name}</h1><div id="view"></div><p id="line">waiting for the first render</p>
<script>
var shown = 0;
function show(state) {{
  var line = document.getElementById("line");
  line.textContent = state.line;
  line.className = state.ok ? "" : "failed";
  if (state.version === shown) return;
  shown = state.version;
  var version = state.version, media = document.createElement("{element}");
  media.id = "output";
  function landed() {{
    document.getElementById("view").replaceChildren(media);
    document.body.dataset.shown = version;
  }}
  if (media.tagName === "VIDEO") {{
    media.autoplay = media.loop = media.muted = media.controls = true;
    media.onloadeddata = landed;
  }} else {{
    media.onload = landed;
  }}
  media.src = "output?v=" + version;
}}
function poll() {{
  fetch("state", {{cache: "no-store"}}).then(function (r) {{ return r.json(); }}).then(show)
    .catch(function () {{}}).finally(function () {{ setTimeout(poll, {poll}); }});
}}
poll();
</script></body></html>
"""


class LatestPage:
    """Serves ``output`` (a file of ``kind``, a key of :data:`MEDIA`) on ``port`` of 127.0.0.1 (0: any
    free port) from a thread; :meth:`publish` after each render, :meth:`close` at the end.

    Raises UsageError for a kind it cannot show and when the port is taken.
    """

    def __init__(self, output: str, kind: str, port: int = DEFAULT_PORT):
        if kind not in MEDIA:
            raise UsageError(f"--serve shows one file (.gif, .png, .apng, .webp, .mp4); {output} is {kind}")
        self.output = output
        self.content_type, element = MEDIA[kind]
        self.page = _PAGE.format(name=html.escape(os.path.basename(output)), element=element,
                                 poll=POLL_MS).encode()
        self.version, self.line, self.ok = 0, "waiting for the first render", True
        self.polls = 0                       # /state requests answered so far
        self._lock = threading.Lock()
        try:
            self._server = _server_class()((HOST, port), _handler(self))
        except OSError as exc:
            raise UsageError(f"--serve {port}: cannot listen on {HOST}:{port} ({exc.strerror or exc}); "
                             "give another port, or 0 for any free one") from None
        self._server.daemon_threads = True
        self.address = self._server.server_address        # (host, port) it listens on
        self.port = self.address[1]
        self.url = f"http://{HOST}:{self.port}/"
        self._thread = threading.Thread(target=self._server.serve_forever, kwargs={"poll_interval": 0.1},
                                        name="mot-preview-serve", daemon=True)
        self._thread.start()

    def publish(self, line: str, ok: bool) -> None:
        """Say ``line`` on the page; ``ok``: a new output landed (the page loads it), else it stays."""
        with self._lock:
            self.version += ok
            self.line, self.ok = line, ok

    def state(self) -> bytes:
        with self._lock:
            self.polls += 1
            return json.dumps({"version": self.version, "line": self.line, "ok": self.ok}).encode()

    def close(self) -> None:
        """Stop serving and free the port (safe to call twice)."""
        if self._thread.is_alive():
            self._server.shutdown()
            self._thread.join()
        self._server.server_close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _server_class():
    from http.server import ThreadingHTTPServer

    class Server(ThreadingHTTPServer):
        def handle_error(self, request, client_address):
            # socketserver prints a traceback; a browser that went away mid-answer is no error of
            # ours, anything else is one line.
            import sys

            exc = sys.exc_info()[1]
            if not isinstance(exc, ConnectionError):
                print(f"mot-preview: --serve: {type(exc).__name__}: {exc}", file=sys.stderr)

    return Server


def _handler(page: LatestPage):
    from http import HTTPStatus
    from http.server import BaseHTTPRequestHandler

    class Handler(BaseHTTPRequestHandler):
        def do_GET(self):                                                # noqa: N802  (http.server's name)
            host = self.headers.get("Host", "")
            if host not in (f"{HOST}:{page.port}", f"localhost:{page.port}"):
                return self._send(HTTPStatus.FORBIDDEN, "text/plain", b"not addressed to 127.0.0.1\n")
            path = self.path.split("?", 1)[0]
            if path == "/":
                return self._send(HTTPStatus.OK, "text/html; charset=utf-8", page.page)
            if path == "/state":
                return self._send(HTTPStatus.OK, "application/json", page.state())
            if path == "/output":
                try:
                    with open(page.output, "rb") as fh:
                        body = fh.read()
                except OSError:
                    return self._send(HTTPStatus.NOT_FOUND, "text/plain", b"no output yet\n")
                return self._send(HTTPStatus.OK, page.content_type, body)
            return self._send(HTTPStatus.NOT_FOUND, "text/plain", b"not found\n")

        def _send(self, status, content_type: str, body: bytes):
            self.send_response(status)
            self.send_header("Content-Type", content_type)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args):   # the command's stderr is for its own lines
            pass

    return Handler
