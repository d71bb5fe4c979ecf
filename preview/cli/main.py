"""``mot-preview``'s entry: argv ──parser──▶ Namespace ──command──▶ exit status.

Every :class:`PreviewError`, ``OSError`` and ``MemoryError`` becomes one line on
stderr and exit status 2; Ctrl-C and SIGTERM exit 130 (preview.interrupt); a reader of stdout
that goes away is not an error.
"""

from __future__ import annotations

import argparse
import difflib
import os
import sys

from preview.cli.commands import archive, check, encode, export, inspect, render, report, skeleton, watch
from preview.cli.common import EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, PROG, failure_line, printing_warnings
from preview.cli.parser import Parser, build_parser
from preview.errors import PreviewError
from preview.files.oserror import one_line

#: The parser's ``func`` names → the functions that run them.
COMMANDS = {f.__name__: f for f in (
    inspect.cmd_info, inspect.cmd_dump, render.cmd_render, check.cmd_check, report.cmd_report,
    report.cmd_report_merge, export.cmd_export, encode.cmd_encode, skeleton.cmd_skeleton,
    skeleton.cmd_skeleton_show, skeleton.cmd_skeleton_convert, archive.cmd_list, archive.cmd_unpack,
    watch.cmd_watch)}


def command_typo(parser: Parser, word: str) -> None:
    """A first word that is no file and spelt nearly as a command is refused, naming the command
    (``chek`` would otherwise be read as the motion of a render)."""
    close = difflib.get_close_matches(word, list(parser.subcommands), n=1, cutoff=0.75)
    if close and not os.path.exists(word) and not os.path.splitext(word)[1] and ":" not in word:
        parser.error(f"unknown command {word!r}; did you mean {close[0]!r}?")


def command_parser(parser: argparse.ArgumentParser, args) -> argparse.ArgumentParser:
    """The parser of the (sub-)command ``args`` were parsed for: ``check``'s, ``report merge``'s …"""
    while True:
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        chosen = getattr(args, subs[0].dest, None) if subs else None
        if chosen not in (subs[0].choices if subs else {}):
            return parser
        parser = subs[0].choices[chosen]


def unrecognized(parser: argparse.ArgumentParser, extras: list[str]) -> None:
    """Refuse arguments the command does not take with its own usage line, and the option meant."""
    flags = [flag for action in parser._actions for flag in action.option_strings]
    hints = []
    for extra in extras:
        if extra.startswith("-"):
            close = difflib.get_close_matches(extra.split("=", 1)[0], flags, n=1)
            if close:
                hints.append(f"{extra.split('=', 1)[0]}: did you mean {close[0]}?")
    parser.error(f"unrecognized arguments: {' '.join(extras)}" + (f" ({'; '.join(hints)})" if hints else ""))


def main(argv=None) -> int:
    from preview import interrupt

    argv = list(sys.argv[1:] if argv is None else argv)
    # SIGTERM (a CI job cancelled, `kill`) cleans up like Ctrl-C does, at any moment (preview.interrupt).
    interrupt.arm()
    try:
        interrupt.deliver()
        parser = build_parser()
        if argv and not argv[0].startswith("-") and argv[0] not in parser.subcommands:
            command_typo(parser, argv[0])
            argv.insert(0, "render")
        args, extras = parser.parse_known_args(argv)
        if extras:
            unrecognized(command_parser(parser, args), extras)
        args.argv = argv
        if not getattr(args, "func", None):
            parser.print_help(sys.stderr)
            return EXIT_USAGE
        # the library's warnings (and notices, without -q), as this command's, while it runs
        with printing_warnings(quiet=bool(getattr(args, "quiet", False))):
            return COMMANDS[args.func](args)
    except PreviewError as exc:
        print(failure_line(exc), file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:
        # The reader of stdout went away (e.g. `| head`): not an error of ours.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except OSError as exc:
        # A write that failed midway (full disk, a vanished directory): the writer has
        # already removed its temporary file and left any earlier output alone.
        print(failure_line(exc), file=sys.stderr)
        return EXIT_USAGE
    except MemoryError as exc:
        # An allocation the limits did not foresee (an address-space cap, a small machine): every
        # output has been aborted on the way out, as for any error.
        said = f": {one_line(str(exc))}" if str(exc) else ""
        print(f"{PROG}: out of memory{said}; try fewer frames (--start, --end, --fps) or a smaller --size",
              file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        late = interrupt.finish()       # the output was committed first: still a success
        if late:
            print(f"{PROG}: {late}", file=sys.stderr)
