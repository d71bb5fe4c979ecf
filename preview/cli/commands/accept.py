"""``check … --accept-failing``: a check report ──preview.checks.accept──▶ its failing frames into the golden sets."""

from __future__ import annotations

import os
import sys

from preview.checks.accept import accept_failing
from preview.checks.report import ReportError, read_run
from preview.checks.verdict import ERROR, FAIL, OK
from preview.cli.common import EXIT_OK, EXIT_USAGE, PROG
from preview.errors import PreviewError


def accept_command(args) -> int:
    """``check MOTION… --golden G --accept-failing [--report DIR]``: one line per motion, exit 0 or 2."""
    from pathlib import Path

    run = read_run(args.report)
    batch = len(args.motions) > 1 or bool(getattr(args, "shard", None))
    by_motion = {os.path.realpath(e["motion"]): e for e in run["motions"]}
    motions = args.motions
    if getattr(args, "shard", None):
        from preview.batch.shard import shard_motions

        motions = shard_motions(motions, args.shard)
    errors = 0
    for motion in motions:
        entry = by_motion.get(os.path.realpath(motion))
        golden = os.path.join(args.golden, Path(motion).stem) if batch else args.golden
        try:
            if getattr(args, "golden_per_renderer", False):
                from preview.checks.glinfo import renderer_golden_dir

                golden = renderer_golden_dir(golden)
            if entry is None:
                raise ReportError(f"is not in the report {os.path.join(args.report, 'report.json')}; "
                                  "check it first", file=motion)
            if entry["status"] == OK:
                line = f"{motion}: ok (it passed in the report; nothing to accept)"
            elif entry["status"] == ERROR:
                raise ReportError(f"had an error in the report ({entry['text']}); fix it and check again",
                                  file=motion)
            else:
                assert entry["status"] == FAIL
                line = f"{motion}: ok ({accept_failing(entry, args.report, golden)})"
        except PreviewError as exc:
            errors += 1
            line = f"{motion}: error: {exc}" if exc.file != motion else f"{motion}: error: {exc.message}"
        print(line, flush=True)
    if errors:
        print(f"{PROG}: {errors} of {len(motions)} motions could not be accepted", file=sys.stderr)
        return EXIT_USAGE
    return EXIT_OK
