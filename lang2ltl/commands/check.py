"""``lang2ltl check``: verify an explicit controller against a GR(1) spec, independently of the solver."""
from __future__ import annotations

import argparse
import json

HELP = "check that a controller (JSON) satisfies a GR(1) spec"

#: Controller files above this size are bad input.
MAX_CONTROLLER_BYTES = 64 * 1024 * 1024


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("spec", metavar="SPEC", help="spec file (.structuredslugs or .slugsin)")
    parser.add_argument("controller", metavar="controller.json", help="explicit controller (slugs JSON layout)")
    parser.add_argument("--json", action="store_true", help="print the verdict as one JSON object")


def run(args: argparse.Namespace) -> int:
    from lang2ltl.errors import EXIT_NEGATIVE, EXIT_OK
    from lang2ltl.io import load_json_file
    from ltl.check import check_controller
    from ltl.controller import ExplicitController
    from ltl.slugs import load_spec

    spec = load_spec(args.spec)
    data = load_json_file(args.controller, "controller file", limit=MAX_CONTROLLER_BYTES)
    ctrl = ExplicitController.from_json(data, spec=spec, source=args.controller)
    result = check_controller(spec, ctrl)
    if args.json:
        print(json.dumps({"ok": result.ok, "reason": result.reason, "run": result.run,
                          "loop_start": result.loop_start, "states": result.states,
                          "transitions": result.transitions}))
    elif result.ok:
        print(f"{args.controller}: {result.reason}")
    else:
        print(f"{args.controller}: violation: {result.reason}")
        for k, step in enumerate(result.run):
            vals = " ".join(f"{n}={int(v) if isinstance(v, bool) else v}" for n, v in step.items())
            mark = "  <- loop starts here" if result.loop_start == k else ""
            print(f"  step {k}: {vals}{mark}")
        if result.loop_start is not None:
            print(f"  (then back to step {result.loop_start}, forever)")
    return EXIT_OK if result.ok else EXIT_NEGATIVE
