"""Errors raised by the ``ltl`` package, with the project's exit codes.

``ltl`` must not import ``lang2ltl``, so it keeps the project's convention on
its own: every error a user can cause carries an integer ``exit_code``, and the
``lang2ltl`` CLI prints such errors as one line with that code (see the project
README, "Exit codes"). Messages about files read ``file:line: reason``.
"""
from __future__ import annotations

from typing import Sequence

EXIT_NEGATIVE = 1
EXIT_BAD_INPUT = 2
EXIT_UNREALIZABLE = 3
EXIT_EXECUTION_FAILED = 4


class LtlError(Exception):
    """Base of every error of this package that a user can cause."""

    exit_code = EXIT_BAD_INPUT


class FormulaSyntaxError(LtlError):
    """A formula that does not parse; ``column`` is 1-based, or None if unknown."""

    def __init__(self, message: str, column: int | None = None):
        super().__init__(message)
        self.reason = message
        self.column = column


class SpecError(LtlError):
    """A specification that cannot be used: malformed, ill-typed, or over a limit.

    ``str(err)`` is ``file:line: reason`` when the file and line are known.
    """

    def __init__(self, reason: str, source: str | None = None, line: int | None = None):
        self.reason = reason
        self.source = source
        self.line = line
        super().__init__(self._render())

    def _render(self) -> str:
        where = self.source or "<spec>"
        if self.line is not None:
            where = f"{where}:{self.line}"
        return f"{where}: {self.reason}"


class ControllerFormatError(LtlError):
    """A controller file that is not a controller this package can run or check."""

    def __init__(self, reason: str, source: str | None = None):
        self.reason = reason
        self.source = source
        super().__init__(f"{source}: {reason}" if source else reason)


class EnvironmentViolation(LtlError):
    """A controller was stepped with inputs that break the environment assumptions.

    The controller's guarantees only hold while the assumptions do, so it refuses
    to invent outputs. ``violated`` names the assumptions that fail, when known.
    """

    exit_code = EXIT_EXECUTION_FAILED

    def __init__(self, message: str, violated: Sequence[str] = ()):
        super().__init__(message)
        self.violated = list(violated)


class ControllerIncomplete(LtlError):
    """A controller has no move for inputs the assumptions allow (a broken controller)."""

    exit_code = EXIT_EXECUTION_FAILED
