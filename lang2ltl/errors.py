"""Errors a user can cause, and the exit codes they map to.

The exit codes are fixed by the project's contracts (README, "Exit codes"). Any
exception that carries an integer ``exit_code`` attribute is reported by the CLI
as one line on stderr with that code, never as a traceback. Packages that must
not import ``lang2ltl`` (``ltl``) follow the same convention on their own.
"""
from __future__ import annotations

EXIT_OK = 0
EXIT_NEGATIVE = 1
EXIT_BAD_INPUT = 2
EXIT_UNREALIZABLE = 3
EXIT_EXECUTION_FAILED = 4
EXIT_INTERNAL = 70
EXIT_INTERRUPTED = 130


class Lang2LtlError(Exception):
    """Base of every error the CLI reports in one line."""

    exit_code = EXIT_BAD_INPUT


class BadInput(Lang2LtlError):
    """Input that cannot be used: a malformed file, an unknown name, a limit exceeded."""

    exit_code = EXIT_BAD_INPUT


class Unrealizable(Lang2LtlError):
    """The instructions conflict; ``core`` names the conflicting labels."""

    exit_code = EXIT_UNREALIZABLE

    def __init__(self, message: str, core: list[str] | None = None):
        super().__init__(message)
        self.core = list(core or [])


class ExecutionFailed(Lang2LtlError):
    """A skill or a final task check failed on the robot."""

    exit_code = EXIT_EXECUTION_FAILED
