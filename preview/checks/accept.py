"""Accept the failing frames of a reviewed check into the golden sets, without rendering again.

    report (report.json, summary.json, frame_<n>_actual.png) ──accept_failing──▶ golden set (those PNGs replaced)

A check that fails writes, per motion, the actual pictures of its failing
frames and a ``summary.json`` naming the motion (with its SHA-256), the
golden set and each golden frame's file (:func:`check_details`). After a
person has looked at the report and agrees with the new pictures,
``check … --accept-failing`` copies exactly those pictures over the golden
frames they were compared with, and those frames' joints in golden.json
(what a later check names the moved bones from) with them; passing frames
and passing motions are left alone, and nothing is rendered. It refuses when the motion or the golden set
changed since the report was written (the pictures would no longer be what
was reviewed), and when the failure was not frame by frame (a different
frame count or size: that needs ``--update``).
"""

from __future__ import annotations

import hashlib
import json
import os

from preview.checks.report import ReportError


def file_digest(path: str | None) -> str | None:
    """SHA-256 (hex) of a file's bytes (of the member's, for ``ARCHIVE.dat:MEMBER``); None for no file."""
    if not path:
        return None
    from preview.model.archive import is_member_spec, read_member

    if is_member_spec(path):
        return hashlib.sha256(read_member(path)).hexdigest()
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def check_details(motion: str, skeleton: str | None, golden: str, meta: dict) -> dict:
    """What a failing check's ``summary.json`` records so that its frames can be accepted later."""
    return {"motion": motion, "motion_sha256": file_digest(motion), "skeleton": skeleton, "golden": golden,
            "golden_frames": [{"time": e["time"], "file": e["file"]} for e in meta["frames"]]}


def _with_accepted_joints(meta: dict, summary: dict, indices: list[int]) -> dict | None:
    """``meta`` with the accepted frames' joints (the report's ``actual_joints``) in place of the old
    ones, so that a later check names the bones that moved from the accepted pose; None when there is
    nothing to replace (a set without joints, a report of other bones)."""
    joints = summary.get("actual_joints")
    if (not isinstance(joints, dict) or summary.get("bones") != meta.get("bones") or not meta.get("bones")
            or any(str(i) not in joints or "joints" not in meta["frames"][i] for i in indices)):
        return None
    frames = [dict(entry) for entry in meta["frames"]]
    for i in indices:
        frames[i]["joints"] = joints[str(i)]
    return {**meta, "frames": frames}


def accept_failing(entry: dict, report_dir: str, golden: str) -> str:
    """Copy the failing frames' actual pictures of one report ``entry`` into the golden set ``golden``.

    Everything is checked before the first file is replaced; each frame is
    written beside its target and renamed over it. Returns what was done, in
    words. Raises ReportError (or GoldenError) when the frames cannot be accepted.
    """
    from PIL import Image

    from preview.checks.golden import load_meta

    summary = entry.get("summary")
    if not isinstance(summary, dict) or "golden_frames" not in summary:
        raise ReportError("the report has no summary of this motion's failing frames; check it again",
                          file=os.path.join(report_dir, entry["dir"]))
    if summary.get("problem"):
        raise ReportError(f"{summary['problem']}: that is not a failure of single frames; rewrite the whole set "
                          "with --update", file=entry["motion"])
    if os.path.realpath(summary["golden"]) != os.path.realpath(golden):
        raise ReportError(f"the report compared with the golden set {summary['golden']}, not {golden}",
                          file=entry["motion"])
    if file_digest(entry["motion"]) != summary.get("motion_sha256"):
        raise ReportError("the motion changed since the report was written; check it again before accepting",
                          file=entry["motion"])
    meta = load_meta(golden)
    if [(e["time"], e["file"]) for e in meta["frames"]] != [(e["time"], e["file"]) for e in summary["golden_frames"]]:
        raise ReportError("the golden set changed since the report was written; check again before accepting",
                          file=golden)
    from preview.checks.glinfo import renderer_key

    drawn, made = summary.get("renderer"), meta.get("renderer")
    if isinstance(drawn, dict) and isinstance(made, dict) and renderer_key(drawn) != renderer_key(made):
        from preview.log import warn

        warn(f"{entry['motion']}: the accepted frames were drawn by {drawn.get('renderer')}, the rest of "
             f"{golden} by {made.get('renderer')}; a set per renderer (--golden-per-renderer) keeps them apart")
    directory = os.path.join(report_dir, entry["dir"])
    plan = []
    for frame in summary["frames"]:
        if frame["passed"]:
            continue
        source = os.path.join(directory, os.path.basename(str(frame.get("files", {}).get("actual", ""))))
        target = os.path.join(golden, os.path.basename(meta["frames"][frame["index"]]["file"]))
        try:
            with Image.open(source) as picture, Image.open(target) as old:
                if picture.size != old.size:
                    raise ReportError(f"is {picture.size[0]}×{picture.size[1]}, the golden frame "
                                      f"{old.size[0]}×{old.size[1]}", file=source)
        except (OSError, ValueError) as exc:
            raise ReportError(f"cannot read the report's actual frame: {exc}", file=source) from None
        plan.append((source, target, str(frame.get("label", frame["index"]))))
    if not plan:
        return f"nothing to accept: no failing frame in {directory}"
    from preview import interrupt
    from preview.checks.golden import GOLDEN_FILE
    from preview.files.atomic import atomic_output

    recorded = _with_accepted_joints(meta, summary, [int(f["index"]) for f in summary["frames"] if not f["passed"]])
    outputs = []
    try:
        for source, target, _ in plan:   # every frame written beside its target before the first is replaced
            with open(source, "rb") as fh:
                data = fh.read()
            outputs.append(atomic_output(target, suffix=".png"))
            with open(outputs[-1].path, "wb") as fh:
                fh.write(data)
        if recorded is not None:         # golden.json with the accepted frames' joints, likewise
            outputs.append(atomic_output(os.path.join(golden, GOLDEN_FILE), suffix=".json"))
            with open(outputs[-1].path, "w") as fh:
                json.dump(recorded, fh, indent=2)
                fh.write("\n")
        with interrupt.committing(golden):     # every frame renamed, or none: a signal waits
            for output in outputs:
                output.commit()
    except BaseException:
        for output in outputs:
            output.abort()
        raise
    labels = ", ".join(label for _, _, label in plan)
    return f"accepted {len(plan)} failing frame{'s' if len(plan) != 1 else ''} ({labels}) into {golden}"
