"""A check run's report, for a person (one HTML page) and for CI (JUnit XML); merging shards' reports.

    per-motion summary.json (compare.write_report) ──collect──▶ report.json ──html──▶ index.html
                                                                             ──junit──▶ JUnit XML
    several report directories ──merge_reports──▶ one (report.json, index.html, each motion's frames)

A report directory holds ``report.json`` (the run: one entry per motion,
with its status, its one-line result and its summary), ``index.html`` (the
page; every picture inline as a ``data:`` URI, no script or style from the
network, so the file alone can be opened, mailed or uploaded) and each
motion's files: ``summary.json``, ``summary.txt`` and the failing frames'
``frame_<n>_expected.png``, ``_actual.png`` and ``_diff.png``. With one
motion those lie in the directory itself (``"dir": "."``), with several in
``<stem>/``.
"""

from __future__ import annotations

import base64
import datetime
import html
import json
import os
import re
import shutil
import xml.etree.ElementTree as ET

from preview.checks.verdict import ERROR, FAIL, OK
from preview.errors import PreviewError

REPORT_FILE = "report.json"
INDEX_FILE = "index.html"
REPORT_FORMAT = 1

#: Files a check writes for one motion; cleared before it checks again so that none is left from an earlier run.
MOTION_FILES = ("summary.json", "summary.txt")
FRAME_KINDS = ("expected", "actual", "diff")


class ReportError(PreviewError):
    """A report directory that cannot be read (merging, accepting failing frames)."""


# --------------------------------------------------------------------------
# one motion


def clear_motion_report(directory: str) -> None:
    """Remove what an earlier check of one motion left in ``directory`` (summaries, frame PNGs), nothing else."""
    if not os.path.isdir(directory):
        return
    for name in os.listdir(directory):
        stale = name in MOTION_FILES or (name.startswith("frame_") and
                                         any(name.endswith(f"_{kind}.png") for kind in FRAME_KINDS))
        if stale and os.path.isfile(os.path.join(directory, name)):
            os.unlink(os.path.join(directory, name))


def read_summary(directory: str) -> dict | None:
    """A motion's ``summary.json`` in ``directory``, or None when there is none."""
    path = os.path.join(directory, "summary.json")
    try:
        with open(path) as fh:
            return json.load(fh)
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as exc:
        raise ReportError(f"cannot read: {exc}", file=path) from None


def motion_entry(motion: str, status: str, text: str, report_dir: str, motion_dir: str = ".",
                 golden: str | None = None, seconds: float | None = None) -> dict:
    """One motion of a run: ``status`` ok / FAIL / error, the one-line ``text`` and its summary (not for errors).

    ``motion_dir``: where the motion's files are, relative to ``report_dir``; ``seconds``: how long
    its check took.
    """
    summary = read_summary(os.path.join(report_dir, motion_dir)) if status != ERROR else None
    entry = {"motion": motion, "status": status, "text": text, "dir": motion_dir, "golden": golden,
             "summary": summary}
    if seconds is not None:
        entry["seconds"] = round(float(seconds), 3)
    return entry


# --------------------------------------------------------------------------
# the run


def run_document(entries: list[dict], **details) -> dict:
    """``report.json``: the entries, their counts, when, and ``details`` (golden, shard, renderer …)."""
    counts = {status: sum(e["status"] == status for e in entries) for status in (OK, FAIL, ERROR)}
    return {"format": REPORT_FORMAT, "created": datetime.datetime.now(datetime.timezone.utc).isoformat(
                timespec="seconds"), **details, "counts": counts, "motions": entries}


def write_run_report(report_dir: str, entries: list[dict], *, junit: str | None = None, **details) -> dict:
    """Write ``report.json`` and ``index.html`` in ``report_dir`` (and ``junit``, if given); return the run."""
    from preview.files.atomic import write_bytes_atomically

    os.makedirs(report_dir, exist_ok=True)
    run = run_document(entries, **details)
    write_bytes_atomically(os.path.join(report_dir, REPORT_FILE), (json.dumps(run, indent=1) + "\n").encode())
    write_bytes_atomically(os.path.join(report_dir, INDEX_FILE), html_page(run, report_dir).encode())
    if junit:
        write_bytes_atomically(junit, junit_xml(run, report_dir))
    return run


