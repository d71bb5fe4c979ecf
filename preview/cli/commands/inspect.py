"""``info`` and ``dump``: a .mot ──read_mot──▶ Motion ──curve_table / dump.write_json, write_csv──▶ stdout."""

from __future__ import annotations

import json
import sys

from preview.cli.common import EXIT_OK, bvh_skeleton_default, load_motion, load_skeleton_arg, warn
from preview.convert.dump import curve_table
from preview.mot.layout import FPS, GAMES


def cmd_info(args) -> int:
    motion = load_motion(args.motion, args)
    rows = curve_table(motion)
    summary = {
        "file": args.motion, "magic": motion.magic.decode("latin-1"), "game": motion.game,
        "frame_count": motion.frame_count, "loop": motion.loop, "fps": FPS,
        "duration_s": round(motion.frame_count / FPS, 6),
        "curves": rows, "warnings": motion.warnings,
    }
    if args.json:
        json.dump(summary, sys.stdout, indent=2)
        print()
        return EXIT_OK
    n_unknown = len(motion.unknown)
    print(f"{args.motion}: {summary['magic']} ({GAMES[motion.game].title} layout), {motion.frame_count} frames "
          f"({motion.frame_count / FPS:.2f} s at {FPS} fps), {'loops' if motion.loop else 'plays once'}, "
          f"{len(rows)} curves" + (f" ({n_unknown} with unknown property codes)" if n_unknown else ""))
    if not rows:
        return EXIT_OK
    header = ("bone", "code", "family", "channel", "keys", "frames", "values")
    table = [header]
    for r in rows:
        if r["channel"] is None:
            table.append((str(r["bone"]), str(r["code"]), "unknown", "-", str(r["keys"]), "-", "-"))
            continue
        lo, hi = r["min"], r["max"]
        values = f"{lo:.4g} … {hi:.4g}" if lo is not None and hi is not None else "non-finite"
        table.append((str(r["bone"]), str(r["code"]), r["family"], r["channel"], str(r["keys"]),
                      f"{r['first_frame']}–{r['last_frame']}", values))
    widths = [max(len(row[i]) for row in table) for i in range(len(header))]
    right = {0, 1, 4}
    for row in table:
        print("  ".join(cell.rjust(w) if i in right else cell.ljust(w)
                        for i, (cell, w) in enumerate(zip(row, widths))).rstrip())
    return EXIT_OK


def cmd_dump(args) -> int:
    bvh_skeleton_default(args)                 # a BVH's joints come with it, as render and export pose it
    motion = load_motion(args.motion, args)
    skeleton = load_skeleton_arg(args.skeleton, args.index_map, args) if args.skeleton else None
    from preview.convert import dump

    # Streamed: the same bytes as dump_document through json.dump / write_csv, one channel at a time.
    if args.csv:
        dump.write_csv(motion, sys.stdout, skeleton, source=args.motion, warn=warn)
    else:
        dump.write_json(motion, sys.stdout, skeleton, source=args.motion, compact=args.compact, warn=warn)
        print()
    return EXIT_OK
