"""``list`` and ``unpack``: a .dat ──preview.model.archive──▶ a listing, or its members on disk."""

from __future__ import annotations

import json
import sys

from preview.cli.common import EXIT_OK, PROG, load_archive_arg, warn


def cmd_list(args) -> int:
    from preview.model.archive import listing

    archive = load_archive_arg(args.archive)
    rows = listing(archive, warn=warn)
    if args.json:
        json.dump({"file": args.archive, "members": rows}, sys.stdout, indent=2)
        print()
        return EXIT_OK
    print(f"{args.archive}: {len(rows)} members")
    table = [("index", "type", "name", "tool name", "size", "frames", "curves")]
    for r in rows:
        table.append((str(r["index"]), r["type"], r["name"], r["tool_name"], str(r["size"]),
                      *("-" if r.get(k) is None else str(r[k]) for k in ("frames", "curves"))))
    widths = [max(len(row[i]) for row in table) for i in range(len(table[0]))]
    for row in table:
        print("  ".join(cell.rjust(w) if i in (0, 4, 5, 6) else cell.ljust(w)
                        for i, (cell, w) in enumerate(zip(row, widths))).rstrip())
    return EXIT_OK


def cmd_unpack(args) -> int:
    from preview.model.archive import unpack

    archive = load_archive_arg(args.archive)
    paths = unpack(archive, args.output)
    if not args.quiet:
        print(f"{PROG}: wrote {len(paths)} files to {args.output}", file=sys.stderr)
    return EXIT_OK
