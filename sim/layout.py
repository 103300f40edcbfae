"""Where things go on the table: seeded random worlds, the ``place_on_table`` default rule, and export.

- :func:`random_world` samples a sorting or stacking world: cubes in the
  documented reachable region (:data:`sim.geometry.REACH`), at least
  :data:`MIN_SPACING` apart, on both sides of the table so both arms are needed,
  and bins at the fixed side positions :data:`BIN_POSITIONS`.
- :func:`default_table_position` is the CONTRACTS rule for ``place_on_table``
  without a position: the cube's starting position if it is free, otherwise the
  nearest free spot on a :data:`GRID` grid on the arm's side. It is pure Python
  (no MuJoCo), so the symbolic executor imports the same function.
- :func:`world_from_state` exports a running scene back to a world file.

All positions are in the CONTRACTS frame [m].
"""
from __future__ import annotations

import math
from typing import Iterable, Mapping, Sequence

import numpy as np

from lang2ltl.world import CUBE_SIZE, TABLE, World, WorldObject, parse_world

from .geometry import REACH, TABLE_HALF

#: Minimum centre distance between sampled cubes [m].
MIN_SPACING = 0.08
#: Grid pitch of the ``place_on_table`` default rule [m].
GRID = 0.06
#: Fixed bin floor centres for sorting worlds [m].
BIN_POSITIONS: dict[str, tuple[float, float, float]] = {"left_bin": (-0.10, 0.45, 0.0),
                                                          "right_bin": (-0.10, -0.45, 0.0)}
#: Where :func:`random_world` samples cubes on each side (inside the reachable region, clear of bins).
SAMPLE_X = (-0.20, 0.08)
SAMPLE_Y_ABS = (0.10, 0.32)

_COLOUR_IDS = {"red": "r", "green": "g", "blue": "b", "yellow": "y", "orange": "o", "purple": "p",
               "white": "w", "black": "k", "pink": "i", "brown": "n", "gray": "a"}


def sample_positions(rng: np.random.Generator, sides: Sequence[int]) -> list[tuple[float, float]]:
    """Table positions [m] for cubes on the given sides (+1 left, -1 right), in order, each
    uniform in the sampled region and at least :data:`MIN_SPACING` from the earlier ones."""
    positions: list[tuple[float, float]] = []
    for side in sides:
        for _ in range(10_000):
            x = float(rng.uniform(*SAMPLE_X))
            y = side * float(rng.uniform(*SAMPLE_Y_ABS))
            if all(math.hypot(x - px, y - py) >= MIN_SPACING for px, py in positions):
                positions.append((round(x, 4), round(y, 4)))
                break
        else:  # pragma: no cover - the region holds far more than the default counts
            raise ValueError(f"cannot place {len(sides)} cubes {MIN_SPACING} m apart")
    return positions


def cube_id(colour: str, k: int) -> str:
    """The id of the ``k``-th (from 1) cube of ``colour`` in generated worlds: ``r1``, ``b2``."""
    return f"{_COLOUR_IDS.get(colour, colour[0])}{k}"


def random_world(task: str, seed: int, n_cubes: int | None = None,
                 colours: Sequence[str] | None = None) -> World:
    """A seeded random world for ``task`` (``"sorting"`` or ``"stacking"``).

    Sorting: ``n_cubes`` (default 4) cubes of two colours (default red, blue),
    two of each when even, split across the two sides, and the two fixed bins.
    Stacking: ``n_cubes`` (default 3) cubes of distinct colours (red, green,
    blue), split across the two sides, and no bins.
    """
    rng = np.random.default_rng(seed)
    if task == "sorting":
        n = 4 if n_cubes is None else n_cubes
        cols = list(colours or ("red", "blue"))
        cube_colours = [cols[i % len(cols)] for i in range(n)]
    elif task == "stacking":
        n = 3 if n_cubes is None else n_cubes
        cols = list(colours or ("red", "green", "blue", "yellow", "orange"))
        cube_colours = [cols[i % len(cols)] for i in range(n)]
    else:
        raise ValueError(f"unknown task {task!r}; known: sorting, stacking")
    rng.shuffle(cube_colours)
    sides = [+1 if i % 2 == 0 else -1 for i in range(n)]
    rng.shuffle(sides)
    if n >= 2 and len(set(sides)) < 2:
        sides[-1] = -sides[0]
    positions = sample_positions(rng, sides)
    counts: dict[str, int] = {}
    objects = []
    for colour, (x, y) in zip(cube_colours, positions):
        counts[colour] = counts.get(colour, 0) + 1
        objects.append({"id": cube_id(colour, counts[colour]), "type": "cube",
                        "color": colour, "position": [x, y, CUBE_SIZE / 2]})
    if task == "sorting":
        for bid, pos in BIN_POSITIONS.items():
            objects.append({"id": bid, "type": "bin", "position": list(pos)})
    return parse_world({"id": f"{task}-{seed}", "objects": objects}, f"<random {task} {seed}>")


