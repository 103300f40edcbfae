"""A Ctrl-C swallowed by a library still stops the run (``lang2ltl.interrupts``)."""
from __future__ import annotations

import os
import signal

import pytest

from lang2ltl import interrupts


@pytest.fixture
def latch():
    before = signal.getsignal(signal.SIGINT)
    interrupts.install()
    yield
    interrupts.clear()
    signal.signal(signal.SIGINT, before)


def test_a_swallowed_ctrl_c_is_raised_again_until_handled(latch):
    interrupts.check()  # nothing pending: no-op
    try:
        os.kill(os.getpid(), signal.SIGINT)
        signal.pthread_sigmask(signal.SIG_SETMASK, [])  # let the handler run now
    except KeyboardInterrupt:
        pass  # what a broad except in a C++ callback's wrapper does
    assert interrupts.pending()
    with pytest.raises(KeyboardInterrupt):
        interrupts.check()
    with pytest.raises(KeyboardInterrupt):
        interrupts.check()  # still pending: every long loop stops, not just the first
    interrupts.clear()
    interrupts.check()
    assert not interrupts.pending()


def test_the_robot_loop_checks_for_a_pending_interrupt(latch, monkeypatch):
    from lang2ltl.robot import ClosedLoop

    loop = ClosedLoop.__new__(ClosedLoop)  # only run()'s own bookkeeping is exercised
    steps = []
    monkeypatch.setattr(ClosedLoop, "settled", property(lambda self: False))
    monkeypatch.setattr(ClosedLoop, "at_bound", property(lambda self: False))
    monkeypatch.setattr(ClosedLoop, "step", lambda self: steps.append(1) or setattr(interrupts, "_pending", True))
    with pytest.raises(KeyboardInterrupt):
        loop.run()
    assert steps == [1]  # the step after the swallowed Ctrl-C never starts