def read_run(report_dir: str) -> dict:
    """``report.json`` of ``report_dir``, checked enough to be merged; ReportError names what is wrong."""
    path = os.path.join(report_dir, REPORT_FILE)
    try:
        with open(path) as fh:
            run = json.load(fh)
    except FileNotFoundError:
        raise ReportError(f"no {REPORT_FILE} here: expected the --report directory of a check", file=report_dir) \
            from None
    except (OSError, ValueError) as exc:
        raise ReportError(f"cannot read: {exc}", file=path) from None
    if not isinstance(run, dict) or run.get("format") != REPORT_FORMAT:
        raise ReportError(f"expected a report of format {REPORT_FORMAT}", file=path, where="$.format")
    motions = run.get("motions")
    if not isinstance(motions, list):
        raise ReportError("expected a list of motions", file=path, where="$.motions")
    for i, entry in enumerate(motions):
        if (not isinstance(entry, dict) or entry.get("status") not in (OK, FAIL, ERROR)
                or not isinstance(entry.get("motion"), str) or not isinstance(entry.get("dir"), str)):
            raise ReportError('expected {"motion": path, "status": "ok"|"FAIL"|"error", "dir": path, …}',
                              file=path, where=f"$.motions[{i}]")
    return run


# --------------------------------------------------------------------------
# merging


def merge_reports(inputs: list[str], output: str, *, junit: str | None = None) -> dict:
    """Merge the report directories ``inputs`` (e.g. one per ``--shard``) into ``output``.

    Every motion's files are copied to ``output/<stem>/`` (two motions with
    one stem are refused); ``report.json`` and ``index.html`` are written for
    all of them, sorted by motion, and ``junit`` if given. Where a motion's
    line and summary name its files, they name the merged copies.
    """
    from pathlib import Path

    runs = [(directory, read_run(directory)) for directory in inputs]
    if any(os.path.realpath(output) == os.path.realpath(d) for d in inputs):
        raise ReportError("is one of the reports being merged; give another directory", file=output)
    seen: dict[str, str] = {}
    entries, shards = [], []
    for directory, run in runs:
        shards.append(run.get("shard"))
        for entry in run["motions"]:
            stem = Path(entry["motion"]).stem
            if stem in seen:
                raise ReportError(f"motion {stem!r} is in both {seen[stem]} and {directory}", file=directory)
            seen[stem] = directory
            entries.append((directory, stem, entry))
    from preview.files.atomic import atomic_output, write_bytes_atomically

    os.makedirs(output, exist_ok=True)
    merged = []
    for directory, stem, entry in sorted(entries, key=lambda e: (e[2]["motion"], e[1])):
        source = os.path.normpath(os.path.join(directory, entry["dir"]))
        target = os.path.join(output, stem)
        clear_motion_report(target)
        if entry["status"] != ERROR and os.path.isdir(source):
            os.makedirs(target, exist_ok=True)
            for name in os.listdir(source):
                path = os.path.join(source, name)
                if os.path.isfile(path) and (name in MOTION_FILES or name.startswith("frame_")):
                    with atomic_output(os.path.join(target, name), suffix=os.path.splitext(name)[1],
                                       fsync=False) as copy:
                        shutil.copy2(path, copy)
        summary = _moved_summary(entry.get("summary"), target)
        if summary is not None and os.path.isfile(os.path.join(target, "summary.json")):
            write_bytes_atomically(os.path.join(target, "summary.json"), json.dumps(summary, indent=2).encode())
        # The line ends in where the shard's report was (on the machine that ran it); say where the merged one is.
        head, said, _ = entry["text"].rpartition("report in ")
        text = head + said + target if said else entry["text"]
        merged.append({**entry, "dir": stem, "text": text, "summary": summary})
    details = {k: v for k, v in runs[0][1].items() if k in ("golden", "renderer", "renderer_folder")} if runs else {}
    return write_run_report(output, merged, junit=junit, merged_from=list(inputs), shards=shards, **details)


def _moved_summary(summary: dict | None, target: str) -> dict | None:
    """A motion's summary with its frame pictures named where they were copied to, ``target``."""
    if not isinstance(summary, dict):
        return summary
    frames = []
    for frame in summary.get("frames", []):
        files = frame.get("files") if isinstance(frame, dict) else None
        if isinstance(files, dict):
            frame = {**frame, "files": {kind: os.path.join(target, os.path.basename(str(path)))
                                        for kind, path in files.items()}}
        frames.append(frame)
    return {**summary, "frames": frames}


