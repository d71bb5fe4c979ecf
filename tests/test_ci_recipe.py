"""docs/check.md's CI recipe ("In CI (GitHub Actions)") runs as written: three shards, then the merge job.

    the page's yaml ──the check step's command, once per shard──▶ report-K/, junit-K.xml
          ──upload / download-artifact (one folder per artifact)──▶ report-K/report-K, report-K/junit-K.xml
          ──the merge step's command──▶ report/ with report/junit.xml

The commands are run in this process (mot-preview's main), their globs expanded as a shell would.
"""

from __future__ import annotations

import glob
import html
import json
import re
import shlex
import shutil
import xml.etree.ElementTree as ET

import pytest

from conftest import ROOT, run_main
from support.motions import turned

SHARDS = 3


def workflow() -> str:
    text = (ROOT / "docs" / "check.md").read_text(encoding="utf-8")
    section = text[text.index("\n## In CI (GitHub Actions)\n"):]
    return re.search(r"```yaml\n(.*?)```", section, re.S).group(1)


def block(yaml: str, key: str, after: str) -> list[str]:
    """The lines of ``key:``'s value in the first step after the line holding ``after``: one line, or a
    ``>`` / ``|`` block's lines (those indented deeper than the key)."""
    lines = yaml[yaml.index(after):].splitlines()
    i, line = next((i, line) for i, line in enumerate(lines) if line.strip().startswith(f"{key}:"))
    value = line.split(":", 1)[1].strip()
    if value not in (">", "|"):
        return [value]
    indent = len(line) - len(line.lstrip())
    body = []
    for line in lines[i + 1:]:
        if line.strip() and len(line) - len(line.lstrip()) <= indent:
            break
        body.append(line.strip())
    return [" ".join(body)] if value == ">" else [b for b in body if b]


def run_step(command: str, cwd, shard: int | None = None):
    """One ``run:`` line as a shell runs it: ``${{ matrix.shard }}`` filled in, globs expanded."""
    command = command.replace("${{ matrix.shard }}", str(shard))
    words = shlex.split(command)
    assert words[0] == "mot-preview", command
    argv = []
    for word in words[1:]:
        argv += sorted(glob.glob(word, root_dir=cwd)) or [word] if "*" in word else [word]
    return run_main(*argv, cwd=cwd)


@pytest.mark.slow
def test_the_ci_recipe_runs_shards_then_merges_into_report(tmp_path):
    yaml = workflow()
    check = block(yaml, "run", "- name: check")[0]
    uploaded = block(yaml, "path", "- uses: actions/upload-artifact")
    merge = block(yaml, "run", "- name: merge")[0]
    assert "--shard ${{ matrix.shard }}/3" in check and "-o report --junit report/junit.xml" in merge

    # The repository the workflow checks out: motions, the skeleton, golden sets made on this renderer.
    repo = tmp_path / "repo"
    (repo / "motions").mkdir(parents=True)
    (repo / "skeletons").mkdir()
    for name in ("idle", "alert", "trot", "pounce"):
        shutil.copy(ROOT / f"assets/motions/wolf_{name}.mot", repo / "motions" / f"{name}.mot")
    shutil.copy(ROOT / "assets/skeletons/wolf.json", repo / "skeletons" / "bones.json")
    update = block(yaml, "run", "- name: check")[0].split(" --shard")[0].split(" --jobs")[0]
    made = run_step(update + " --update --frames 0 --size 40x40", repo)
    assert made.returncode == 0, made.stderr
    turned(repo / "motions/trot.mot", repo / "motions/trot.mot", bone=5, degrees=20)   # one motion changed

    downloads = tmp_path / "downloads"
    for shard in range(1, SHARDS + 1):
        proc = run_step(check, repo, shard)
        assert proc.returncode in (0, 1), proc.stdout + proc.stderr
        artifact = downloads / f"report-{shard}"          # download-artifact: a folder per artifact
        for path in uploaded:
            source = repo / path.replace("${{ matrix.shard }}", str(shard))
            (shutil.copytree if source.is_dir() else shutil.copy)(source, artifact / source.name)

    merged = run_step(merge, downloads)
    assert merged.returncode == 1, merged.stdout + merged.stderr         # a shard failed: so does the workflow
    report = downloads / "report"
    run = json.loads((report / "report.json").read_text())
    assert [e["motion"] for e in run["motions"]] == sorted(e["motion"] for e in run["motions"])
    assert len(run["motions"]) == 4 and run["counts"] == {"ok": 3, "FAIL": 1, "error": 0}
    failed = next(e for e in run["motions"] if e["status"] == "FAIL")
    assert failed["text"].endswith("report in report/trot")       # the merge ran in downloads/
    assert all(path.startswith("report/trot/") and (downloads / path).is_file()
               for frame in failed["summary"]["frames"] for path in frame["files"].values())
    folder = json.loads((downloads / "report-1/report-1/report.json").read_text())["renderer_folder"]
    assert f"golden: golden/ (each motion's set in <motion>/{folder}/)" in html.unescape(
        (report / "index.html").read_text())
    suite = ET.parse(report / "junit.xml").getroot()
    cases = suite.findall("testcase")
    assert [c.get("name") for c in cases] == [e["motion"] for e in run["motions"]]
    assert all(float(c.get("time")) > 0 for c in cases)
    failure = next(c for c in cases if c.find("failure") is not None).find("failure")
    assert "report: report/trot (page: report/index.html)" in failure.text and "report-" not in failure.get("message")
    assert failure.get("message").startswith("head, ")
