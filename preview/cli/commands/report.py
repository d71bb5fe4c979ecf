"""``report merge``: check reports ──preview.checks.report──▶ one report (and JUnit)."""

from __future__ import annotations

import os
import sys

from preview.cli.common import EXIT_MISMATCH, EXIT_OK, EXIT_USAGE, PROG, check_file_beside
from preview.errors import OutputError, UsageError


def cmd_report(args) -> int:
    raise UsageError("report needs an action: 'report merge DIR... -o DIR'")


def cmd_report_merge(args) -> int:
    from preview.checks.report import merge_reports
    from preview.checks.verdict import ERROR, FAIL, OK
    from preview.output.registry import check_output_path

    if os.path.exists(args.output) and not os.path.isdir(args.output):
        raise OutputError("exists and is not a directory; expected the merged report's directory", file=args.output)
    check_output_path(os.path.join(args.output, "index.html") if os.path.isdir(args.output) else args.output, "html")
    if args.junit:
        check_file_beside(args.junit, args.output, "junit")
    run = merge_reports(args.inputs, args.output, junit=args.junit)
    counts = run["counts"]
    if not args.quiet:
        print(f"{PROG}: merged {len(args.inputs)} reports into {os.path.join(args.output, 'index.html')}: "
              f"{len(run['motions'])} motions: {counts[OK]} ok, {counts[FAIL]} failed, {counts[ERROR]} errors",
              file=sys.stderr)
    return EXIT_USAGE if counts[ERROR] else EXIT_MISMATCH if counts[FAIL] else EXIT_OK
