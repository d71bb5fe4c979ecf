"""The pytest plugin: the README's example test is skipped under --mot-update, then passes, fails after the motion
changes and passes again once updated; every option of check is a keyword; unused golden sets are named."""

from __future__ import annotations

import json
import re
import shutil
from importlib.metadata import entry_points

import pytest

from conftest import ROOT
from support.motions import turned_neck

pytest_plugins = "pytester"


@pytest.fixture(autouse=True)
def loaded_once():
    """pytester's in-process runs unload the modules first imported inside them, and numpy, scikit-image and
    PyOpenGL cannot be imported twice in one process: import them out here. Hypothesis can, but its
    plugin imports it at the end of every run, a second a time: import it out here too. So is every
    module of preview: one imported inside a run and dropped after it would come back as a second copy
    beside the modules that hold the first (a second files.atomic, whose staging the writers never see)."""
    import importlib
    import pkgutil

    import hypothesis.internal.observability  # noqa: F401
    import skimage.metrics  # noqa: F401

    import preview

    for module in pkgutil.walk_packages(preview.__path__, "preview."):
        if not module.name.endswith("__main__"):
            importlib.import_module(module.name)

    from preview.render.platform import load_pyrender

    load_pyrender("osmesa")


def readme_example() -> tuple[str, str, list[str]]:
    """The README's example test, its ini lines and the project's files, exactly as printed there."""
    text = (ROOT / "README.md").read_text()
    section = text[text.index("### Golden checks in your own pytest suite"):]
    python = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    toml = re.search(r"```toml\n(.*?)```", section, re.S).group(1)
    tree = re.search(r"\n\n((?:    \S.*\n)+)\n```python", section).group(1)
    return python, toml, [line.split()[0] for line in tree.splitlines()]


def test_the_plugin_is_registered_for_pytest():
    assert "preview.checks.pytest_plugin" in {e.value for e in entry_points(group="pytest11")}


@pytest.mark.slow
def test_readme_example_passes_fails_after_a_change_and_passes_after_update(pytester):
    python, toml, files = readme_example()
    assert files == ["pyproject.toml", "motions/trot.mot", "skeletons/wolf.json", "tests/test_motions.py",
                     "tests/golden-motions/"]
    contents = {"pyproject.toml": toml, "tests/test_motions.py": python}
    sources = {"motions/trot.mot": "assets/motions/wolf_trot.mot", "skeletons/wolf.json": "assets/skeletons/wolf.json"}
    for name in files[:-1]:                        # the layout as the README draws it
        (pytester.path / name).parent.mkdir(parents=True, exist_ok=True)
        if name in contents:
            (pytester.path / name).write_text(contents[name])
        else:
            shutil.copy(ROOT / sources[name], pytester.path / name)
    motion = pytester.path / "motions" / "trot.mot"
    golden = pytester.path / files[-1] / "trot"

    missing = pytester.runpytest()
    missing.assert_outcomes(failed=1)
    missing.stdout.fnmatch_lines(["*no golden set*--mot-update*"])

    pytester.runpytest("--mot-update").assert_outcomes(skipped=1)
    meta = json.loads((golden / "golden.json").read_text())
    assert [f["time"] for f in meta["frames"]] == [0, 10, 20] and meta["render"]["size"] == [96, 96]
    pytester.runpytest().assert_outcomes(passed=1)

    turned_neck(motion, motion, bone=7)
    failed = pytester.runpytest("-ra")
    failed.assert_outcomes(failed=1)
    failed.stdout.fnmatch_lines(["FAILED tests/test_motions.py::test_trot - Failed: MISMATCH *"])   # cut at 80 columns
    assert "MISMATCH ../motions/trot.mot: tail1, tail2, " in failed.stdout.str()   # the whole line, further up
    failed.stdout.fnmatch_lines(["*FAIL frame *", "*report: *mot-results*index.html*",
                                 "mot-preview: 1 motion checks failed; report: *index.html"])
    results = pytester.path / "mot-results"
    run = json.loads((results / "report.json").read_text())
    assert run["counts"]["FAIL"] == 1
    report = results / run["motions"][0]["dir"]
    assert (report / "index.html").is_file() and list(report.glob("frame_*_actual.png"))
    assert "FAIL" in (results / "index.html").read_text()

    pytester.runpytest("--mot-update").assert_outcomes(skipped=1)
    passed = pytester.runpytest()
    passed.assert_outcomes(passed=1)
    assert not (report / "index.html").exists()     # the earlier failure's page is gone


