"""Generate the corpus worlds (run once; the JSON files are the data, this is their provenance).

    python corpora/tools/make_worlds.py

Writes ``corpora/worlds/<id>.json`` and ``corpora/worlds/INDEX.md``. Every world
passes the simulator's geometric checks (reach, resting contact, overlaps), so
any corpus entry can be run in the sim. Worlds are distinct in the contracts'
sense: each has a different set of cubes, colours, bins or initial supports.
Seeds are fixed, so a rerun reproduces the same files.
"""
from __future__ import annotations

import json
import math
import random
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from lang2ltl.world import CUBE_SIZE, parse_world  # noqa: E402
from sim.geometry import validate_geometry  # noqa: E402

OUT = ROOT / "corpora" / "worlds"
BINS = {"left": (-0.10, 0.45, 0.0), "right": (-0.10, -0.45, 0.0)}
X_RANGE = (-0.20, 0.07)
Y_ABS = (0.10, 0.31)
SPACING = 0.09
LETTER = {"red": "r", "green": "g", "blue": "b", "yellow": "y", "orange": "o", "purple": "p",
          "white": "w", "black": "k", "pink": "i", "brown": "n", "gray": "a"}

# (id, task, colours per cube, bins, stacks [(bottom index, top index...)], in_bin {cube index: side},
#  arriving [cube indices], id scheme, centre cubes [indices placed near y=0])
SPECS = []


def spec(wid, task, colours, bins=("left", "right"), stacks=(), in_bin=None, arriving=(), scheme="letter",
         centre=(), bin_colours=None):
    SPECS.append(dict(id=wid, task=task, colours=colours, bins=bins, stacks=stacks, in_bin=in_bin or {},
                      arriving=arriving, scheme=scheme, centre=centre, bin_colours=bin_colours or {}))