# --------------------------------------------------------------------------
# Text any XML 1.0 reader takes

#: What XML 1.0 forbids in a document (outside its production Char): C0 controls but tab and the
#: line ends, lone surrogates (an undecodable byte of a file name), U+FFFE and U+FFFF.
_NOT_XML = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


def xml_safe(text: str) -> str:
    """``text`` with every character XML 1.0 forbids written as its escape (``\\x01``, ``\\udcff``),
    as the command line writes a control character in a file name."""
    return _NOT_XML.sub(lambda m: ascii(m.group())[1:-1], text)


def escape(text: str) -> str:
    """``text`` for an HTML page: :func:`xml_safe`, then markup escaped."""
    return html.escape(xml_safe(text))


# --------------------------------------------------------------------------
# JUnit XML


def junit_xml(run: dict, report_dir: str) -> bytes:
    """One ``<testsuite>`` with a ``<testcase>`` per motion: ``<failure>`` for a mismatch, ``<error>`` for an error.

    The failure's text holds the failing frames' lines and where the report is,
    which is what a CI server shows next to the test.
    """
    counts = run["counts"]
    seconds = [float(e.get("seconds") or 0.0) for e in run["motions"]]
    suite = ET.Element("testsuite", name="mot-preview check", tests=str(len(run["motions"])),
                       failures=str(counts[FAIL]), errors=str(counts[ERROR]), skipped="0",
                       timestamp=run.get("created", ""), time=f"{sum(seconds):.3f}")
    index = os.path.join(report_dir, INDEX_FILE)
    for entry, time in zip(run["motions"], seconds):
        case = ET.SubElement(suite, "testcase", classname="mot-preview.check", name=entry["motion"],
                             time=f"{time:.3f}")
        if entry["status"] == FAIL:
            lines = failure_lines(entry["summary"] or {})
            lines.append(f"report: {os.path.join(report_dir, entry['dir'])} (page: {index})")
            failure = ET.SubElement(case, "failure", message=entry["text"], type="mismatch")
            failure.text = "\n".join(lines)
        elif entry["status"] == ERROR:
            error = ET.SubElement(case, "error", message=entry["text"], type="error")
            error.text = entry["text"]
    for element in suite.iter():       # a motion's name or message may hold anything a file name can
        element.attrib.update({key: xml_safe(value) for key, value in element.attrib.items()})
        element.text = xml_safe(element.text) if element.text else element.text
    ET.indent(suite)
    return ET.tostring(suite, encoding="utf-8", xml_declaration=True) + b"\n"


def failure_lines(summary: dict) -> list[str]:
    """The failing frames of a motion's summary, one line each (as ``check`` prints them)."""
    from preview.checks.compare import frame_words

    lines = [f"FAIL {summary['problem']}"] if summary.get("problem") else []
    if summary.get("moved_text"):
        lines.append(f"FAIL moved most: {summary['moved_text']}")
    for frame in summary.get("frames", []):
        if not frame["passed"]:
            lines.append(f"FAIL frame {frame.get('label', frame['index'])}: {frame_words(frame, summary['tolerance'])}")
    lines.extend(f"FAIL view: {finding}" for finding in summary.get("findings", []))
    lines.extend(f"note: {note}" for note in summary.get("notes", []))
    return lines


# --------------------------------------------------------------------------
# HTML


STYLE = """
body{font:14px/1.4 system-ui,sans-serif;margin:1.5em;color:#222;background:#fff}
h1{font-size:1.4em;margin:0 0 .3em} .meta{color:#555;margin:0 0 1em}
details{border:1px solid #ccc;border-radius:4px;margin:.6em 0;padding:.3em .8em}
summary{cursor:pointer;font-weight:600} .ok{color:#1a7f37} .FAIL{color:#c62828} .error{color:#8a4b00}
table{border-collapse:collapse;margin:.5em 0} td,th{border:1px solid #ddd;padding:2px 8px;text-align:right}
tr.bad td{background:#fde7e9} .frame{margin:1em 0 1.5em} .row{display:flex;flex-wrap:wrap;gap:12px}
figure{margin:0} figcaption{font-size:12px;color:#555;text-align:center} img{image-rendering:pixelated;display:block}
.stack{position:relative} .over{position:absolute;top:0;left:0;overflow:hidden;border-right:2px solid #f0f}
.compare input{width:100%;margin:4px 0} .compare button{font-size:12px} .over img{max-width:none}
pre{white-space:pre-wrap;background:#f6f6f6;padding:.5em}
"""

