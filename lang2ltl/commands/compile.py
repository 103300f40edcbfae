"""``lang2ltl compile WORLD GROUNDINGS``: groundings -> GR(1) spec -> controller -> check -> symbolic run."""
from __future__ import annotations

import json
import sys

HELP = "compile hand-written groundings into a GR(1) spec, synthesize, check and run it symbolically"


def add_arguments(p) -> None:
    p.add_argument("world", help="world file (JSON)")
    p.add_argument("groundings", help="groundings file (JSON; at least sentences[*].root)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", metavar="DIR", help="write spec, controller (JSON and DOT), actions and report here")
    p.add_argument("--max-losses", type=int, default=None, metavar="K",
                   help="lost grasps per arm the controller must recover from (default 1)")


def run(args) -> int:
    from lang2ltl.groundings import Groundings
    from lang2ltl.io import load_json_file
    from lang2ltl.pipeline import DEFAULT_MAX_LOSSES, evaluate, phrase_index
    from lang2ltl.report import print_outcome, write_outputs
    from lang2ltl.world import load_world

    world = load_world(args.world)
    groundings = Groundings.from_json(load_json_file(args.groundings, "groundings file"), world, args.groundings)
    texts = [s.text for s in groundings.sentences]
    k = DEFAULT_MAX_LOSSES if args.max_losses is None else args.max_losses
    if k < 0:
        print("lang2ltl compile: error: --max-losses must be >= 0", file=sys.stderr)
        return 2
    outcome = evaluate(world, groundings.roots, texts, phrase_index(groundings), max_losses=k)
    report = outcome.to_json(texts)
    if args.out:
        write_outputs(args.out, outcome, report)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print_outcome(outcome, texts)
    if outcome.realizable is False:
        if not args.json:
            print(f"unrealizable: {outcome.core_text}", file=sys.stderr)
        return 3
    if outcome.check_ok is False:
        print(f"lang2ltl compile: controller failed the independent check: {outcome.check_reason}", file=sys.stderr)
        return 1
    return 0