# Sorting: 2-8 cubes, 2-4 colours, 1-2 bins.
spec("sort-01", "sorting", ["red", "blue"])
spec("sort-02", "sorting", ["red", "blue", "red", "blue"])
spec("sort-03", "sorting", ["red", "red", "blue"])
spec("sort-04", "sorting", ["green", "yellow", "green", "yellow"])
spec("sort-05", "sorting", ["red", "blue", "blue", "red", "red", "blue"])
spec("sort-06", "sorting", ["red", "blue", "green"])
spec("sort-07", "sorting", ["red", "blue", "green", "red", "blue", "green"])
spec("sort-08", "sorting", ["orange", "purple", "orange", "purple"])
spec("sort-09", "sorting", ["red", "blue", "green", "yellow"])
spec("sort-10", "sorting", ["white", "black", "white", "black", "white"])
spec("sort-11", "sorting", ["red", "blue", "red", "blue"], bins=("left",))
spec("sort-12", "sorting", ["red", "blue", "red"], bins=("right",))
spec("sort-13", "sorting", ["red", "blue", "red", "blue", "red", "blue", "red", "blue"])
spec("sort-14", "sorting", ["yellow", "blue", "yellow", "blue"], in_bin={0: "left"})
spec("sort-15", "sorting", ["red", "green", "red", "green", "red"], in_bin={1: "right"})
spec("sort-16", "sorting", ["red", "blue", "red", "blue"], arriving=(3,))
spec("sort-17", "sorting", ["red", "blue", "red", "blue", "red"], arriving=(3, 4))
spec("sort-18", "sorting", ["green", "blue"], arriving=(1,))
spec("sort-19", "sorting", ["red", "blue", "green", "yellow", "red", "blue"])
spec("sort-20", "sorting", ["purple", "green", "purple"], bins=("left",))
spec("sort-21", "sorting", ["red", "blue", "red", "blue", "blue"], scheme="numbered")
spec("sort-22", "sorting", ["orange", "blue", "orange", "blue", "orange", "blue"], scheme="word")
spec("sort-23", "sorting", ["red", "blue", "green", "red"], centre=(3,))
spec("sort-24", "sorting", ["red", "blue", "red", "blue"], bin_colours={"left": "red", "right": "blue"})
spec("sort-25", "sorting", ["yellow", "green", "yellow", "green"], bin_colours={"left": "green", "right": "yellow"})
spec("sort-26", "sorting", ["black", "white", "red"], bins=("right",))
spec("sort-27", "sorting", ["red", "blue", "red", "blue", "green"], stacks=((0, 1),))
spec("sort-28", "sorting", ["red", "blue", "blue"], arriving=(2,), bins=("left",))
spec("sort-29", "sorting", ["red", "green", "blue", "yellow", "red", "green", "blue", "yellow"])
spec("sort-30", "sorting", ["pink", "blue", "pink"], in_bin={2: "left"})
spec("sort-31", "sorting", ["red", "blue", "red", "blue", "red", "blue"], in_bin={0: "right", 1: "left"})
spec("sort-32", "sorting", ["orange", "yellow", "orange", "yellow"], arriving=(2,))
spec("sort-33", "sorting", ["red", "blue", "red", "blue", "red", "blue", "red"], scheme="numbered")
spec("sort-34", "sorting", ["green", "red", "green"], centre=(1,))
spec("sort-35", "sorting", ["blue", "yellow", "blue", "yellow", "blue"], bins=("left",), arriving=(4,))
spec("sort-36", "sorting", ["red", "blue", "green", "red", "blue"], stacks=((2, 3),), in_bin={4: "left"})
# Stacking: 2-6 cubes, 2-4 colours, 0-1 bins, some starting with stacks.
spec("stack-01", "stacking", ["red", "blue"], bins=())
spec("stack-02", "stacking", ["red", "green", "blue"], bins=())
spec("stack-03", "stacking", ["red", "green", "blue"], bins=(), stacks=((0, 1),))
spec("stack-04", "stacking", ["red", "green", "blue"], bins=(), stacks=((2, 1, 0),))
spec("stack-05", "stacking", ["yellow", "orange", "purple"], bins=())
spec("stack-06", "stacking", ["red", "green", "blue", "yellow"], bins=())
spec("stack-07", "stacking", ["red", "green", "blue", "yellow"], bins=(), stacks=((0, 1), (2, 3)))
spec("stack-08", "stacking", ["red", "red", "blue", "blue"], bins=())
spec("stack-09", "stacking", ["red", "green", "blue", "red", "green", "blue"], bins=())
spec("stack-10", "stacking", ["red", "green", "blue"], bins=("left",))
spec("stack-11", "stacking", ["white", "black", "white"], bins=())
spec("stack-12", "stacking", ["red", "green", "blue", "yellow"], bins=(), stacks=((3, 2, 1),))
spec("stack-13", "stacking", ["green", "blue"], bins=(), stacks=((0, 1),))
spec("stack-14", "stacking", ["red", "green", "blue"], bins=(), arriving=(2,))
spec("stack-15", "stacking", ["orange", "blue", "orange"], bins=(), stacks=((1, 0),))
spec("stack-16", "stacking", ["red", "green", "blue", "red"], bins=("right",), stacks=((0, 2),))
spec("stack-17", "stacking", ["purple", "yellow", "green", "purple", "yellow"], bins=())
spec("stack-18", "stacking", ["red", "green", "blue", "green"], bins=(), scheme="numbered")
spec("stack-19", "stacking", ["red", "blue", "yellow"], bins=(), stacks=((1, 2),), centre=(0,))
spec("stack-20", "stacking", ["red", "green", "blue", "yellow", "red"], bins=(), stacks=((0, 1, 2),))
spec("stack-21", "stacking", ["black", "red", "white"], bins=("left",), stacks=((0, 1),))
spec("stack-22", "stacking", ["blue", "blue", "green"], bins=())
spec("stack-23", "stacking", ["red", "green", "blue", "yellow"], bins=(), arriving=(3,))
spec("stack-24", "stacking", ["orange", "green", "blue", "orange", "green", "blue"], bins=(), stacks=((0, 1), (3, 4)))
spec("stack-25", "stacking", ["red", "yellow", "blue"], bins=(), scheme="word")
spec("stack-26", "stacking", ["yellow", "red"], bins=("left",))
spec("stack-27", "stacking", ["red", "green", "blue", "green"], bins=(), stacks=((1, 3),))
spec("stack-28", "stacking", ["purple", "orange", "green"], bins=(), stacks=((0, 1, 2),), centre=(0,))


def ids_for(colours, scheme):
    counts, out = {}, []
    for i, c in enumerate(colours):
        counts[c] = counts.get(c, 0) + 1
        if scheme == "letter":
            out.append(f"{LETTER[c]}{counts[c]}")
        elif scheme == "numbered":
            out.append(f"cube{i + 1}")
        else:
            out.append(f"{c}_{counts[c]}")
    return out


