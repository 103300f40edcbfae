"""Built-in demonstrations for ``lang2ltl run``: the default world and monologue, and seeded task worlds.

* :func:`default_demo` is what ``lang2ltl run`` (and ``make run``) does with no
  arguments: a fixed sorting world (two red cubes on the robot's left, two blue
  ones on its right, a bin on each side) and :data:`MONOLOGUES` ``["sorting"]``.
* :func:`task_world` is the seeded random world of ``--task sorting|stacking``. It
  contains the colours the monologue names, and it is *feasible* for the reach
  of the arms (``sim/README.md``, "Reachable region"): each arm reaches only its
  own side of the table and a thin centre strip, and cubes are never handed
  over, so every cube is sampled where one arm reaches both it and its
  destination. Sorting: each colour is sampled on the side of the bin the
  monologue sends it to (:data:`SORT_SIDES`; further colours alternate sides).
  Stacking: every cube on one side (chosen by the seed), so one arm builds the
  tower.

Positions are in the CONTRACTS frame [m]; sampling uses the region and spacing
of :func:`sim.layout.random_world`.
"""
from __future__ import annotations

import re
from typing import Sequence

from .world import COLOURS, CUBE_SIZE, World, parse_world

#: The built-in monologue of each task: short, and grounded correctly by the shipped model.
MONOLOGUES: dict[str, str] = {
    "sorting": "Put the red cubes in the left bin. Put the blue ones in the right bin.",
    "stacking": "Put the blue cube on the red one. Then put the green cube on the blue one.",
}
#: Colours each built-in monologue names, with how many cubes of each the task world gets.
COLOUR_COUNTS: dict[str, dict[str, int]] = {
    "sorting": {"red": 2, "blue": 2},
    "stacking": {"red": 1, "blue": 1, "green": 1},
}
#: The side (+1 left, -1 right) a sorting world puts each colour on: that of its bin in the monologue.
SORT_SIDES: dict[str, int] = {"red": +1, "blue": -1}
#: The fixed world of the no-argument default: reds on the left, blues on the right.
DEFAULT_WORLD = {"id": "default-sorting", "objects": [
    {"id": "r1", "type": "cube", "color": "red", "position": [-0.04, 0.18, 0.02]},
    {"id": "r2", "type": "cube", "color": "red", "position": [-0.14, 0.26, 0.02]},
    {"id": "b1", "type": "cube", "color": "blue", "position": [-0.04, -0.18, 0.02]},
    {"id": "b2", "type": "cube", "color": "blue", "position": [-0.14, -0.26, 0.02]},
    {"id": "left_bin", "type": "bin", "position": [-0.10, 0.45, 0.0]},
    {"id": "right_bin", "type": "bin", "position": [-0.10, -0.45, 0.0]},
]}
TASKS = tuple(MONOLOGUES)


def default_demo() -> tuple[World, str]:
    """The no-argument run: the fixed sorting world and the sorting monologue."""
    return parse_world(DEFAULT_WORLD, "<built-in sorting world>"), MONOLOGUES["sorting"]


def colours_named(text: str) -> list[str]:
    """Colour words of the vocabulary in ``text``, in order of first mention ("grey" is gray)."""
    words = re.findall(r"[a-z]+", text.lower().replace("grey", "gray"))
    return list(dict.fromkeys(w for w in words if w in COLOURS))


def task_world(task: str, seed: int, text: str | None = None) -> World:
    """A seeded random ``task`` world holding the colours ``text`` names (default: the built-in monologue's).

    Sorting worlds get two cubes of each named colour and the two fixed bins;
    stacking worlds one cube of each named colour, all on one side.
    """
    import numpy as np

    from sim.layout import BIN_POSITIONS, cube_id, sample_positions
    if task not in MONOLOGUES:
        raise ValueError(f"unknown task {task!r}; known: {', '.join(TASKS)}")
    counts = dict(COLOUR_COUNTS[task])
    if text is not None:
        named = colours_named(text) or list(counts)
        per = 2 if task == "sorting" else 1
        counts = {c: counts.get(c, per) for c in named}
        if sum(counts.values()) < 2:
            counts[named[0]] = 2
    rng = np.random.default_rng(seed)
    if task == "sorting":
        sides, k = {}, 0
        for c in counts:
            if c in SORT_SIDES:
                sides[c] = SORT_SIDES[c]
            else:
                sides[c] = +1 if k % 2 == 0 else -1
                k += 1
        plan = [(c, sides[c]) for c in counts for _ in range(counts[c])]
    else:
        side = +1 if rng.random() < 0.5 else -1
        plan = [(c, side) for c in counts for _ in range(counts[c])]
    positions = sample_positions(rng, [side for _, side in plan])
    objects = []
    seen: dict[str, int] = {}
    for (colour, _), (x, y) in zip(plan, positions):
        seen[colour] = seen.get(colour, 0) + 1
        objects.append({"id": cube_id(colour, seen[colour]), "type": "cube",
                        "color": colour, "position": [x, y, CUBE_SIZE / 2]})
    if task == "sorting":
        objects += [{"id": b, "type": "bin", "position": list(p)} for b, p in BIN_POSITIONS.items()]
    return parse_world({"id": f"{task}-{seed}", "objects": objects}, f"<random {task} world, seed {seed}>")


def describe_world(world: World) -> str:
    """One line: ``4 cubes (2 red, 2 blue), 2 bins``."""
    counts: dict[str, int] = {}
    for c in world.cubes:
        counts[c.color or "?"] = counts.get(c.color or "?", 0) + 1
    cubes = ", ".join(f"{n} {c}" for c, n in counts.items())
    bins = len(world.bins)
    arriving = len(world.arriving_cubes)
    return (f"{len(world.cubes)} cube{'s' if len(world.cubes) != 1 else ''} ({cubes})"
            + (f", {arriving} arriving later" if arriving else "")
            + (f", {bins} bin{'s' if bins != 1 else ''}" if bins else ""))


__all__: Sequence[str] = ("MONOLOGUES", "TASKS", "default_demo", "task_world", "colours_named", "describe_world")
