"""Ctrl-C that is never lost.

Python turns SIGINT into a ``KeyboardInterrupt`` wherever the main thread happens to be.
Inside a callback from C++ (OMPL's validity checker, a MuJoCo or numba call), or in a
library's broad ``except``, that exception can be swallowed, and the run would carry on
as if nothing was pressed. :func:`install` latches the signal as well: the long loops
(every skill tick of a session) call :func:`check`, which raises again until the
interrupt has been handled (:func:`clear`).
"""
from __future__ import annotations

import signal
import threading
from typing import Any

_pending = False


def _handler(signum: int, frame: Any) -> None:
    global _pending
    _pending = True
    raise KeyboardInterrupt


def install() -> None:
    """Latch SIGINT (main thread only; elsewhere Python's default handling stays)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _handler)


def pending() -> bool:
    """Whether a Ctrl-C arrived that no one has handled yet."""
    return _pending


def check() -> None:
    """Raise ``KeyboardInterrupt`` if a Ctrl-C arrived and was not handled."""
    if _pending:
        raise KeyboardInterrupt


def clear() -> None:
    """The interrupt has been handled (a report written): stop re-raising it."""
    global _pending
    _pending = False
