"""``mot-preview``'s entry: argv ──parser──▶ Namespace ──command──▶ exit status.

Every :class:`PreviewError`, ``OSError`` and ``MemoryError`` becomes one line on
stderr and exit status 2; Ctrl-C and SIGTERM exit 130 (preview.interrupt); a reader of stdout
that goes away is not an error.
"""

from __future__ import annotations

import os
import sys

from ..errors import PreviewError
from ..oserror import describe, one_line
from .commands import archive, check, encode, export, inspect, render, report, skeleton
from .common import EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, PROG, printing_warnings
from .parser import SUBCOMMANDS, build_parser

#: The parser's ``func`` names → the functions that run them.
COMMANDS = {f.__name__: f for f in (
    inspect.cmd_info, inspect.cmd_dump, render.cmd_render, check.cmd_check, report.cmd_report,
    report.cmd_report_merge, export.cmd_export, encode.cmd_encode, skeleton.cmd_skeleton,
    skeleton.cmd_skeleton_show, skeleton.cmd_skeleton_convert, archive.cmd_list, archive.cmd_unpack)}


def main(argv=None) -> int:
    from .. import interrupt

    argv = list(sys.argv[1:] if argv is None else argv)
    # SIGTERM (a CI job cancelled, `kill`) cleans up like Ctrl-C does, at any moment (preview.interrupt).
    interrupt.arm()
    try:
        interrupt.deliver()
        parser = build_parser()
        if argv and not argv[0].startswith("-") and argv[0] not in SUBCOMMANDS:
            argv.insert(0, "render")
        args = parser.parse_args(argv)
        args.argv = argv
        if not getattr(args, "func", None):
            parser.print_help(sys.stderr)
            return EXIT_USAGE
        with printing_warnings():      # the library's warnings, as this command's, while it runs
            return COMMANDS[args.func](args)
    except PreviewError as exc:
        print(f"{PROG}: {one_line(str(exc))}", file=sys.stderr)   # a newline in a path stays on the line
        return EXIT_USAGE
    except BrokenPipeError:
        # The reader of stdout went away (e.g. `| head`): not an error of ours.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except OSError as exc:
        # A write that failed midway (full disk, a vanished directory): the writer has
        # already removed its temporary file and left any earlier output alone.
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"{PROG}: {one_line(where + describe(exc))}", file=sys.stderr)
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