@pytest.mark.slow
def test_a_test_asking_for_other_settings_than_its_golden_set_fails(pytester, monkeypatch):
    shutil.copy(ROOT / "assets/motions/wolf_idle.mot", pytester.path / "idle.mot")
    shutil.copy(ROOT / "assets/skeletons/wolf.json", pytester.path / "wolf.json")
    pytester.makepyfile(test_idle="""
        import os
        SIZE = os.environ.get("SIZE", "32x32")
        def test_idle(mot_golden):
            mot_golden("idle.mot", skeleton="wolf.json", frames=[0], size=SIZE)
    """)
    pytester.runpytest("--mot-update", "--mot-golden-dir", "g").assert_outcomes(skipped=1)
    assert (pytester.path / "g" / "idle" / "golden.json").is_file()
    pytester.runpytest("--mot-golden-dir", "g").assert_outcomes(passed=1)
    monkeypatch.setenv("SIZE", "40x32")
    result = pytester.runpytest("--mot-golden-dir", "g")
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["*made with other settings (size)*--mot-update*"])


def test_a_misspelt_keyword_fails_naming_the_one_meant(pytester):
    shutil.copy(ROOT / "assets/motions/wolf_alert.mot", pytester.path / "alert.mot")
    shutil.copy(ROOT / "assets/skeletons/wolf.json", pytester.path / "wolf.json")
    pytester.makepyfile(test_alert="""
        def test_alert(mot_golden):
            mot_golden("alert.mot", skeleton="wolf.json", azimut=30, size="32x32")
    """)
    result = pytester.runpytest("--mot-update", "--mot-golden-dir", "g")
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["*unexpected keyword argument 'azimut'; did you mean 'azimuth'?*"])
    assert not (pytester.path / "g").exists()


def wolf_files(pytester, *motions: str) -> None:
    for motion in motions:
        shutil.copy(ROOT / f"assets/motions/wolf_{motion}.mot", pytester.path / f"{motion}.mot")
    shutil.copy(ROOT / "assets/skeletons/wolf.json", pytester.path / "wolf.json")


@pytest.mark.slow
def test_mot_update_skips_the_tests_it_wrote_sets_for_naming_them(pytester):
    wolf_files(pytester, "idle", "alert")
    pytester.makepyfile(test_wolf="""
        def test_both(mot_golden):
            mot_golden("idle.mot", skeleton="wolf.json", frames=[0], size="32x32")
            mot_golden("alert.mot", skeleton="wolf.json", frames=[0], size="32x32")

        def test_wrong_after_writing(mot_golden):
            mot_golden("idle.mot", skeleton="wolf.json", frames=[0], size="32x32", name="again")
            assert False, "the test's own assertion"
    """)
    updated = pytester.runpytest("--mot-update", "--mot-golden-dir", "g", "-rs")
    updated.assert_outcomes(skipped=1, failed=1)        # the failing test still fails
    updated.stdout.fnmatch_lines(["SKIPPED [[]1[]] *: updated golden set */g/idle: 1 frames; "
                                  "updated golden set */g/alert: 1 frames"])
    assert {p.name for p in (pytester.path / "g").iterdir()} == {"idle", "alert", "again"}   # every set was written
    pytester.runpytest("--mot-golden-dir", "g", "-k", "both").assert_outcomes(passed=1)


