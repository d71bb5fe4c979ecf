"""Stopping write_frames cannot hang on the encoding thread, even when the wake-up for it is lost
(an interrupt inside the main thread's queue put() can leave the queue's condition so that the
next notify wakes nobody)."""

import queue
import threading

import numpy as np
import pytest

from preview.output import registry as write


class LosesTheEnd(queue.Queue):
    """A queue whose end marker never arrives, as a lost notify leaves it."""

    def put(self, item, block=True, timeout=None):
        if item is not write._END:
            super().put(item, block, timeout)

    def put_nowait(self, item):
        self.put(item, block=False)


def test_an_interrupt_stops_the_encoding_thread_without_its_wake_up(tmp_path, monkeypatch):
    monkeypatch.setattr(write.queue, "Queue", LosesTheEnd)

    def frames():
        for i in range(10):
            if i == 3:
                raise KeyboardInterrupt
            yield np.full((16, 16, 3), 20 * i, np.uint8)

    writer = write.open_writer(str(tmp_path / "a.gif"), "gif", fps=30, loop=False,
                               palette_frames=[np.zeros((16, 16, 3), np.uint8)])
    outcome = []

    def run():
        try:
            write.write_frames(frames(), writer)
        except KeyboardInterrupt:
            outcome.append("interrupted")

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(10)
    assert not thread.is_alive(), "write_frames hung waiting for its encoding thread"
    assert outcome == ["interrupted"]
    assert list(tmp_path.iterdir()) == []


def test_a_finished_run_still_ends_on_the_marker(tmp_path):
    writer = write.open_writer(str(tmp_path / "a.gif"), "gif", fps=30, loop=False,
                               palette_frames=[np.zeros((16, 16, 3), np.uint8)])
    assert write.write_frames([np.full((16, 16, 3), v, np.uint8) for v in (0, 90, 180)], writer) == 3
    assert [p.name for p in tmp_path.iterdir()] == ["a.gif"]


@pytest.fixture(autouse=True)
def no_stray_threads():
    before = {t.name for t in threading.enumerate()}
    yield
    assert not any(t.name == "mot-preview-encode" and t.name not in before and t.is_alive()
                   for t in threading.enumerate())