# The slider shows the actual frame left of the line and the expected one right of it;
# the button jumps between all-expected and all-actual (a blink comparison).
SCRIPT = """
document.querySelectorAll('.compare').forEach(function (c) {
  var over = c.querySelector('.over'), range = c.querySelector('input'), button = c.querySelector('button');
  function show() { over.style.width = range.value + '%'; }
  range.addEventListener('input', show);
  button.addEventListener('click', function () { range.value = range.value > 50 ? 0 : 100; show(); });
  show();
});
"""


def _data_uri(path: str) -> tuple[str, tuple[int, int]] | None:
    """A PNG as a ``data:`` URI and its (width, height); None when it is missing or unreadable."""
    from PIL import Image

    try:
        with open(path, "rb") as fh:
            data = fh.read()
        with Image.open(path) as image:
            size = image.size
    except (OSError, ValueError):
        return None
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii"), size


def _img(uri: str, size: tuple[int, int], scale: int, alt: str) -> str:
    w, h = size
    return f'<img src="{uri}" width="{w * scale}" height="{h * scale}" alt="{escape(alt)}">'


def _frame_table(summary: dict) -> str:
    rows = ["<tr><th>frame</th><th>changed share</th><th>changed pixels</th><th>max diff</th><th>SSIM</th>"
            "<th>verdict</th></tr>"]
    for f in summary.get("frames", []):
        rows.append(f'<tr class="{"" if f["passed"] else "bad"}"><td>{escape(str(f.get("label", f["index"])))}'
                    f'</td><td>{f["share"]:.3%}</td><td>{f.get("changed_pixels", "")}</td><td>{f["max_diff"]}</td>'
                    f'<td>{f["ssim"]:.4f}</td><td>{"pass" if f["passed"] else "FAIL"}</td></tr>')
    return "<table>" + "".join(rows) + "</table>"


