"""Benchmark: compile + synthesis (explicit controller included) + independent check, by world size.

    .venv/bin/python bench/compile_synth.py            # 2, 4, 8, 16 cubes; sorting and stacking
    .venv/bin/python bench/compile_synth.py --repeat 5

Worlds have 2 bins and cubes split evenly between the two sides of the table
(each arm reaches its own side), so both arms work. Goals:

- sorting: every cube into the bin on its side (``place(all(type=cube, rel=left), in(left_bin))`` and the
  mirror sentence);
- stacking: the cubes on each side into one tower (``stack(all(type=cube, rel=left))`` and the mirror).

Target (issue 4): compile + synthesis at most 100 ms for up to 8 cubes. The check is reported separately.
Times are medians over ``--repeat`` runs, in one process; results go to bench/results/compile_synth.{md,json},
with the load average before and after (the machine is shared, and load inflates the times).
``--sizes 2,4,8`` skips the 16-cube worlds (the slow part of a run).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import lang2ltl  # noqa: E402,F401  (BLAS threads)
from lang2ltl.io import atomic_write_json, atomic_write_text  # noqa: E402
from lang2ltl.pipeline import evaluate  # noqa: E402
from lang2ltl.symbols import parse_symbol  # noqa: E402
from lang2ltl.world import parse_world  # noqa: E402

COLOURS = ["red", "blue", "green", "yellow", "orange", "purple", "white", "black"]


def world(n: int):
    objs = []
    per_side = n // 2
    for side, sign in (("l", 1), ("r", -1)):
        for k in range(per_side):
            col, row = divmod(k, 3)
            x = -0.18 + 0.10 * row
            y = sign * (0.12 + 0.095 * col)
            objs.append({"id": f"{side}{k}", "type": "cube", "color": COLOURS[k % len(COLOURS)],
                         "position": [round(x, 3), round(y, 3), 0.02]})
    objs += [{"id": "left_bin", "type": "bin", "position": [-0.10, 0.45, 0.0]},
             {"id": "right_bin", "type": "bin", "position": [-0.10, -0.45, 0.0]}]
    return parse_world({"id": f"bench-{n}", "objects": objs})


TASKS = {
    "sorting": [["place(object=all(type=cube, rel=left), region=in(left_bin))"],
                ["place(object=all(type=cube, rel=right), region=in(right_bin))"]],
    "stacking": [["stack(object=all(type=cube, rel=left))"], ["stack(object=all(type=cube, rel=right))"]],
}


def run_once(w, roots) -> dict:
    syms = [frozenset(parse_symbol(s, w) for s in r) for r in roots]
    out = evaluate(w, syms, [f"sentence {i}" for i in range(len(roots))], find_core=False)
    assert out.realizable and out.check_ok, (out.core_text, out.check_reason)
    t = out.timings
    return {"compile_ms": t["compile_ms"], "synth_ms": t["synth_ms"], "check_ms": t["check_ms"],
            "execute_ms": t["execute_ms"], "states": out.controller.num_states,
            "spec_bits": sum(v.nbits for v in out.compiled.spec.variables), "steps": out.run.steps}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="2,4,8,16")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    args = ap.parse_args(argv)
    load_before = " ".join(f"{x:.2f}" for x in os.getloadavg())
    rows = []
    for task, roots in TASKS.items():
        for n in [int(x) for x in args.sizes.split(",")]:
            w = world(n)
            runs = [run_once(w, roots) for _ in range(args.repeat)]
            med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
            med["compile_plus_synth_ms"] = statistics.median(r["compile_ms"] + r["synth_ms"] for r in runs)
            rows.append({"task": task, "cubes": n, **{k: round(v, 2) for k, v in med.items()}})
            print(json.dumps(rows[-1]), flush=True)
    load_after = " ".join(f"{x:.2f}" for x in os.getloadavg())
    lines = ["# Compile + synthesis + check by world size", "",
             f"Median of {args.repeat} runs in one process on this machine ({time.strftime('%Y-%m-%d')}; "
             f"load average {load_before} before, {load_after} after, on {os.cpu_count()} CPUs shared with "
             "other work). Target: compile + synthesis (explicit controller included) <= 100 ms up to 8 cubes.",
             "",
             "| task | cubes | spec bits | controller states | compile ms | synth ms | compile+synth ms | "
             "check ms | symbolic run ms | target met |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        met = "yes" if r["cubes"] > 8 or r["compile_plus_synth_ms"] <= 100 else "no"
        if r["cubes"] > 8:
            met = "n/a"
        lines.append(f"| {r['task']} | {r['cubes']} | {r['spec_bits']:.0f} | {r['states']:.0f} | {r['compile_ms']:.1f} | "
                     f"{r['synth_ms']:.1f} | {r['compile_plus_synth_ms']:.1f} | {r['check_ms']:.1f} | "
                     f"{r['execute_ms']:.1f} | {met} |")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out / "compile_synth.json", {"rows": rows, "repeat": args.repeat,
                                                   "load_before": load_before, "load_after": load_after})
    atomic_write_text(out / "compile_synth.md", "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
