"""A signal that lands while ctypes converts a foreign call's arguments still stops the run as an interrupt."""

import ctypes
import os
import signal
import time

import pytest

from preview import interrupt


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
    interrupt._pending = None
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
