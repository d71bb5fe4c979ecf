"""Pictures against golden sets: the check, its findings and its reports.

    check.py     CheckRequest ──check──▶ CheckResult: one motion against its golden set, or the set written
    draw.py      a request's motion, skeleton or model ──check_frames──▶ the pictures a check compares
    golden.py    golden set (PNGs + golden.json) ──load_meta, iter_frames──▶ options, view, frames; save_golden
    compare.py   expected, actual ──compare_sequences──▶ Comparison (diff pictures, boxes)
    findings.py  recorded and fitted views, golden and actual joints ──▶ what changed, in words
    report.py    summaries ──▶ index.html, report.json, JUnit XML; merge_reports for shards
    accept.py    a report + golden set ──accept_failing──▶ the failing frames replaced
    glinfo.py    which renderer made a set
    verdict.py   OK, FAIL, ERROR
    pytest_plugin.py   golden checks as pytest tests
"""
