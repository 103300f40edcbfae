"""``lang2ltl synth``: decide a GR(1) spec and write its controller, or explain the conflict."""
from __future__ import annotations

import argparse
import json
import sys

HELP = "synthesize a controller from a GR(1) spec (structuredslugs or slugsin)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("spec", metavar="SPEC", help="spec file (.structuredslugs or .slugsin)")
    parser.add_argument("--out", metavar="controller.json", help="write the explicit controller as JSON")
    parser.add_argument("--dot", metavar="controller.dot", help="write the explicit controller as Graphviz DOT")
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")
    parser.add_argument("--robotics-init", action="store_true",
                        help="slugs' --sysInitRoboticsSemantics: every state allowed by env_init and "
                             "sys_init must be winning")
    parser.add_argument("--explicit-limit", type=int, default=None, metavar="N",
                        help="largest explicit controller, in states (default: ltl.synthesis.EXPLICIT_LIMIT)")


def run(args: argparse.Namespace) -> int:
    from lang2ltl.errors import EXIT_OK, EXIT_UNREALIZABLE, BadInput
    from lang2ltl.io import atomic_write_json, atomic_write_text
    from ltl.controller import ExplicitController
    from ltl.slugs import load_spec
    from ltl.synthesis import EXPLICIT_LIMIT, core_sentence, synthesize

    limit = EXPLICIT_LIMIT if args.explicit_limit is None else args.explicit_limit
    if limit < 0:
        raise BadInput("--explicit-limit must be >= 0")
    spec = load_spec(args.spec)
    result = synthesize(spec, robotics_init=args.robotics_init, explicit_limit=limit)
    ctrl = result.controller
    explicit = isinstance(ctrl, ExplicitController)
    if result.realizable and (args.out or args.dot) and not explicit:
        raise BadInput(f"{args.spec}: the controller has more than {limit} reachable states, so it stays "
                       "symbolic and cannot be written; raise --explicit-limit")
    if explicit and args.out:
        atomic_write_json(args.out, ctrl.to_json(), indent=None)
    if explicit and args.dot:
        atomic_write_text(args.dot, ctrl.to_dot())
    if args.json:
        out = {
            "realizable": result.realizable,
            "synth_ms": round(result.synth_ms, 3),
            "realizability_ms": round(result.realizability_ms, 3),
            "strategy_ms": round(result.strategy_ms, 3),
            "core_ms": round(result.core_ms, 3),
            "states": result.states,
            "controller": None if ctrl is None else ("explicit" if explicit else "symbolic"),
            "core": result.core or [],
            "semantics": "robotics" if args.robotics_init else "slugs",
        }
        if result.counterstrategy is not None:
            out["counterstrategy"] = result.counterstrategy.explain()
        print(json.dumps(out))
    elif result.realizable:
        kind = f"explicit controller with {result.states} states" if explicit else "symbolic controller"
        print(f"{args.spec}: realizable; {kind} (realizability {result.realizability_ms:.1f} ms, "
              f"strategy {result.strategy_ms:.1f} ms, total {result.synth_ms:.1f} ms)")
    else:
        print(f"{args.spec}: unrealizable: {core_sentence(result.core or [])}.")
        if result.counterstrategy is not None:
            print(result.counterstrategy.explain())
    sys.stdout.flush()
    return EXIT_OK if result.realizable else EXIT_UNREALIZABLE
