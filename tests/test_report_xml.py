"""JUnit XML and the report page hold no character XML 1.0 forbids, whatever a motion is called: a
control character or an undecodable byte (a lone surrogate) in a name is written as an escape."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import pytest

from preview.checks.report import html_page, junit_xml, motion_entry, run_document
from preview.checks.verdict import ERROR, FAIL, OK

#: What XML 1.0 allows (its production Char); everything else must not appear.
FORBIDDEN = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")
NAMES = ["bell\x07.mot", "esc\x1b[31m.mot", "nul\x00.mot", "bad\udcff.mot", "ff\x0c\ufffe.mot"]


@pytest.fixture
def run(tmp_path):
    entries = [motion_entry(name, status, f"{name}: {status} text\x01", str(tmp_path))
               for name, status in zip(NAMES, [ERROR, ERROR, ERROR, ERROR, OK])]
    return run_document(entries, golden="golden\x02")


def test_junit_is_well_formed_and_names_each_motion_with_its_escapes(run, tmp_path):
    data = junit_xml(run, str(tmp_path))
    suite = ET.fromstring(data)                       # raises on a forbidden character
    names = [case.get("name") for case in suite.iter("testcase")]
    assert names == ["bell\\x07.mot", "esc\\x1b[31m.mot", "nul\\x00.mot", "bad\\udcff.mot", "ff\\x0c\\ufffe.mot"]
    assert not FORBIDDEN.search(data.decode("utf-8"))


def test_the_page_holds_no_forbidden_character_and_encodes(run, tmp_path):
    page = html_page(run, str(tmp_path))
    assert not FORBIDDEN.search(page)
    page.encode("utf-8")
    assert "bell\\x07.mot" in page and "golden\\x02" in page


def test_a_failed_motions_lines_are_escaped_too(tmp_path):
    entry = motion_entry("walk\x01.mot", FAIL, "FAIL\x1f", str(tmp_path))
    entry["summary"] = {"problem": "frames\x0b", "frames": [], "tolerance": 2}
    data = junit_xml(run_document([entry]), str(tmp_path))
    failure = ET.fromstring(data).find("testcase/failure")
    assert failure.get("message") == "FAIL\\x1f" and "frames\\x0b" in failure.text
