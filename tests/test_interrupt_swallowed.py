"""An interrupt that something swallows still wins: held inside finalizers, raised again each frame."""

import signal
import sys
import time

import numpy as np
import pytest

from preview import interrupt
from preview.output.registry import write_frames


@pytest.fixture
def armed(monkeypatch):
    """The handler installed and live as in a command; redelivery recorded instead of signalling."""
    old = {s: signal.getsignal(s) for s in interrupt.SIGNALS}
    resent = []
    interrupt._pending = None              # a redelivery left running by an earlier test stops
    interrupt._retrying.clear()
    monkeypatch.setattr(interrupt, "_redeliver", lambda: resent.append(interrupt._pending))
    interrupt.arm()
    interrupt.deliver()
    yield resent
    interrupt._pending = None
    interrupt._retrying.clear()
    interrupt.arm()            # back to a clean state for the next test
    interrupt.finish()
    for s, handler in old.items():
        signal.signal(s, handler)


class _Recorder:
    def __init__(self):
        self.added, self.committed, self.aborted, self.count, self.target = 0, False, False, 0, "out.gif"

    def add(self, frame):
        self.added += 1
        self.count += 1

    def commit(self):
        self.committed = True

    def abort(self):
        self.aborted = True


def test_a_signal_inside_a_finalizer_is_held_not_dropped(armed):
    raised = []

    class Finalized:
        def __del__(self):
            try:
                interrupt._handler(signal.SIGTERM, sys._getframe())
            except KeyboardInterrupt:
                raised.append(True)   # Python would print this as "Exception ignored" and drop it

    Finalized()       # collected at once: its __del__ runs here
    assert raised == [] and interrupt._pending == signal.SIGTERM
    deadline = time.monotonic() + 10           # the redelivery runs in a thread of its own
    while not armed and time.monotonic() < deadline:
        time.sleep(0.01)
    assert armed == [signal.SIGTERM]          # sent again, to land outside the finalizer
    with pytest.raises(KeyboardInterrupt):    # and outside one it is raised
        interrupt._handler(signal.SIGTERM, sys._getframe())


@pytest.mark.parametrize("background", [False, True])
def test_a_swallowed_interrupt_is_raised_again_at_the_next_frame(armed, background):
    writer = _Recorder()

    def frames():
        for i in range(10):
            if i == 3:
                try:
                    interrupt._handler(signal.SIGTERM, sys._getframe())
                except KeyboardInterrupt:
                    pass   # what a library's `except BaseException` would do
            yield np.zeros((4, 4, 3), np.uint8)

    with pytest.raises(KeyboardInterrupt):
        write_frames(frames(), writer, background=background)
    assert writer.aborted and not writer.committed and writer.added <= 3


def test_without_an_interrupt_every_frame_is_written(armed):
    writer = _Recorder()
    assert write_frames((np.zeros((4, 4, 3), np.uint8) for _ in range(5)), writer, background=False) == 5
    assert writer.committed and not writer.aborted
