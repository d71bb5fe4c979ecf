"""A signal that lands while ctypes converts a foreign call's arguments still stops the run as an interrupt."""

import ctypes
import os
import signal
import sys
import time

import numpy as np
import pytest

from preview import interrupt
from preview.output.registry import write_frames


class _SignalledArgument:
    """An argument type whose conversion is where the signal arrives (as in PyOpenGL's from_param)."""

    @classmethod
    def from_param(cls, value):
        os.kill(os.getpid(), signal.SIGINT)      # the handler runs here, inside the conversion
        for _ in range(1000):
            pass
        return ctypes.c_int(value)


@pytest.fixture
def armed():
    saved = {s: signal.getsignal(s) for s in interrupt.SIGNALS}
    interrupt.arm()
    interrupt.deliver()
    yield
    for s, handler in saved.items():
        signal.signal(s, handler)
    interrupt._state.pending = None
    interrupt.finish()          # the interrupt raised here is not the next test's


def test_interrupt_during_argument_conversion_is_a_keyboard_interrupt(armed):
    libc = ctypes.CDLL(None)
    absolute = libc.abs
    absolute.argtypes = [_SignalledArgument]
    absolute.restype = ctypes.c_int
    with pytest.raises(KeyboardInterrupt):
        try:
            assert absolute(-3) == 3            # the call itself completes
        except ctypes.ArgumentError as exc:     # the interrupt raised inside the conversion
            pytest.fail(f"the interrupt came out as {exc!r}")
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:   # delivered again a few milliseconds later
            time.sleep(0.001)


def test_in_argument_conversion_looks_up_the_stack():
    def from_param():
        def helper():
            import sys
            return sys._getframe()
        return helper()

    assert interrupt.in_argument_conversion(from_param())
    import sys
    assert not interrupt.in_argument_conversion(sys._getframe())


# ----------------------------------------------------------------------------
# An interrupt that something swallows still wins: held inside finalizers, raised again each frame.


@pytest.fixture
def armed_recording(monkeypatch):
    """The handler installed and live as in a command; redelivery recorded instead of signalling."""
    old = {s: signal.getsignal(s) for s in interrupt.SIGNALS}
    resent = []
    interrupt._state.pending = None              # a redelivery left running by an earlier test stops
    interrupt._retrying.clear()
    monkeypatch.setattr(interrupt, "_redeliver", lambda: resent.append(interrupt._state.pending))
    interrupt.arm()
    interrupt.deliver()
    yield resent
    interrupt._state.pending = None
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


def test_a_signal_inside_a_finalizer_is_held_not_dropped(armed_recording):
    raised = []

    class Finalized:
        def __del__(self):
            try:
                interrupt._handler(signal.SIGTERM, sys._getframe())
            except KeyboardInterrupt:
                raised.append(True)   # Python would print this as "Exception ignored" and drop it

    Finalized()       # collected at once: its __del__ runs here
    assert raised == [] and interrupt._state.pending == signal.SIGTERM
    deadline = time.monotonic() + 10           # the redelivery runs in a thread of its own
    while not armed_recording and time.monotonic() < deadline:
        time.sleep(0.01)
    assert armed_recording == [signal.SIGTERM]          # sent again, to land outside the finalizer
    with pytest.raises(KeyboardInterrupt):    # and outside one it is raised
        interrupt._handler(signal.SIGTERM, sys._getframe())


@pytest.mark.parametrize("background", [False, True])
def test_a_swallowed_interrupt_is_raised_again_at_the_next_frame(armed_recording, background):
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


def test_without_an_interrupt_every_frame_is_written(armed_recording):
    writer = _Recorder()
    assert write_frames((np.zeros((4, 4, 3), np.uint8) for _ in range(5)), writer, background=False) == 5
    assert writer.committed and not writer.aborted


def test_a_block_entered_before_the_command_was_armed_again_leaves_the_new_state_alone(armed):
    """A generator suspended inside a commit and closed late (by the garbage collector, during the
    next command in the same process) must not end that command's own commit block."""
    def writes():
        with interrupt.committing("old.gif"):
            yield

    stale = writes()
    next(stale)                          # suspended inside its block
    interrupt.arm()                      # the next command starts
    with interrupt.committing("new.gif"):
        stale.close()                    # GeneratorExit: the stale block ends in the middle of ours
        assert interrupt._state.held == 1
    assert interrupt._state.settled == "new.gif"
    interrupt.finish()
