"""Render again whenever an input changes: file events ──▶ settled inputs ──▶ one render each.

    the files a render reads (the motion, the skeleton, the model, an index map; an archive for a member)
        ──watchfiles: events in their directories──▶ which of them changed
        ──settle: unchanged for SETTLE_S──▶ render() ──▶ Render (what changed, time, result or error)
    a render that fails on a file changed just now ──settle again: HOLD_S──▶ render again, or the error

The process stays, so a second render costs no start-up: the imports (numpy,
trimesh, PyOpenGL, pyrender, Pillow: most of a cold command's second) are paid
by the first render only. Each render makes its own renderer and GL context
(about 2 ms; 40 ms with the scene's upload and first frame), so no state of
one render leaks into the next.

A file is read once it has stopped changing: an exporter may write it in
several steps (or a copy be under way), so after an event the files must show
the same size, times and inode for :data:`SETTLE_S`, judged from the file's
own change time where the clock allows, so a file written earlier is read at
once. A render that fails on a file changed less than :data:`HOLD_S` ago may
have caught a writer pausing mid-file: the error waits until the files have
been still that long, and a change meanwhile renders again instead. The
events come from ``watchfiles`` (inotify on Linux), watching each input's
directory, not the file, so a file replaced by a rename (as editors and
careful exporters save) is seen as well as one rewritten in place.

Nothing here prints or exits; the command line (``preview.cli.commands.watch``)
says each :class:`Render` in a line.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass

from preview import interrupt
from preview.errors import PreviewError

#: A file is read once its size, times and inode have not changed for this long (seconds).
SETTLE_S = 0.05
#: A render that failed on a file changed less than this long ago waits until the files have been
#: still this long before the error counts (a writer may have paused mid-file), seconds.
HOLD_S = 0.5
#: How often watchfiles looks at the events it has gathered (milliseconds): changes are handed over
#: once none came for this long, so a render starts this soon after the last event.
STEP_MS = 20
#: Longest watchfiles waits without a word (milliseconds): the first wait returns this soon, so
#: the watch is in place before the first render.
WAKE_MS = 100

#: What a render may fail with and the watch outlive: bad input (a broken, truncated or missing
#: file; an output that cannot be written now). Anything else is a bug and ends the command.
FAILURES = (PreviewError, OSError)


def watched_file(spec: str) -> str:
    """The file behind an input as a command names it: ``ARCHIVE.dat:MEMBER`` is ``ARCHIVE.dat``."""
    from preview.model.archive import is_member_spec, split_member_spec

    return split_member_spec(spec)[0] if is_member_spec(spec) else spec


def signature(path: str):
    """What tells one version of ``path`` from another: (inode, size, mtime, ctime) in ns, None if missing."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)


def signatures(files: Iterable[str]) -> dict:
    """:func:`signature` of each of ``files``."""
    return {f: signature(f) for f in files}


def still_for(found: Mapping, now_ns: int) -> float:
    """Seconds since the last change of any file in ``found`` (signatures), by their change times;
    0 when none is there or a time lies ahead of ``now_ns`` (another machine's clock)."""
    times = [s[3] for s in found.values() if s is not None]
    if not times:
        return 0.0
    return max(0.0, (now_ns - max(times)) / 1e9)


def settle(files: Iterable[str], quiet_s: float, *, sleep: Callable[[float], None] = time.sleep,
           monotonic: Callable[[], float] = time.monotonic, wall_ns: Callable[[], int] = time.time_ns) -> dict:
    """Wait until ``files`` have not changed for ``quiet_s`` seconds; their signatures then.

    Still means: the signatures seen ``quiet_s`` apart are equal, or the files'
    own change times are that old already (then no wait at all).
    """
    files = list(files)
    last, since = signatures(files), monotonic()
    while True:
        quiet = max(monotonic() - since, still_for(last, wall_ns()))
        if quiet >= quiet_s:
            return last
        sleep(quiet_s - quiet)
        current = signatures(files)
        if current != last:
            last, since = current, monotonic()


@dataclass(frozen=True)
class Render:
    """One render of a watch. ``changed``: the inputs (as named) that changed since the last one,
    empty for the first; ``seconds``: how long it took; ``result``: what ``render()`` returned, or
    ``error``: what it raised (one of :data:`FAILURES`; the last good output is as it was)."""

    changed: tuple[str, ...]
    seconds: float
    result: object = None
    error: BaseException | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


def file_events(files: Iterable[str]) -> Iterator[set]:
    """Sets of changed paths among ``files``, from watchfiles, watching their directories (not
    recursively); an empty set now and then when nothing happened. Watching has begun once the
    first set (empty, within :data:`WAKE_MS`) is out. KeyboardInterrupt ends it."""
    import watchfiles

    wanted, directories = set(), set()
    for f in files:
        for path in {located(f), os.path.realpath(f)}:        # a link and what it points to
            wanted.add(path)
            directories.add(os.path.dirname(path))
    # Handed over once no event came for STEP_MS (or, for a file written without a pause, after 10 s
    # at most); whether the files are still is settle's to judge, not the events'.
    yield from watchfiles.watch(*sorted(directories), watch_filter=lambda change, path: path in wanted,
                                step=STEP_MS, rust_timeout=WAKE_MS, yield_on_timeout=True, recursive=False,
                                debounce=10_000)


def located(path: str) -> str:
    """``path`` with its directory resolved (links, ``..``) and its own name kept: the name a
    directory watch reports it by."""
    directory, name = os.path.split(os.path.abspath(path))
    return os.path.join(os.path.realpath(directory), name)


def watch_inputs(inputs: Mapping[str, str], render: Callable[[], object], report: Callable[[Render], None], *,
                 settle_s: float = SETTLE_S, hold_s: float = HOLD_S,
                 events: Iterable[set] | None = None) -> None:
    """Render once, then again each time one of ``inputs`` changes, until interrupted (or ``events``
    run out: a test's).

    ``inputs``: the name shown for each input (``"anim.mot"``,
    ``"creature.dat:0000.md"``) → the file it is read from. ``render()`` makes
    the output; :data:`FAILURES` it raises are reported and the watch goes on.
    ``report`` is told of every render. ``events``: iterable of sets of changed
    paths (default :func:`file_events`; an empty set is only a wake-up).
    """
    files = sorted(set(inputs.values()))
    events = iter(file_events(files) if events is None else events)
    next(events, None)                                   # watching from here: no change is missed
    shown = _render_settled(files, (), settle(files, settle_s), render, report, hold_s)
    for changes in events:
        if not changes:
            continue
        current = settle(files, settle_s)
        changed = tuple(name for name, f in inputs.items() if current[f] != shown[f])
        if changed:
            shown = _render_settled(files, changed, current, render, report, hold_s)


def _render_settled(files, changed, found, render, report, hold_s) -> dict:
    """Render the inputs as ``found`` (their signatures); report it; the signatures it showed.

    A failure on a file changed less than ``hold_s`` ago waits for ``hold_s`` of stillness first:
    changed meanwhile, it renders again (reporting only that); still, the error is reported.
    """
    while True:
        started = time.monotonic()
        try:
            result = render()
        except FAILURES as exc:
            seconds = time.monotonic() - started
            if still_for(found, time.time_ns()) < hold_s:
                later = settle(files, hold_s)
                if later != found:
                    found = later
                    continue
            report(Render(changed, seconds, error=exc))
            return found
        report(Render(changed, time.monotonic() - started, result=result))
        # The output is committed and the watch goes back to waiting: a signal that came during the
        # commit, held so the output went in whole, ends the watch now, and a later one at once.
        interrupt.resume()
        return found