def _frame_section(frame: dict, summary: dict, directory: str) -> str:
    label = escape(str(frame.get("label", frame["index"])))
    pictures = {}
    for kind in FRAME_KINDS:
        name = os.path.basename(str(frame.get("files", {}).get(kind, "")))
        pictures[kind] = _data_uri(os.path.join(directory, name)) if name else None
    from preview.checks.compare import frame_words

    head = f'<h4>frame {label}: {escape(frame_words(frame, summary["tolerance"]))}</h4>'
    if not all(pictures.values()):
        missing = ", ".join(k for k, v in pictures.items() if not v)
        return f'<div class="frame">{head}<p class="error">missing pictures: {missing}</p></div>'
    size = pictures["expected"][1]
    scale = max(1, min(4, 240 // max(size)))   # tiny test frames are shown enlarged, pixel for pixel
    figures = "".join(f"<figure>{_img(uri, sz, scale, f'{kind}, frame {label}')}<figcaption>{kind}</figcaption>"
                      f"</figure>" for kind, (uri, sz) in pictures.items())
    width = size[0] * scale
    compare = (f'<figure class="compare" style="width:{width}px"><div class="stack" style="width:{width}px">'
               f'{_img(*pictures["expected"], scale, "expected")}'
               f'<div class="over">{_img(*pictures["actual"], scale, "actual")}</div></div>'
               f'<input type="range" min="0" max="100" value="50" aria-label="actual / expected">'
               f'<button type="button">expected ⇄ actual</button>'
               f'<figcaption>left of the line: actual, right: expected</figcaption></figure>')
    return f'<div class="frame">{head}<div class="row">{figures}{compare}</div></div>'


def _motion_section(entry: dict, report_dir: str) -> str:
    status, summary = entry["status"], entry.get("summary") or {}
    title = (f'<summary><span class="{status}">{escape(status)}</span> {escape(entry["motion"])} — '
             f'{escape(entry["text"])}</summary>')
    body = []
    golden = summary.get("golden") or entry.get("golden")       # the summary's names the renderer's folder
    if golden:
        body.append(f'<p>golden set: <code>{escape(str(golden))}</code></p>')
    if summary.get("moved_text"):
        body.append(f'<p class="FAIL">moved most: {escape(summary["moved_text"])}</p>')
    for finding in summary.get("findings", []):
        body.append(f'<p class="FAIL">view: {escape(finding)}</p>')
    for note in summary.get("notes", []):
        body.append(f'<p class="error">{escape(note)}</p>')
    if status == ERROR:
        body.append(f"<pre>{escape(entry['text'])}</pre>")
    if summary.get("problem"):
        body.append(f'<p class="FAIL">{escape(summary["problem"])}</p>')
    if summary:
        body.append(_frame_table(summary))
        directory = os.path.join(report_dir, entry["dir"])
        body.extend(_frame_section(f, summary, directory) for f in summary.get("frames", []) if not f["passed"])
    return f'<details{"" if status == OK else " open"}>{title}{"".join(body)}</details>'


def html_page(run: dict, report_dir: str) -> str:
    """The report page: failing motions open with their frames, passing ones collapsed."""
    counts = run["counts"]
    first = next((e["summary"] for e in run["motions"] if e.get("summary")), None)
    limits = (f"; a frame passes with at most {first['max_share']:.3%} of pixels beyond {first['tolerance']} levels "
              f"and SSIM ≥ {first['min_ssim']}") if first else ""
    meta = [f"{len(run['motions'])} motions: {counts[OK]} ok, {counts[FAIL]} failed, {counts[ERROR]} errors"
            + limits, f"written {run.get('created', '')}"]
    if run.get("golden"):
        folder = run.get("renderer_folder")
        meta.append(f"golden: {run['golden']}" + (f" (each motion's set in <motion>/{folder}/)" if folder else ""))
    if run.get("shard"):
        meta.append(f"shard {run['shard']}")
    if run.get("merged_from"):
        meta.append("merged from " + ", ".join(run["merged_from"]))
    order = {FAIL: 0, ERROR: 1, OK: 2}
    sections = [_motion_section(e, report_dir) for e in sorted(run["motions"], key=lambda e: order[e["status"]])]
    verdict = "match" if not counts[FAIL] and not counts[ERROR] else "MISMATCH"
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f'<meta name="viewport" content="width=device-width"><title>mot-preview check: {verdict}</title>'
            f"<style>{STYLE}</style></head><body><h1>mot-preview check: {verdict}</h1>"
            f'<p class="meta">{"<br>".join(escape(m) for m in meta)}</p>'
            + "".join(sections) + f"<script>{SCRIPT}</script></body></html>\n")


# --------------------------------------------------------------------------
# what `check` calls: the run report of one motion or of a batch, where the caller says


def _details(golden: str, shard) -> dict:
    details = {"golden": golden}
    if shard:
        details["shard"] = shard
    return details


def write_single_report(motion: str, passed: bool, text: str, *, report_dir: str, golden: str,
                        junit: str | None = None, shard=None, seconds: float | None = None) -> dict:
    """The run report of a check of one motion, whose files lie in the report directory itself.

    ``golden``: the set it was checked against; ``junit``: a JUnit XML file to write too; ``shard``:
    the share of a batch this run was (``"K/N"``), recorded in report.json; ``seconds``: how long
    the check took."""
    entry = motion_entry(motion, OK if passed else FAIL, text, report_dir, ".", golden, seconds)
    return write_run_report(report_dir, [entry], junit=junit, **_details(golden, shard))


def write_batch_report(jobs: list, results: list, *, report_dir: str, golden: str, junit: str | None = None,
                       shard=None) -> dict:
    """The run report of a batch check: ``jobs`` (each with ``.report``, ``.golden``) and their ``results``
    (:class:`preview.batch.jobs.JobResult`), in the same order; the keywords as for :func:`write_single_report`,
    ``golden`` being the directory that holds the motions' sets."""
    entries = [motion_entry(r.motion, r.status, r.text, report_dir, os.path.relpath(job.report, report_dir),
                            r.golden or job.golden, r.seconds) for job, r in zip(jobs, results)]
    details = _details(golden, shard)
    # --golden-per-renderer: each motion's set is a renderer's folder inside DIR/<stem>/; say which.
    folders = {os.path.basename(r.golden) for job, r in zip(jobs, results)
               if r.golden and os.path.dirname(r.golden) == job.golden}
    if len(folders) == 1:
        details["renderer_folder"] = folders.pop()
    return write_run_report(report_dir, entries, junit=junit, **details)