def build(s, rng):
    colours = s["colours"]
    ids = ids_for(colours, s["scheme"])
    n = len(colours)
    on = {}
    for stack in s["stacks"]:
        for below, above in zip(stack, stack[1:]):
            on[above] = below
    bases = [i for i in range(n) if i not in on and i not in s["in_bin"]]
    sides = {}
    order = list(bases)
    rng.shuffle(order)
    for k, i in enumerate(order):
        sides[i] = 1 if k % 2 == 0 else -1
    pos = {}
    placed = []
    for i in order:
        for _ in range(20000):
            if i in s["centre"]:
                x, y = rng.uniform(-0.22, -0.12), rng.uniform(-0.02, 0.02)
            else:
                x = rng.uniform(*X_RANGE)
                y = sides[i] * rng.uniform(*Y_ABS)
            if all(math.hypot(x - px, y - py) >= SPACING for px, py in placed):
                placed.append((x, y))
                pos[i] = [round(x, 3), round(y, 3), CUBE_SIZE / 2]
                break
        else:
            raise SystemExit(f"{s['id']}: cannot place cube {i}")
    bins = {side: f"{side}_bin" for side in s["bins"]}
    if len(bins) == 1 and s["id"].endswith(("12", "26", "16")):
        bins = {side: "bin" for side in s["bins"]}
    in_bin_slots = {}
    for i, side in s["in_bin"].items():
        bx, by, _ = BINS[side]
        k = in_bin_slots.get(side, 0)
        in_bin_slots[side] = k + 1
        dx, dy = [(-0.04, -0.04), (0.04, 0.04), (-0.04, 0.04), (0.04, -0.04)][k]
        pos[i] = [round(bx + dx, 3), round(by + dy, 3), 0.03]
    for above in sorted(on, key=lambda a: _depth(a, on)):
        below = on[above]
        bx, by, bz = pos[below]
        pos[above] = [bx, by, round(bz + CUBE_SIZE, 3)]
    objects = []
    for i in range(n):
        o = {"id": ids[i], "type": "cube", "color": colours[i], "position": pos[i]}
        if i in on:
            o["on"] = ids[on[i]]
        if i in s["in_bin"]:
            o["on"] = bins[s["in_bin"][i]]
        if i in s["arriving"]:
            o["arrives_at_ms"] = 3000 + 4000 * s["arriving"].index(i)
        objects.append(o)
    for side, bid in bins.items():
        b = {"id": bid, "type": "bin", "position": list(BINS[side])}
        if side in s["bin_colours"]:
            b["color"] = s["bin_colours"][side]
        objects.append(b)
    return {"id": s["id"], "objects": objects}


def _depth(i, on):
    d = 0
    while i in on:
        i = on[i]
        d += 1
    return d


def signature(world):
    """What makes worlds distinct: cube colours with their supports (by kind), bins, arrivals; not ids."""
    by_id = {o["id"]: o for o in world["objects"]}
    cubes = []
    for o in world["objects"]:
        if o["type"] != "cube":
            continue
        sup = o.get("on", "table")
        if sup != "table":
            sup = by_id[sup]["id"] if by_id[sup]["type"] == "bin" else "on-" + by_id[sup]["color"]
        cubes.append((o["color"], sup, "arrives" if "arrives_at_ms" in o else ""))
    bins = sorted((o["id"], o.get("color", "")) for o in world["objects"] if o["type"] == "bin")
    return json.dumps([sorted(cubes), bins])


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    seen = {}
    lines = ["# Corpus worlds", "", "Generated by `corpora/tools/make_worlds.py` (fixed seeds). "
             "Frame: meters, x away from the robot, y to the robot's left.", "",
             "| world | task | cubes (id colour side/support) | bins |", "|---|---|---|---|"]
    for k, s in enumerate(SPECS):
        rng = random.Random(1000 + k)
        data = build(s, rng)
        world = parse_world(data, s["id"])
        validate_geometry(world, s["id"])
        sig = signature(data)
        if sig in seen:
            raise SystemExit(f"{s['id']} is not distinct from {seen[sig]}")
        seen[sig] = s["id"]
        body = ",\n  ".join(json.dumps(o) for o in data["objects"])
        (OUT / f"{s['id']}.json").write_text(f'{{"id": "{data["id"]}", "objects": [\n  {body}\n]}}\n')
        desc = []
        for o in data["objects"]:
            if o["type"] != "cube":
                continue
            x, y = o["position"][:2]
            where = (f"on {o['on']}" if o.get("on") else ("left" if y >= 0 else "right")) + f" ({x:+.2f}, {y:+.2f})"
            if "arrives_at_ms" in o:
                where += f", arrives {o['arrives_at_ms']} ms"
            desc.append(f"{o['id']} {o['color']} {where}")
        bins = ", ".join(o["id"] + (f" ({o['color']})" if "color" in o else "") for o in data["objects"]
                         if o["type"] == "bin") or "none"
        lines.append(f"| {s['id']} | {s['task']} | {'; '.join(desc)} | {bins} |")
    (OUT / "INDEX.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {len(SPECS)} worlds to {OUT}")


if __name__ == "__main__":
    main()