@pytest.mark.slow
def test_golden_sets_no_test_used_are_named_after_a_whole_run(pytester, monkeypatch):
    wolf_files(pytester, "idle", "alert")
    pytester.makepyfile(test_wolf="""
        import os

        def test_idle(mot_golden):
            mot_golden("idle.mot", skeleton="wolf.json", frames=[0], size="32x32")

        def test_alert(mot_golden):
            if not os.environ.get("ALERT_GONE"):
                mot_golden("alert.mot", skeleton="wolf.json", frames=[0], size="32x32")
    """)
    pytester.runpytest("--mot-update", "--mot-golden-dir", "g").assert_outcomes(skipped=2)
    (pytester.path / "g" / "notes").mkdir()                          # no golden.json: not a set
    whole = pytester.runpytest("--mot-golden-dir", "g")
    whole.assert_outcomes(passed=2)
    assert "no test used" not in whole.stdout.str()

    monkeypatch.setenv("ALERT_GONE", "1")
    unused = pytester.runpytest("--mot-golden-dir", "g")
    unused.assert_outcomes(passed=2)                                 # a warning, not a failure
    assert unused.ret == 0
    said = [line for line in unused.stdout.lines if "no test used" in line]
    assert said == [f"mot-preview: warning: no test used the golden set {pytester.path / 'g' / 'alert'}"]
    selected = pytester.runpytest("--mot-golden-dir", "g", "-k", "idle")      # a selection cannot tell
    selected.assert_outcomes(passed=1)
    assert "no test used" not in selected.stdout.str()


def test_the_plugin_takes_every_option_of_check_about_one_motion():
    from preview.checks.check import CheckRequest
    from preview.checks.pytest_plugin import KEYWORDS, PICTURE_KEYS, REQUEST_KEYS
    from preview.cli.parser import build_parser

    options = {a.dest for a in build_parser().subcommands["check"]._actions if a.option_strings and a.dest != "help"}
    # the session's: where the sets and reports go, --mot-update; and what only a command line does
    session = {"golden", "report", "update", "accept_failing", "junit", "jobs", "shard", "quiet"}
    assert options - session == set(KEYWORDS) - {"name"} | {"skeleton"}
    fields = set(CheckRequest.__dataclass_fields__)
    assert set(REQUEST_KEYS) <= fields and not set(PICTURE_KEYS) & fields


@pytest.mark.slow
def test_the_frames_start_end_and_speed_keywords_are_recorded_and_checked(pytester, monkeypatch):
    wolf_files(pytester, "idle")
    pytester.makepyfile(test_idle="""
        import os

        def test_idle(mot_golden):
            mot_golden("idle.mot", skeleton="wolf.json", size="32x32", start=2, end=float(os.environ["END"]),
                       speed=4, no_antialias=True)
    """)
    monkeypatch.setenv("END", "10")
    pytester.runpytest("--mot-update", "--mot-golden-dir", "g").assert_outcomes(skipped=1)
    meta = json.loads((pytester.path / "g" / "idle" / "golden.json").read_text())
    assert [f["time"] for f in meta["frames"]] == [2, 6, 10] and meta["render"]["antialias"] == "none"
    pytester.runpytest("--mot-golden-dir", "g").assert_outcomes(passed=1)
    monkeypatch.setenv("END", "14")
    result = pytester.runpytest("--mot-golden-dir", "g")
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["*made with other settings (frames)*--mot-update*"])


@pytest.mark.slow
def test_a_game_model_is_checked_by_its_keywords_as_check_draws_it(pytester):
    shutil.copy(ROOT / "assets/game/creature.dat", pytester.path / "creature.dat")
    pytester.makepyfile(test_creature="""
        def test_creature(mot_golden):
            mot_golden("creature.dat:0001.mot", model="creature.dat:0000.md", bones=True, frames=[0, 5],
                       size="32x32", name="creature")
    """)
    pytester.runpytest("--mot-update", "--mot-golden-dir", "g").assert_outcomes(skipped=1)
    meta = json.loads((pytester.path / "g" / "creature" / "golden.json").read_text())
    assert meta["model"] == {"file": "creature.dat:0000.md", "entry": None, "bones": True}
    assert meta["render"]["azimuth"] == 45.0                          # a model's three-quarter view, as check's
    pytester.runpytest("--mot-golden-dir", "g").assert_outcomes(passed=1)
