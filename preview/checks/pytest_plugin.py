"""A pytest plugin: golden-image checks of motions as ordinary tests (entry point ``pytest11``).

    test ──mot_golden("walk.mot", skeleton="bones.json")──▶ preview.checks.check.check against <golden dir>/<name>/
         ──mismatch──▶ the test fails; its report lies under <results dir>/<test>/, a page for all in index.html

The fixture makes a :class:`~preview.checks.check.CheckRequest` of its
keywords and calls :func:`~preview.checks.check.check`, what ``mot-preview
check`` calls too, so a golden set written by ``pytest --mot-update`` and
one written by ``mot-preview check --update`` are the same thing, and each
can check the other's.

Options (command line, or the ini file):

- ``--mot-golden-dir DIR`` / ini ``mot_golden_dir`` (default ``mot-golden``):
  where the golden sets are, one folder per check (the motion's stem, or ``name=``);
- ``--mot-results-dir DIR`` / ini ``mot_results_dir`` (default ``mot-results``):
  each failing test's report in a folder named after the test, and
  ``index.html`` for the whole run;
- ``--mot-update``: write the golden sets instead of checking them; a test
  that wrote one is skipped, the reason naming the set (as pytest-mpl does).

After a whole run (no test deselected, none left out by ``-x``), the golden
sets in the golden directory that no test used are named in the terminal
summary, one warning line each.

Ini paths are relative to the ini file's directory, command-line ones to the
current directory; the motion, skeleton, model and index map paths a test
gives are relative to the test file.
"""

from __future__ import annotations

import os
import re

import pytest

_RUN = pytest.StashKey[dict]()
#: What ``--mot-update`` wrote in a test: the lines saying so, the reason it is skipped with.
_WROTE = pytest.StashKey[list]()
#: The picture options, as ``mot-preview check`` names them (``fps``: ``--fps``, RenderOptions.frame_rate).
PICTURE_KEYS = ("size", "azimuth", "elevation", "distance", "zoom", "follow", "no_ground", "no_antialias", "backend",
                "fps")
#: The keywords that are fields of CheckRequest of the same name (and options of ``mot-preview check``).
REQUEST_KEYS = ("model", "bones", "entry", "index_map", "skin", "root", "up", "scale", "any_magic", "strict", "game",
                "bvh_positions", "frames", "start", "end", "speed", "tolerance", "max_share", "min_ssim", "refit",
                "golden_per_renderer")
#: Every keyword ``mot_golden`` takes besides the motion and ``skeleton``: each option of ``mot-preview check``
#: about one motion (the golden set, the report and --update are the session's, see the options above).
KEYWORDS = ("name", *PICTURE_KEYS, *REQUEST_KEYS)
#: Keywords that are paths, relative to the test file.
PATH_KEYS = ("skeleton", "model", "index_map")


def _check_keywords(options: dict) -> None:
    """TypeError, with the keyword meant, for one ``mot_golden`` does not take: a misspelt picture
    option would otherwise be recorded as its default."""
    import difflib

    for key in options:
        if key not in KEYWORDS:
            close = difflib.get_close_matches(key, KEYWORDS, n=1)
            hint = f"did you mean {close[0]!r}?" if close else "it takes " + ", ".join(KEYWORDS)
            raise TypeError(f"mot_golden() got an unexpected keyword argument {key!r}; {hint}")


def pytest_addoption(parser):
    group = parser.getgroup("mot-preview", "golden-image checks of .mot motions (the mot_golden fixture)")
    group.addoption("--mot-update", action="store_true",
                    help="write the golden sets of mot_golden checks instead of comparing with them")
    group.addoption("--mot-golden-dir", metavar="DIR", help="where mot_golden's golden sets are (ini mot_golden_dir)")
    group.addoption("--mot-results-dir", metavar="DIR",
                    help="where failing mot_golden checks put their reports (ini mot_results_dir)")
    parser.addini("mot_golden_dir", "where mot_golden's golden sets are", default="mot-golden")
    parser.addini("mot_results_dir", "where mot_golden's reports go", default="mot-results")


def _directory(config, option: str, ini: str) -> str:
    given = config.getoption(option)
    if given:
        return os.path.abspath(given)
    base = config.inipath.parent if config.inipath else config.rootpath
    return os.path.join(str(base), config.getini(ini))


def pytest_configure(config):
    config.stash[_RUN] = {"golden": _directory(config, "--mot-golden-dir", "mot_golden_dir"),
                          "results": _directory(config, "--mot-results-dir", "mot_results_dir"),
                          "update": config.getoption("--mot-update"), "entries": [], "updated": [],
                          "used": set(), "deselected": False, "complete": False}


