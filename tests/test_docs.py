"""The manual tells the truth: README.md and every docs/*.md page, checked against the code.

    each page ──mot-preview lines (indented, fenced or inline)──▶ the command line's parser: command, options
              ──./tasks, pytest, bench/ lines──▶ the tasks script, the pytest options, the benchmark's options
              ──```python blocks not run elsewhere──▶ compile();  the skeleton example ──▶ parse_skeleton
              ──relative links (and #anchors), `preview/…` paths, `preview.…` names──▶ files, headings, imports

The ```python blocks of the front page and of docs/python-api.md are run by tests/test_readme_api.py, the CI
workflow of docs/check.md by tests/test_ci_recipe.py, the front page's pytest example by tests/test_pytest_plugin.py.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import json
import re
import shlex

import pytest

from conftest import ROOT
from preview.cli.parser import build_parser

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
IDS = [str(p.relative_to(ROOT)) for p in PAGES]
#: Being rewritten on its own; its module names are not checked until then (its links and commands are).
NAMES_UNCHECKED: set[str] = set()
#: Python blocks tests/test_readme_api.py runs (the rest are compiled here).
RUN_ELSEWHERE = {"README.md", "docs/python-api.md"}
#: Paths the set-up makes (./tasks test), absent from a fresh clone.
MADE_BY_SETUP = {"tests/clients/node_modules"}
#: The words that stand for something in a synopsis: such a line is checked option by option, not parsed whole.
PLACEHOLDER = re.compile(r"[\[\]…|<>]|\.\.\.|\bK/N\b")


def text_of(page) -> str:
    return page.read_text(encoding="utf-8")


def fenced(text: str) -> list[tuple[str, str]]:
    """(language, body) of every ``` block."""
    return re.findall(r"^```(\w*)\n(.*?)^```$", text, flags=re.S | re.M)


def without_fences(text: str) -> str:
    return re.sub(r"^```.*?^```$", "", text, flags=re.S | re.M)


def indented_blocks(text: str) -> list[list[str]]:
    """The indented code blocks (4 spaces, after a blank line) outside fences and lists, as lists of lines."""
    blocks, current, previous_blank = [], None, True
    for line in without_fences(text).split("\n"):
        if current is not None:
            if line.startswith("    ") or not line.strip():
                current.append(line)
                continue
            blocks.append(current)
            current = None
        if line.startswith("    ") and line.strip() and previous_blank:
            current = [line]
        previous_blank = not line.strip()
    if current is not None:
        blocks.append(current)
    return [[line[4:] for line in block] for block in blocks]


def command_lines(text: str, program: str, inline: bool = True) -> list[str]:
    """Every command line of ``program`` on a page: lines of indented and fenced (not yaml) blocks, a ``$ `` prompt
    allowed, with the synopsis continuation lines (deeper, starting with ``[``) joined on, and inline code spans;
    descriptions after a gap of three spaces and ``# comments`` cut off. ``inline``: code spans too (fragments
    of prose, such as `mot-preview check`, are checked option by option only)."""
    lines = []
    blocks = indented_blocks(text) + [body.split("\n") for lang, body in fenced(text) if lang in ("", "sh", "bash")]
    for block in blocks:
        for line in block:
            stripped = line.strip()
            if stripped.startswith("$ "):
                stripped = stripped[2:]
            if stripped.startswith(program + " ") or stripped == program:
                lines.append(stripped)
            elif lines and stripped.startswith("[") and line.startswith(" ") and lines[-1] is not None:
                lines[-1] += " " + stripped
            else:
                lines.append(None)         # anything else ends a command (output, prose)
    lines += [span for span in code_spans(text) if span.startswith(program + " ")] if inline else []
    cut = []
    for line in filter(None, lines):
        line = re.split(r"\s#\s|\s#$|\s[>|]\s", line)[0]       # a comment, a redirection, a pipe
        line = re.split(r" {3,}(?!\[)", line)[0]      # a description column, not a continuation
        cut.append(line.strip())
    return cut


def code_spans(text: str) -> list[str]:
    """The inline code spans outside fences, a span wrapped over lines joined again (none crosses a paragraph)."""
    spans = re.findall(r"`([^`]+)`", without_fences(text))
    return [re.sub(r"\s*\n\s*", " ", span) for span in spans if "\n\n" not in span]


def words(line: str) -> list[str]:
    try:
        return shlex.split(line)
    except ValueError:                 # an apostrophe in a synopsis
        return line.split()


def the_parser(argv: list[str]):
    """(parser of the command ``argv`` names, argv as ``main`` hands it to argparse)."""
    top = build_parser()
    argv = list(argv)
    if argv and argv[0] in ("[render]", "render"):
        argv[0] = "render"
    elif argv and not argv[0].startswith("-") and argv[0] not in top.subcommands:
        argv.insert(0, "render")
    if not argv or argv[0].startswith("-"):
        return top, argv
    parser = top.subcommands[argv[0]]
    for action in parser._actions:                     # report merge, skeleton convert / show
        if action.__class__.__name__ == "_SubParsersAction" and len(argv) > 1 and argv[1] in action.choices:
            parser = action.choices[argv[1]]
    return parser, argv


def option_words(argv: list[str]) -> list[str]:
    """Every option a line names, brackets and alternatives (``a|--b``) taken apart."""
    found = []
    for word in argv:
        for part in word.strip("[]").split("|"):
            part = part.strip("[]…").split("=", 1)[0]
            if re.fullmatch(r"--?[A-Za-z][\w-]*", part):
                found.append(part)
    return found


def all_command_lines():
    for page, name in zip(PAGES, IDS):
        for line in command_lines(text_of(page), "mot-preview"):
            yield name, line


def option_problems(text: str) -> list[str]:
    """Each option a ``mot-preview`` line of ``text`` names that its command does not take."""
    problems = []
    for line in command_lines(text, "mot-preview"):
        argv = words(line)[1:]
        parser, _ = the_parser(argv)
        flags = {flag for action in parser._actions for flag in action.option_strings}
        problems += [f"{line}: {option} is not an option of {parser.prog!r}"
                     for option in option_words(argv) if option not in flags]
    return problems


def parse_problems(text: str) -> list[str]:
    """Each ``mot-preview`` line of ``text``'s code blocks without placeholders that argparse refuses as ``main``
    would hand it over (types, choices, required options, nothing left over)."""
    problems = []
    for line in command_lines(text, "mot-preview", inline=False):
        if PLACEHOLDER.search(line):
            continue
        parser, argv = the_parser(words(line)[1:])
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            try:
                _, extras = build_parser().parse_known_args(argv)
            except SystemExit:
                problems.append(f"{line}: {err.getvalue().strip().splitlines()[-1]}")
                continue
        if extras:
            problems.append(f"{line}: {parser.prog} does not take {' '.join(extras)}")
    return problems


@pytest.mark.parametrize("page", PAGES, ids=IDS)
def test_every_mot_preview_command_names_options_its_command_takes(page):
    problems = option_problems(text_of(page))
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("page", PAGES, ids=IDS)
def test_every_concrete_mot_preview_command_parses_whole(page):
    """A line without placeholders is a command a user may paste: it parses as it is."""
    problems = parse_problems(text_of(page))
    assert not problems, "\n".join(problems)


def test_the_manual_shows_a_command_of_every_kind():
    """The checks above see the commands: a page's examples cannot drop out of them unnoticed."""
    lines = list(all_command_lines())
    assert len(lines) > 60
    seen = {the_parser(words(line)[1:])[1][0] for _, line in lines if words(line)[1:]}
    commands = set(build_parser().subcommands)
    assert seen >= commands, commands - seen
    first = command_lines(text_of(ROOT / "README.md"), "mot-preview")
    assert "mot-preview assets/motions/wolf_trot.mot --skeleton assets/skeletons/wolf.json -o trot.gif" in first


def test_a_wrong_option_in_an_example_is_found():
    """The checks can fail: a misspelt option, an option of another command, a bad value, a missing argument."""
    page = ("Try\n\n    mot-preview anim.mot --skeletn bones.json -o out.gif\n"
            "    mot-preview info anim.mot --golden g/\n"
            "    mot-preview anim.mot --skeleton b.json -o out.gif --up x\n"
            "    mot-preview check anim.mot --skeleton b.json\n"
            "\nand `mot-preview dump anim.mot --csvv`.\n")
    assert [p.split(": ", 1)[1] for p in option_problems(page)] == [
        "--skeletn is not an option of 'mot-preview render'", "--golden is not an option of 'mot-preview info'",
        "--csvv is not an option of 'mot-preview dump'"]
    refused = parse_problems(page)
    assert len(refused) == 4 and "invalid choice: 'x'" in refused[2] and "required: --golden" in refused[3]


def tasks() -> dict[str, str]:
    """./tasks' commands, each with the text of its branch."""
    script = (ROOT / "tasks").read_text()
    body = script[script.index('case "${1:-}" in'):]
    return dict(re.findall(r"^    (\w+)\)\n(.*?)^        ;;", body, flags=re.S | re.M))


@pytest.mark.parametrize("page", PAGES, ids=IDS)
def test_every_tasks_command_exists(page):
    known = tasks()
    assert {"demo", "test", "lint", "lock", "bench", "fuzz", "assets"} <= set(known)
    for line in command_lines(text_of(page), "./tasks"):
        argv = words(line)[1:]
        assert argv and argv[0] in known, f"{page.name}: {line}: ./tasks has no such command"
        if "--latest" in argv:
            assert argv[0] == "test" and "--latest" in known["test"], f"{page.name}: {line}"


def declared_pytest_options() -> set[str]:
    sources = (ROOT / "preview/checks/pytest_plugin.py").read_text() + (ROOT / "tests/conftest.py").read_text()
    return set(re.findall(r'addoption\(\s*"(--[\w-]+)"', sources))


@pytest.mark.parametrize("page", PAGES, ids=IDS)
def test_every_pytest_option_of_ours_exists(page):
    declared = declared_pytest_options()
    assert {"--mot-update", "--mot-golden-dir", "--mot-results-dir", "--update-golden"} <= declared
    text = text_of(page)
    named = [o for line in command_lines(text, "pytest") for o in option_words(words(line)[1:])]
    named += re.findall(r"(--mot-[\w-]+|--update-golden)", without_fences(text))
    assert not [o for o in named if (o.startswith("--mot-") or o == "--update-golden") and o not in declared]


@pytest.mark.parametrize("page", PAGES, ids=IDS)
def test_every_benchmark_option_exists(page):
    """``bench/X.py --option`` (a command line or inline): X exists and takes the option."""
    text = without_fences(text_of(page))
    for script, rest in re.findall(r"(bench/\w+\.py)((?: \[?--?[\w-]+(?: [^\s\]`\-][^\s\]`]*)?\]?)*)", text):
        source = (ROOT / script).read_text() if (ROOT / script).is_file() else pytest.fail(f"{script} missing")
        for option in re.findall(r"--[\w-]+", rest):
            assert f'"{option}"' in source, f"{page.name}: {script} has no {option}"


@pytest.mark.parametrize("page", [p for p, n in zip(PAGES, IDS) if n not in RUN_ELSEWHERE],
                         ids=[n for n in IDS if n not in RUN_ELSEWHERE])
def test_python_blocks_of_other_pages_compile(page):
    for lang, body in fenced(text_of(page)):
        if lang == "python":
            compile(body, str(page), "exec")
        elif lang == "json":
            json.loads(body)


def test_the_skeleton_file_example_is_a_skeleton_file():
    from preview.skeletons.schema import parse_skeleton

    text = text_of(ROOT / "docs/skeletons.md")
    example = next(b for b in indented_blocks(text) if b[0].startswith('{"name": "wolf"'))
    skeleton = parse_skeleton(json.loads("\n".join(example)))
    assert list(skeleton.names) == ["root", "spine"]
    index_map = next(b for b in indented_blocks(text) if b[0].startswith('{"Hips": -1'))
    assert json.loads(index_map[0])["Hips"] == -1


def slug(heading: str) -> str:
    """The anchor GitHub gives a heading."""
    heading = re.sub(r"[^\w\- ]", "", heading.strip().lower().replace("`", ""))
    return heading.replace(" ", "-")


def anchors(page) -> set[str]:
    return {slug(h) for h in re.findall(r"^#{1,6} (.+)$", without_fences(text_of(page)), flags=re.M)}


def link_problems(page) -> list[str]:
    """Each relative link of ``page`` (inline or a ``[name]: target`` line) to a missing file or heading."""
    text = without_fences(text_of(page))
    links = re.findall(r"\]\(([^)\s]+)\)", text)
    links += re.findall(r'^ {0,3}\[[^\]]+\]:\s+(\S+)(?:\s+"[^"]*")?\s*$', text, flags=re.M)
    problems = []
    for link in links:
        if re.match(r"[a-z]+:", link):                         # https:, mailto:
            continue
        path, _, anchor = link.partition("#")
        target = (page.parent / path).resolve() if path else page
        if not target.exists():
            problems.append(f"{link}: no such file")
        elif anchor and target.suffix == ".md" and anchor not in anchors(target):
            problems.append(f"{link}: no heading #{anchor} in {target.name}")
    return problems


@pytest.mark.parametrize("page", PAGES, ids=IDS)
def test_every_relative_link_points_at_a_file_and_heading(page):
    problems = link_problems(page)
    assert not problems, "\n".join(problems)


def test_a_broken_link_is_found(tmp_path):
    (tmp_path / "other.md").write_text("# The `other` page, in short\n")
    page = tmp_path / "page.md"
    page.write_text("# Top\n\n[gone](missing.md), [here](#top), [nowhere](#bottom),"
                    " [there](other.md#the-other-page-in-short), [not there](other.md#other),"
                    " [web](https://example.org/x.md)\n\n[ref]: gone/too.md\n")
    assert link_problems(page) == ["missing.md: no such file", "#bottom: no heading #bottom in page.md",
                                   "other.md#other: no heading #other in other.md", "gone/too.md: no such file"]


@pytest.mark.parametrize("page", PAGES, ids=IDS)
def test_every_path_of_the_tree_named_exists(page):
    """`preview/…`, `bench/…`, `tests/…`, `docs/…`, `assets/…`, `lock/…` in backticks name files of the tree."""
    tree = re.compile(r"(?:preview|bench|tests|docs|assets|lock|\.ci)/[\w./-]*")
    spans = [span for span in code_spans(text_of(page)) if tree.fullmatch(span)]
    missing = [p for p in spans if not (ROOT / p.rstrip("/")).exists() and p not in MADE_BY_SETUP]
    assert not missing, missing


@pytest.mark.parametrize("page", [p for p, n in zip(PAGES, IDS) if n not in NAMES_UNCHECKED],
                         ids=[n for n in IDS if n not in NAMES_UNCHECKED])
def test_every_preview_name_imports(page):
    """`preview.a.b` and `preview.a.b.name` starting a code span are modules, or names in them."""
    problems = []
    names = {m.group(0) for span in code_spans(text_of(page)) for m in [re.match(r"preview(?:\.\w+)+", span)] if m}
    for dotted in sorted(names):
        parts = dotted.split(".")
        for cut in range(len(parts), 0, -1):
            try:
                module = importlib.import_module(".".join(parts[:cut]))
            except ImportError:
                continue
            obj = module
            try:
                for name in parts[cut:]:
                    obj = getattr(obj, name)
            except AttributeError:
                problems.append(dotted)
            break
    assert not problems, problems