def _free(p: tuple[float, float], obstacles: Sequence[tuple[float, float]], bins: Sequence[WorldObject],
          clearance: float) -> bool:
    if any(math.hypot(p[0] - o[0], p[1] - o[1]) < clearance for o in obstacles):
        return False
    for b in bins:
        half = b.size / 2 + CUBE_SIZE / 2 + 0.01
        if abs(p[0] - b.position[0]) < half and abs(p[1] - b.position[1]) < half:
            return False
    return abs(p[0]) <= TABLE_HALF[0] - CUBE_SIZE and abs(p[1]) <= TABLE_HALF[1] - CUBE_SIZE


def default_table_position(world: World, cube: str, arm: str,
                           occupied: Iterable[tuple[float, float]] = (),
                           clearance: float = GRID) -> tuple[float, float, float]:
    """The CONTRACTS default spot for ``place_on_table`` of ``cube`` by ``arm`` [m].

    The cube's starting position (its ``position`` in the world, on the table) if
    no obstacle centre is within ``clearance`` of it, otherwise the nearest free
    point of the grid ``(i * GRID, j * GRID)`` that lies on the arm's side
    (``y > 0`` for left, ``y < 0`` for right), inside the arm's reachable region and
    the table, and outside every bin. Ties break toward smaller ``|x|`` then ``|y|``.

    Args:
        world: the world (bins and the cube's starting position come from it).
        cube: the cube being put down.
        arm: ``left`` or ``right``.
        occupied: (x, y) centres of other cubes on the table now (the cube itself excluded).
        clearance: minimum centre distance to an obstacle [m].
    Raises:
        ValueError: when no grid point is free (a full table).
    """
    obj = world.get(cube)
    start = (obj.position[0], obj.position[1])
    obstacles = list(occupied)
    bins = world.bins
    z = obj.size / 2
    region = REACH[arm]
    if _free(start, obstacles, bins, clearance) and region.contains((start[0], start[1], z)):
        return (start[0], start[1], z)
    side = 1 if arm == "left" else -1
    cands = []
    for i in range(int(region.x[0] / GRID) - 1, int(region.x[1] / GRID) + 2):
        for j in range(1, int(max(abs(region.y[0]), abs(region.y[1])) / GRID) + 2):
            p = (round(i * GRID, 6), round(side * j * GRID, 6))
            if not region.contains((p[0], p[1], z)):
                continue
            if _free(p, obstacles, bins, clearance):
                d = math.hypot(p[0] - start[0], p[1] - start[1])
                cands.append((round(d, 9), abs(p[0]), abs(p[1]), p))
    if not cands:
        raise ValueError(f"no free spot on the {arm} side of the table for '{cube}'")
    p = min(cands)[3]
    return (p[0], p[1], z)


def world_from_state(world: World, positions: Mapping[str, Sequence[float]], supports: Mapping[str, str],
                     name: str | None = None) -> World:
    """A world file for the current scene: cube positions [m] and supports from physics.

    Cubes that have not arrived keep their ``arrives_at_ms``; lost cubes are
    dropped (they are no longer on the table); held cubes get ``held_by``.
    """
    objects: list[WorldObject] = []
    for o in world.objects:
        if o.is_bin:
            objects.append(o)
            continue
        support = supports.get(o.id)
        if support is None:  # not arrived yet
            objects.append(o)
            continue
        if support == "lost":
            continue
        pos = tuple(round(float(v), 4) for v in positions[o.id])
        if support.startswith("held:"):
            objects.append(WorldObject(o.id, "cube", pos, o.color, o.size, TABLE, support.split(":", 1)[1]))  # type: ignore[arg-type]
        else:
            objects.append(WorldObject(o.id, "cube", pos, o.color, o.size, support))  # type: ignore[arg-type]
    out = World(tuple(objects), name or world.name)
    return parse_world(out.to_json(), "<exported scene>")


__all__ = ["random_world", "sample_positions", "cube_id", "default_table_position", "world_from_state",
           "BIN_POSITIONS", "GRID", "MIN_SPACING"]