def _slug(nodeid: str) -> str:
    """A folder name for a test: its node id with everything but letters, digits, ``.-_`` as ``_``."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", nodeid).strip("_")[:150]


def _size(value) -> tuple[int, int]:
    """``size=``: ``"WxH"`` or ``(W, H)``, checked against the renderer's limits."""
    from preview.errors import PreviewError
    from preview.view.options import check_size

    given = value
    if isinstance(value, str):
        try:
            value = tuple(int(v) for v in value.lower().replace("×", "x").split("x"))
        except ValueError:
            raise ValueError(f"mot_golden(size={given!r}): expected 'WIDTHxHEIGHT', e.g. '480x480'") from None
    try:
        return check_size(value)
    except PreviewError as exc:
        raise ValueError(f"mot_golden(size={given!r}): {exc.message}") from None


def _picture(options: dict):
    """The RenderOptions of the picture keywords; without ``azimuth``, a model is seen from its
    three-quarter view, as ``mot-preview check --update`` sees it."""
    from preview.errors import RenderError
    from preview.view.options import RenderOptions, default_azimuth

    given = {key: options[key] for key in PICTURE_KEYS if options.get(key) is not None}
    picture = {"azimuth": default_azimuth(bool(options.get("model")))}
    picture.update({key: given[key] for key in ("azimuth", "elevation", "distance", "zoom", "follow", "backend")
                    if key in given})
    if "size" in given:
        picture["size"] = _size(given["size"])
    if given.get("no_ground"):
        picture["ground"] = False
    if given.get("no_antialias"):
        picture["antialias"] = "none"
    if "fps" in given:
        picture["frame_rate"] = given["fps"]
    try:
        return RenderOptions(**picture)
    except RenderError as exc:
        key = "fps" if exc.where == "frame_rate" else exc.where
        raise ValueError(f"mot_golden({key}={given.get(key)!r}): {exc.message}") from None


def _request(motion: str, golden: str, report: str, update: bool, options: dict):
    """The CheckRequest of one ``mot_golden`` call (its paths already made relative to the test file)."""
    from preview.checks.check import CheckRequest
    from preview.errors import PreviewError

    fields = {key: options[key] for key in REQUEST_KEYS if options.get(key) is not None}
    if "frames" in fields:
        fields["frames"] = tuple(fields["frames"])
    try:
        return CheckRequest(motion, golden, skeleton=options.get("skeleton"), report=report, update=update,
                            options=_picture(options), **fields)
    except PreviewError as exc:
        raise ValueError(f"mot_golden(): {exc.message}") from None


