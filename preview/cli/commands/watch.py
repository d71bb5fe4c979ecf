"""``watch``: render, then render again whenever an input changes (preview.watch.loop), one line each.

    argv ──▶ the render's arguments ──preview.watch.loop: watch_inputs──▶ render_file, again and again
         ──▶ a line per render on stderr (and, with --serve, the page of preview.watch.serve)
"""

from __future__ import annotations

import os
import signal
import sys

from preview.cli.commands.render import render_file
from preview.cli.common import (
    EXIT_OK,
    PROG,
    archive_model_default,
    bvh_skeleton_default,
    failure_line,
    holding_warnings,
)
from preview.errors import UsageError


def watched_inputs(args) -> dict[str, str]:
    """What a render of ``args`` reads: the name shown for each input → the file read for it."""
    from preview.watch.loop import watched_file

    named = [args.motion, args.skeleton, args.model, args.index_map]
    return {name: watched_file(name) for name in dict.fromkeys(n for n in named if n)}


def _directory(path: str) -> str:
    return os.path.dirname(os.path.abspath(path))


def check_watchable(inputs: dict[str, str]) -> None:
    """Every input's directory must be there to be watched (a file itself may come later)."""
    for name, path in inputs.items():
        if not os.path.isdir(_directory(path)):
            raise UsageError(f"{name}: cannot watch it: the directory {_directory(path)} does not exist")


class Lines:
    """Says each render of a watch in one line on stderr, and on the page when there is one.

    A success: ``<what changed>: wrote out.gif: 25 frames, … in 0.21 s``, after the render's
    warnings when they differ from the last render's (the same ones are not said again). A
    failure: its one error line, and that the last good output stays.
    """

    def __init__(self, output: str, quiet: bool, page=None, inputs=()):
        self.output, self.quiet, self.page, self.inputs = output, quiet, page, dict(inputs)
        self.warnings: list[str] | None = None

    def __call__(self, render) -> None:
        what = "started" if not render.changed else f"{_names(render.changed)} changed"
        if render.ok:
            summary, warnings = render.result
            if warnings != self.warnings:
                for line in warnings:
                    print(line, file=sys.stderr)
                self.warnings = warnings
            line = f"{what}: {summary} in {render.seconds:.2f} s"
            if not self.quiet:
                print(f"{PROG}: {line}", file=sys.stderr)
        else:
            kept = f"{self.output} is kept as it was" if os.path.exists(self.output) else "no output yet"
            line = f"{failure_line(render.error)}; {kept}"
            gone = sorted({_directory(f) for f in self.inputs.values() if not os.path.isdir(_directory(f))})
            if gone:        # its watch went with it: a directory made again is not seen
                line += f"; {gone[0]} was removed: start the watch again once it is back"
            print(line, file=sys.stderr)
            line = line[len(PROG) + 2:]
        if self.page is not None:
            self.page.publish(line, render.ok)


class SpareEncoder:
    """Hands a render the encoding process a large output needs (:mod:`preview.output.process`), started
    before it was asked for: once a render has wanted one, the next is started as soon as the
    render is over, so its imports (about 0.3 s) are done while the watch waits for a change.
    :meth:`close` stops the one left unused."""

    def __init__(self):
        self.wanted = False
        self._spare = None

    def __call__(self):
        from preview.output import process as encoder

        self.wanted = True
        process, self._spare = self._spare or encoder.EncodingProcess(), None
        return process

    def refill(self) -> None:
        if self.wanted and self._spare is None:
            from preview.output import process as encoder

            self._spare = encoder.EncodingProcess()

    def close(self) -> None:
        spare, self._spare = self._spare, None
        if spare is not None:
            spare.abort()


def _names(names) -> str:
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} and {names[-1]}"


def cmd_watch(args) -> int:
    from preview import interrupt
    from preview.model.archive import is_archive_path
    from preview.output.registry import check_output_path, output_kind
    from preview.watch.loop import watch_inputs

    if is_archive_path(args.motion):
        raise UsageError(f"{args.motion} is a .dat archive; watch shows one motion: name it, ARCHIVE.dat:MEMBER "
                         f"(see {PROG} list {args.motion})")
    bvh_skeleton_default(args)
    hint = archive_model_default(args)
    if not args.skeleton and not args.model:
        raise UsageError("watch needs --skeleton FILE (the bone hierarchy) or --model FILE (a game model)" + hint)
    if not args.output:
        raise UsageError("watch needs -o OUTPUT (.gif, .apng, .webp, .mp4, .png, a %04d.png pattern or a directory)")
    if args.sheet is not None and args.sheet < 1:
        raise UsageError(f"--sheet {args.sheet}: expected at least 1 frame")
    if not args.settle >= 0:
        raise UsageError(f"--settle {args.settle}: expected a number of seconds, 0 or more")
    inputs = watched_inputs(args)
    check_watchable(inputs)
    kind = "sheet" if args.sheet is not None else output_kind(args.output, args.format)
    check_output_path(args.output, kind, inputs=list(inputs.values()))      # refused now, not at each render

    page = None
    if args.serve is not None:
        from preview.watch.serve import LatestPage

        page = LatestPage(args.output, kind, args.serve)
        print(f"{PROG}: showing {args.output} at {page.url}", file=sys.stderr)

    spare = SpareEncoder()

    def render():
        try:
            with holding_warnings() as held:    # said with the render's line, or dropped with its error
                summary = render_file(args, encoding=spare)
        except Exception:                       # bad input: the watch goes on (an interrupt does not)
            spare.refill()
            raise
        spare.refill()
        return summary, list(held)

    hangup = interrupt.catch(signal.SIGHUP)      # a closed terminal stops it as Ctrl-C does
    try:
        watch_inputs(inputs, render, Lines(args.output, args.quiet, page, inputs), settle_s=args.settle)
    finally:
        spare.close()
        if hangup is not None:
            signal.signal(signal.SIGHUP, hangup)
        if page is not None:
            page.close()
    return EXIT_OK
