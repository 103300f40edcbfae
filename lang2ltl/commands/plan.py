"""``lang2ltl plan WORLD TEXT``: language to groundings to spec to controller to ACTIONS, symbolically."""
from __future__ import annotations

import json
import sys

HELP = "ground a monologue in a world, compile it to GR(1), synthesize, check and plan the actions"


def add_arguments(p) -> None:
    p.add_argument("world", help="world file (JSON); schema checks only, no geometry")
    p.add_argument("text", help="the instructions, or - to read them from stdin")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--beam", type=int, default=None, help="beam width of the grounder (default 3)")
    p.add_argument("--model", help="model file (default: the shipped model)")
    p.add_argument("--mode", default="hmdcg", choices=("dcg", "hdcg", "mdcg", "hmdcg"), help="inference variant")
    p.add_argument("--out", metavar="DIR", help="also write spec, controller, actions and report here")


def read_text(arg: str) -> str:
    from lang2ltl.parse import MAX_CHARS, TextTooLong
    if arg == "-":
        text = sys.stdin.read(MAX_CHARS + 1)
        if len(text) > MAX_CHARS:
            raise TextTooLong(f"text is over the limit of {MAX_CHARS} characters")
        return text
    return arg


def grounding_lines(plan, world) -> list[dict]:
    """Per sentence, the groundings in words: ``"it" -> b2 (the blue cube)``."""
    from lang2ltl.report import sentence_in_words
    return [sentence_in_words(s, world) for s in plan.groundings.sentences]


def run(args) -> int:
    from lang2ltl.default_model import default_grounder
    from lang2ltl.pipeline import plan_text
    from lang2ltl.report import print_outcome, write_outputs
    from lang2ltl.world import load_world

    world = load_world(args.world)
    text = read_text(args.text)
    grounder = default_grounder(args.beam, args.mode, args.model)
    plan = plan_text(world, text, grounder)
    out = plan.outcome
    lines = grounding_lines(plan, world)
    report = {"sentences": plan.sentences, "groundings": lines, **out.to_json(plan.sentences),
              "timings": {k: round(v, 3) for k, v in plan.timings.items()}}
    if args.out:
        write_outputs(args.out, out, report)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        for i, g in enumerate(lines):
            print(f"[s{i}] {g['sentence']}")
            for ph in g["phrases"]:
                print(f"      {ph}")
            print(f"   => {', '.join(g['root']) or '(nothing to do)'}")
        print_outcome(out, plan.sentences)
    if out.realizable is False:
        print(f"unrealizable: {out.core_text}", file=sys.stderr)
        return 3
    if out.check_ok is False:
        print(f"lang2ltl plan: controller failed the independent check: {out.check_reason}", file=sys.stderr)
        return 1
    return 0