@pytest.fixture
def mot_golden(request):
    """Check a motion against its golden set: ``mot_golden("walk.mot", skeleton="bones.json", …)``.

    Keywords, each an option of ``mot-preview check`` (``no_ground`` is ``--no-ground``): ``name``
    (the golden set's folder, default the motion's stem); what is drawn: ``skeleton``, ``model``,
    ``bones``, ``entry``, ``index_map``, ``skin``, ``root``, ``up``, ``scale``; how the motion is
    read: ``any_magic``, ``strict``, ``game``, ``bvh_positions``; the picture: ``size`` ("WxH"),
    ``azimuth``, ``elevation``, ``distance``, ``zoom``, ``follow``, ``no_ground``,
    ``no_antialias``, ``backend``, ``fps``, and the motion frames: ``frames``, else ``start``,
    ``end``, ``speed``; the limits ``tolerance``, ``max_share``, ``min_ssim``; ``refit``,
    ``golden_per_renderer``. Any other is a TypeError that names the keyword meant, a value out of
    range a ValueError. The picture and frames are what ``--mot-update`` writes; a check fails when
    they no longer match the golden set's. Returns the verdict (``3/3 frames within tolerance``); a
    failure's first line is the motion as given and the verdict.
    """
    from preview.checks.check import StaleGoldenError, check
    from preview.checks.report import motion_entry, write_single_report
    from preview.checks.verdict import FAIL, OK
    from preview.errors import PreviewError

    run = request.config.stash[_RUN]
    here = str(request.path.parent)
    used = set()

    def check_motion(motion, *, skeleton=None, name=None, **options):
        from pathlib import Path

        _check_keywords(options)
        given = os.fspath(motion)
        motion = os.path.join(here, given)
        options["skeleton"] = skeleton
        for key in PATH_KEYS:
            if options.get(key):
                options[key] = os.path.join(here, os.fspath(options[key]))
        name = name or Path(motion).stem
        if name in used:
            raise ValueError(f"mot_golden: {name!r} is checked twice in one test; give each check its own name=")
        used.add(name)
        golden = os.path.join(run["golden"], name)
        run["used"].add(golden)
        report = os.path.join(run["results"], _slug(request.node.nodeid), name)
        checking = _request(motion, golden, report, run["update"], options)
        problem = None
        try:
            result = check(checking)
        except StaleGoldenError as exc:
            problem = f"{exc}; run pytest --mot-update to rewrite it"
        except PreviewError as exc:
            problem = f"{exc}" + ("" if run["update"] else " (pytest --mot-update writes the golden set)")
        if problem:
            pytest.fail(problem, pytrace=False)
        if run["update"]:
            run["updated"].append(result.golden)
            request.node.stash.setdefault(_WROTE, []).append(result.summary)
            return result.summary
        if result.passed:   # a passing test keeps no report; one from an earlier failing run would mislead
            for stale in ("index.html", "report.json"):
                if os.path.isfile(os.path.join(report, stale)):
                    os.unlink(os.path.join(report, stale))
        else:
            write_single_report(motion, result.passed, result.summary, report_dir=report, golden=result.golden)
        entry = motion_entry(motion, OK if result.passed else FAIL, result.summary, report, ".", result.golden)
        run["entries"].append({**entry, "dir": os.path.relpath(report, run["results"]),
                               "motion": f"{request.node.nodeid}: {os.path.relpath(motion)}"})
        if not result.passed:
            # The first line is what `pytest -ra` shows: the motion as the test names it, then the verdict.
            lines = [line.replace(motion, given, 1) for line in result.lines]
            verdict = f"MISMATCH {given}: {result.summary.split('; report in ')[0]}"
            pytest.fail("\n".join([verdict, *lines, f"report: {os.path.join(report, 'index.html')}"]), pytrace=False)
        return result.summary

    return check_motion


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item):
    """A test that wrote golden sets (``--mot-update``) is skipped once it has run, as pytest-mpl skips
    the tests whose baseline images it generated: it checked nothing. A test that failed anyway fails."""
    result = yield
    wrote = item.stash.get(_WROTE, None)
    if wrote:
        del item.stash[_WROTE]
        pytest.skip("; ".join(wrote))
    return result


def pytest_deselected(items):
    run = items[0].config.stash.get(_RUN, None) if items else None
    if run is not None:
        run["deselected"] = True


def golden_sets(root: str) -> list[str]:
    """The golden sets under ``root``: each directory that holds a golden.json (not looking inside a
    set), in sorted order."""
    from preview.checks.golden import GOLDEN_FILE

    found = []
    for folder, folders, files in os.walk(root):
        if GOLDEN_FILE in files:
            found.append(folder)
            folders.clear()
        folders.sort()
    return found


def unused_sets(root: str, used: set[str]) -> list[str]:
    """The golden sets under ``root`` that are none of ``used`` nor inside one (a renderer's folder)."""
    used = {os.path.realpath(u) for u in used}
    return [folder for folder in golden_sets(root)
            if not any(os.path.realpath(folder) == u or os.path.realpath(folder).startswith(u + os.sep)
                       for u in used)]


def pytest_sessionfinish(session, exitstatus):
    run = session.config.stash.get(_RUN, None)
    if not run:
        return
    # Only a whole run can say which golden sets no test uses.
    run["complete"] = (not run["deselected"] and not session.shouldfail and not session.shouldstop
                       and exitstatus in (pytest.ExitCode.OK, pytest.ExitCode.TESTS_FAILED))
    if run["entries"]:
        from preview.checks.report import write_run_report

        write_run_report(run["results"], run["entries"], golden=run["golden"])


def pytest_terminal_summary(terminalreporter, config):
    run = config.stash.get(_RUN, None)
    if not run:
        return
    if run["updated"]:
        count = len(run["updated"])
        terminalreporter.write_line(f"mot-preview: wrote {count} golden set{'s' if count != 1 else ''} under "
                                    f"{run['golden']}")
    failed = sum(e["status"] != "ok" for e in run["entries"])
    if failed:
        terminalreporter.write_line(f"mot-preview: {failed} motion checks failed; report: "
                                    f"{os.path.join(run['results'], 'index.html')}")
    if run["used"] and run["complete"]:
        for folder in unused_sets(run["golden"], run["used"]):
            terminalreporter.write_line(f"mot-preview: warning: no test used the golden set {folder}", yellow=True)
