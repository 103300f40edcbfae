"""The ``lang2ltl`` command line: one subcommand per pipeline stage.

Each subcommand lives in ``lang2ltl/commands/<name>.py`` with ``HELP``,
``add_arguments(parser)`` and ``run(args) -> int``. Modules import their heavy
dependencies inside ``run`` so that ``lang2ltl synth`` does not load MuJoCo.

Errors that carry an ``exit_code`` (bad input, unrealizable specs, failed
execution) are reported in one line on stderr; see README, "Exit codes".
"""
from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
import traceback
from typing import Sequence

from . import interrupts
from .errors import EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED

#: Subcommand name -> module under lang2ltl.commands, in the order of the pipeline.
COMMANDS: dict[str, str] = {
    "run": "run",
    "plan": "plan",
    "compile": "compile",
    "synth": "synth",
    "check": "check",
    "simulate": "simulate",
    "train": "train",
    "eval": "eval",
    "corpus": "corpus",
}


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors in one line with exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _available() -> dict[str, object]:
    mods = {}
    for name, mod in COMMANDS.items():
        try:
            mods[name] = importlib.import_module(f"lang2ltl.commands.{mod}")
        except ModuleNotFoundError as exc:  # `run` is added by the end-to-end work
            if exc.name != f"lang2ltl.commands.{mod}":
                raise
    return mods


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="lang2ltl", description="Ground spoken-style robot instructions, compile them to "
                     "GR(1), synthesize and check a controller, and run it on a simulated Baxter.")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, mod in _available().items():
        p = sub.add_parser(name, help=getattr(mod, "HELP", ""), description=getattr(mod, "HELP", ""))
        mod.add_arguments(p)  # type: ignore[attr-defined]
        p.set_defaults(_module=mod)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not args.command:
        parser.print_help(sys.stderr)
        return EXIT_BAD_INPUT
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(name)s: %(message)s")
    interrupts.install()
    try:
        return int(args._module.run(args) or 0)
    except KeyboardInterrupt:
        interrupts.clear()
        print(f"lang2ltl {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return 0
    except Exception as exc:  # noqa: BLE001 - the CLI is the one place that turns errors into exit codes
        code = getattr(exc, "exit_code", None)
        if isinstance(code, int):
            print(f"lang2ltl {args.command}: error: {exc}", file=sys.stderr)
            return code
        if os.environ.get("LANG2LTL_DEBUG"):
            traceback.print_exc()
        else:
            print(f"lang2ltl {args.command}: internal error: {type(exc).__name__}: {exc} "
                  "(this is a bug; rerun with LANG2LTL_DEBUG=1 for a traceback)", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
