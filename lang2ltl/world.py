"""The world in front of the robot: loading, schema validation, colours and spatial facts.

This is the project's one world module (see README, "World file"). Every stage
imports it: the grounder reads spatial facts from it, the compiler reads initial
supports, the simulator builds its scene from it.

Frame: meters, origin at the centre of the table top; x points away from the
robot (front), y to the robot's left, z up. "Left" and "right" are the robot's.

Only *schema* validation lives here (types, unique ids, references, support
cycles). *Geometric* validation (reach, resting contact, overlaps) needs the
robot and lives in ``sim``.
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from .errors import BadInput
from .io import load_json_file

#: Default cube edge length [m].
CUBE_SIZE = 0.04
#: Default outer width of a (square) bin [m]; a bin's position is the centre of its floor.
BIN_SIZE = 0.18
#: Height of a bin's walls above its floor [m].
BIN_WALL_HEIGHT = 0.06

#: The colour vocabulary and the RGB values the simulator paints with (0..1).
COLOURS: dict[str, tuple[float, float, float]] = {
    "red": (0.82, 0.10, 0.10),
    "green": (0.10, 0.62, 0.18),
    "blue": (0.10, 0.28, 0.85),
    "yellow": (0.95, 0.85, 0.10),
    "orange": (0.96, 0.52, 0.06),
    "purple": (0.52, 0.16, 0.66),
    "white": (0.94, 0.94, 0.94),
    "black": (0.08, 0.08, 0.08),
    "pink": (0.96, 0.55, 0.72),
    "brown": (0.48, 0.30, 0.14),
    "gray": (0.50, 0.50, 0.50),
}

TYPES = ("cube", "bin")
ARMS = ("left", "right")
TABLE = "table"

#: Two table-top cubes are adjacent when their centres are at most this far apart [m].
ADJACENT_DISTANCE = 0.10
#: "Near" means centres at most this far apart [m].
NEAR_DISTANCE = 0.15
#: Positions closer than this along an axis are not ordered by it [m].
ORDER_TOLERANCE = 0.01

_OBJECT_KEYS = {"id", "type", "color", "position", "size", "on", "held_by", "arrives_at_ms"}
_WORLD_KEYS = {"objects", "id", "name", "description"}


# --------------------------------------------------------------------------- errors
class WorldError(BadInput):
    """A world file that breaks the schema. The message names the file and the object."""


class SchemaError(WorldError):
    """A missing, mistyped or unknown field."""


class UnknownObject(WorldError):
    """A reference to an id (or a description) that the world does not have."""

    def __init__(self, name: str, known: Sequence[str] = (), where: str = ""):
        self.name = name
        self.known = list(known)
        hint = ""
        close = difflib.get_close_matches(name, self.known, n=1)
        if close:
            hint = f"; did you mean '{close[0]}'?"
        elif self.known:
            hint = f" (known: {', '.join(self.known[:12])}{', ...' if len(self.known) > 12 else ''})"
        prefix = f"{where}: " if where else ""
        super().__init__(f"{prefix}unknown object '{name}'{hint}")


class DuplicateId(WorldError):
    """Two objects share one id."""


class BadSupport(WorldError):
    """An impossible ``on`` / ``held_by``: a cycle, a cube on a bin's cube twice, a held support."""


class UnknownColour(WorldError):
    """A colour outside the vocabulary."""


# --------------------------------------------------------------------------- values
@dataclass(frozen=True)
class WorldObject:
    """One cube or bin. ``position`` is a cube's centre or a bin's floor centre [m]."""

    id: str
    type: str
    position: tuple[float, float, float]
    color: str | None = None
    size: float = CUBE_SIZE
    on: str = TABLE
    held_by: str | None = None
    arrives_at_ms: float | None = None

    @property
    def is_cube(self) -> bool:
        return self.type == "cube"

    @property
    def is_bin(self) -> bool:
        return self.type == "bin"

    @property
    def support(self) -> str:
        """The initial support in final-state notation: ``table``, an id, or ``held:<arm>``."""
        return f"held:{self.held_by}" if self.held_by else self.on

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"id": self.id, "type": self.type}
        if self.color is not None:
            out["color"] = self.color
        out["position"] = [round(v, 6) for v in self.position]
        default_size = CUBE_SIZE if self.is_cube else BIN_SIZE
        if not math.isclose(self.size, default_size):
            out["size"] = self.size
        if self.on != TABLE and self.is_cube:
            out["on"] = self.on
        if self.held_by:
            out["held_by"] = self.held_by
        if self.arrives_at_ms is not None:
            out["arrives_at_ms"] = self.arrives_at_ms
        return out


@dataclass(frozen=True)
class World:
    """A validated world: an ordered tuple of objects, looked up by id."""

    objects: tuple[WorldObject, ...]
    name: str | None = None
    _index: dict[str, WorldObject] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_index", {o.id: o for o in self.objects})

    # lookups -------------------------------------------------------------
    def __contains__(self, obj_id: object) -> bool:
        return obj_id in self._index

    def get(self, obj_id: str) -> WorldObject:
        try:
            return self._index[obj_id]
        except KeyError:
            raise UnknownObject(obj_id, known=self.ids) from None

    @property
    def ids(self) -> list[str]:
        return [o.id for o in self.objects]

    @property
    def cubes(self) -> list[WorldObject]:
        """Every cube that may ever exist, including those that arrive later."""
        return [o for o in self.objects if o.is_cube]

    @property
    def present_cubes(self) -> list[WorldObject]:
        """Cubes on the scene at the start (no ``arrives_at_ms``)."""
        return [o for o in self.objects if o.is_cube and o.arrives_at_ms is None]

    @property
    def arriving_cubes(self) -> list[WorldObject]:
        """Cubes that arrive during the episode, in order of arrival time."""
        return sorted((o for o in self.objects if o.is_cube and o.arrives_at_ms is not None),
                      key=lambda o: (o.arrives_at_ms, o.id))

    @property
    def bins(self) -> list[WorldObject]:
        return [o for o in self.objects if o.is_bin]

    @property
    def colours(self) -> list[str]:
        """Colours of the cubes, in first-appearance order."""
        seen: dict[str, None] = {}
        for o in self.cubes:
            if o.color:
                seen.setdefault(o.color, None)
        return list(seen)

    def initial_state(self) -> dict[str, str]:
        """The starting supports of present cubes, in final-state notation."""
        return {o.id: o.support for o in self.present_cubes}

    # serialization ---------------------------------------------------------
    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if self.name:
            out["id"] = self.name
        out["objects"] = [o.to_json() for o in self.objects]
        return out

    @classmethod
    def from_json(cls, data: Any, source: str = "<world>") -> "World":
        return parse_world(data, source)

    def replace_objects(self, objects: Iterable[WorldObject]) -> "World":
        """A new world with ``objects`` (validated again)."""
        world = World(tuple(objects), self.name)
        validate_world(world, "<world>")
        return world

    # spatial facts --------------------------------------------------------
    @cached_property
    def facts(self) -> "SpatialFacts":
        return SpatialFacts(self)


def load_world(path: str | Path) -> World:
    """Load and schema-validate a world file; errors name the file and the object."""
    data = load_json_file(path, what="world file")
    return parse_world(data, str(path))


def parse_world(data: Any, source: str = "<world>") -> World:
    """Build a :class:`World` from its JSON form and validate its schema."""
    if not isinstance(data, dict):
        raise SchemaError(f"{source}: a world is a JSON object with an 'objects' list")
    unknown = set(data) - _WORLD_KEYS
    if unknown:
        key = sorted(unknown)[0]
        raise SchemaError(f"{source}: unknown top-level key '{key}'{_suggest(key, _WORLD_KEYS)}")
    objs = data.get("objects")
    if not isinstance(objs, list) or not objs:
        raise SchemaError(f"{source}: 'objects' must be a non-empty list")
    name = data.get("id", data.get("name"))
    if name is not None and not isinstance(name, str):
        raise SchemaError(f"{source}: world 'id' must be a string")
    world = World(tuple(_parse_object(o, i, source) for i, o in enumerate(objs)), name)
    validate_world(world, source)
    return world


def _suggest(word: str, options: Iterable[str]) -> str:
    close = difflib.get_close_matches(word, sorted(options), n=1)
    return f"; did you mean '{close[0]}'?" if close else ""


def _parse_object(raw: Any, index: int, source: str) -> WorldObject:
    where = f"{source}: objects[{index}]"
    if not isinstance(raw, dict):
        raise SchemaError(f"{where}: each object is a JSON object")
    oid = raw.get("id")
    if not isinstance(oid, str) or not oid.strip():
        raise SchemaError(f"{where}: 'id' must be a non-empty string")
    if oid in (TABLE,) or oid.startswith("held:") or oid == "lost":
        raise SchemaError(f"{where}: id '{oid}' is reserved")
    where = f"{where} ('{oid}')"
    unknown = set(raw) - _OBJECT_KEYS
    if unknown:
        key = sorted(unknown)[0]
        raise SchemaError(f"{where}: unknown field '{key}'{_suggest(key, _OBJECT_KEYS)}")
    otype = raw.get("type")
    if otype not in TYPES:
        raise SchemaError(f"{where}: 'type' must be one of {', '.join(TYPES)}, not {otype!r}"
                          f"{_suggest(str(otype), TYPES)}")
    pos = raw.get("position")
    if (not isinstance(pos, list) or len(pos) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in pos)):
        raise SchemaError(f"{where}: 'position' must be three finite numbers [x, y, z] in meters")
    color = raw.get("color")
    if color is not None:
        if not isinstance(color, str) or color not in COLOURS:
            raise UnknownColour(f"{where}: unknown colour {color!r}{_suggest(str(color), COLOURS)}"
                                f" (known: {', '.join(COLOURS)})")
    elif otype == "cube":
        raise SchemaError(f"{where}: a cube needs a 'color'")
    default_size = CUBE_SIZE if otype == "cube" else BIN_SIZE
    size = raw.get("size", default_size)
    if not isinstance(size, (int, float)) or isinstance(size, bool) or not (0 < size < 2):
        raise SchemaError(f"{where}: 'size' must be a positive length in meters")
    on = raw.get("on", TABLE)
    if not isinstance(on, str) or not on:
        raise SchemaError(f"{where}: 'on' must be 'table' or an object id")
    held_by = raw.get("held_by")
    if held_by is not None and held_by not in ARMS:
        raise SchemaError(f"{where}: 'held_by' must be 'left' or 'right', not {held_by!r}")
    arrives = raw.get("arrives_at_ms")
    if arrives is not None and (not isinstance(arrives, (int, float)) or isinstance(arrives, bool)
                                or not math.isfinite(arrives) or arrives < 0):
        raise SchemaError(f"{where}: 'arrives_at_ms' must be a non-negative time in ms")
    if otype == "bin":
        for key in ("on", "held_by", "arrives_at_ms"):
            if key in raw:
                raise SchemaError(f"{where}: a bin cannot have '{key}'")
    return WorldObject(oid, otype, (float(pos[0]), float(pos[1]), float(pos[2])), color,
                       float(size), on, held_by, None if arrives is None else float(arrives))


def validate_world(world: World, source: str = "<world>") -> None:
    """Schema checks: unique ids, supports that exist, no cycles, one cube per cube, one per arm."""
    seen: set[str] = set()
    for o in world.objects:
        if o.id in seen:
            raise DuplicateId(f"{source}: duplicate id '{o.id}'")
        seen.add(o.id)
    holders: dict[str, str] = {}
    on_top: dict[str, str] = {}
    for o in world.cubes:
        where = f"{source}: '{o.id}'"
        if o.held_by:
            if o.on != TABLE:
                raise BadSupport(f"{where}: a held cube cannot also be on '{o.on}'")
            if o.held_by in holders:
                raise BadSupport(f"{where}: the {o.held_by} arm already holds '{holders[o.held_by]}'")
            if o.arrives_at_ms is not None:
                raise BadSupport(f"{where}: an arriving cube cannot start in a gripper")
            holders[o.held_by] = o.id
        if o.on == TABLE:
            continue
        if o.on == o.id:
            raise BadSupport(f"{where}: a cube cannot be on itself")
        if o.on not in world:
            raise UnknownObject(o.on, known=[TABLE] + world.ids, where=f"{where}: 'on'")
        support = world.get(o.on)
        if o.arrives_at_ms is not None:
            raise BadSupport(f"{where}: an arriving cube arrives on the table, not on '{o.on}'")
        if support.is_cube:
            if support.held_by:
                raise BadSupport(f"{where}: cannot rest on '{support.id}', which is held")
            if support.arrives_at_ms is not None:
                raise BadSupport(f"{where}: cannot rest on '{support.id}', which has not arrived")
            if support.id in on_top:
                raise BadSupport(f"{where}: '{support.id}' already carries '{on_top[support.id]}'")
            on_top[support.id] = o.id
    for o in world.cubes:  # cycles: follow supports
        chain = [o.id]
        cur = o
        while cur.is_cube and cur.on != TABLE:
            nxt = world.get(cur.on)
            if nxt.id in chain:
                cycle = " -> ".join(chain[chain.index(nxt.id):] + [nxt.id])
                raise BadSupport(f"{source}: support cycle {cycle}")
            chain.append(nxt.id)
            cur = nxt


# --------------------------------------------------------------------------- reach
def arm_reaches(arm: str, position: Sequence[float]) -> bool:
    """Whether ``arm`` can pick or place a cube centred at ``position`` (x, y, z).

    The reachable region is the simulator's measured one (``sim.geometry.REACH``,
    documented in the README): each arm reaches its own side of the table and a
    few centimetres across the centre line.
    """
    from sim.geometry import REACH  # pure geometry, no MuJoCo
    p = (position[0], position[1], position[2] if len(position) > 2 else CUBE_SIZE / 2)
    return REACH[arm].contains(p)


# --------------------------------------------------------------------------- spatial facts
_AXES = {"x": 0, "y": 1, "z": 2}
#: Direction words mapped to (axis, sign): the extreme in that direction maximizes sign * coordinate.
DIRECTIONS: dict[str, tuple[str, int]] = {
    "left": ("y", +1), "right": ("y", -1),
    "front": ("x", +1), "back": ("x", -1),
    "top": ("z", +1), "bottom": ("z", -1),
}


class SpatialFacts:
    """Facts the grounder needs, computed from positions and supports of one world.

    Plain functions of the world, cached per world. Ids passed in ``among`` are
    compared only with each other ("the leftmost red cube" ranks red cubes).
    """

    def __init__(self, world: World):
        self.world = world
        self._above: dict[str, str] = {}
        for o in world.cubes:
            if o.on != TABLE and o.arrives_at_ms is None and world.get(o.on).is_cube:
                self._above[o.on] = o.id

    def pos(self, obj_id: str) -> tuple[float, float, float]:
        return self.world.get(obj_id).position

    # sides and order ------------------------------------------------------
    def side(self, obj_id: str) -> str:
        """``left`` when the object is on the robot's left half of the table (y >= 0)."""
        return "left" if self.pos(obj_id)[1] >= 0 else "right"

    def order(self, among: Iterable[str], direction: str) -> list[str]:
        """Ids sorted from most to least extreme in ``direction`` (``left``, ``front``, ...)."""
        axis, sign = DIRECTIONS[direction]
        k = _AXES[axis]
        return sorted(among, key=lambda i: (-sign * self.pos(i)[k], i))

    def rank(self, obj_id: str, among: Iterable[str], direction: str) -> int:
        """0 for the most extreme in ``direction`` among ``among``; ties share the lower rank."""
        axis, sign = DIRECTIONS[direction]
        k = _AXES[axis]
        mine = sign * self.pos(obj_id)[k]
        return sum(1 for i in among if i != obj_id and sign * self.pos(i)[k] > mine + ORDER_TOLERANCE)

    def extreme(self, among: Iterable[str], direction: str) -> str | None:
        """The leftmost / rightmost / frontmost ... id, or None when it is not unique or ``among`` is empty."""
        ids = list(among)
        if not ids:
            return None
        ranked = self.order(ids, direction)
        if len(ranked) > 1:
            axis, sign = DIRECTIONS[direction]
            k = _AXES[axis]
            if abs(self.pos(ranked[0])[k] - self.pos(ranked[1])[k]) <= ORDER_TOLERANCE:
                return None
        return ranked[0]

    def middle(self, among: Iterable[str], axis: str = "y") -> str | None:
        """The id in the middle along ``axis`` (odd counts of 3 or more), else None."""
        ids = list(among)
        if len(ids) < 3 or len(ids) % 2 == 0:
            return None
        k = _AXES[axis]
        ranked = sorted(ids, key=lambda i: (self.pos(i)[k], i))
        return ranked[len(ranked) // 2]

    def is_left_of(self, a: str, b: str) -> bool:
        return self.pos(a)[1] > self.pos(b)[1] + ORDER_TOLERANCE

    def is_right_of(self, a: str, b: str) -> bool:
        return self.is_left_of(b, a)

    def is_in_front_of(self, a: str, b: str) -> bool:
        return self.pos(a)[0] > self.pos(b)[0] + ORDER_TOLERANCE

    def is_behind(self, a: str, b: str) -> bool:
        return self.is_in_front_of(b, a)

    # distance -------------------------------------------------------------
    def distance(self, a: str, b: str) -> float:
        """Horizontal (x-y) distance between centres [m]."""
        pa, pb = self.pos(a), self.pos(b)
        return math.hypot(pa[0] - pb[0], pa[1] - pb[1])

    def nearest(self, to: str, among: Iterable[str]) -> str | None:
        """The id in ``among`` (other than ``to``) closest to ``to``; None if there is none."""
        cands = [i for i in among if i != to]
        if not cands:
            return None
        return min(cands, key=lambda i: (self.distance(to, i), i))

    def is_near(self, a: str, b: str) -> bool:
        return a != b and self.distance(a, b) <= NEAR_DISTANCE

    def is_adjacent(self, a: str, b: str) -> bool:
        """Two table-top cubes side by side (centres within :data:`ADJACENT_DISTANCE`)."""
        if a == b:
            return False
        oa, ob = self.world.get(a), self.world.get(b)
        if not (oa.is_cube and ob.is_cube) or oa.support != TABLE or ob.support != TABLE:
            return False
        return self.distance(a, b) <= ADJACENT_DISTANCE

    # stacks and bins ------------------------------------------------------
    def below(self, cube: str) -> str | None:
        """The cube directly under ``cube``, if it rests on a cube."""
        o = self.world.get(cube)
        return o.on if o.on != TABLE and self.world.get(o.on).is_cube and not o.held_by else None

    def above(self, cube: str) -> str | None:
        """The cube directly on ``cube``, if any."""
        return self._above.get(cube)

    def is_clear(self, cube: str) -> bool:
        return self.above(cube) is None

    def stack(self, cube: str) -> list[str]:
        """The whole stack containing ``cube``, bottom first."""
        bottom = cube
        while (b := self.below(bottom)) is not None:
            bottom = b
        out = [bottom]
        while (a := self.above(out[-1])) is not None:
            out.append(a)
        return out

    def top_of_stack(self, cube: str) -> str:
        return self.stack(cube)[-1]

    def bottom_of_stack(self, cube: str) -> str:
        return self.stack(cube)[0]

    def bin_of(self, cube: str) -> str | None:
        """The bin a cube is in, following supports down (a cube on a cube in a bin is in it)."""
        o = self.world.get(cube)
        while o.is_cube:
            if o.held_by or o.on == TABLE:
                return None
            o = self.world.get(o.on)
        return o.id

    def contents(self, bin_id: str) -> list[str]:
        """Cubes inside ``bin_id`` at the start."""
        return [c.id for c in self.world.present_cubes if self.bin_of(c.id) == bin_id]


def describe_support(support: str | None, world: World) -> str:
    """A support (final-state value) in words for messages: "in left_bin", "on r1", "on the table"."""
    if support is None:
        return "nothing"
    if support == TABLE:
        return "on the table"
    if support == "lost" or support.startswith("held:"):
        return support
    if support in world and world.get(support).is_bin:
        return f"in {support}"
    return f"on {support}"


def final_state_problems(world: World, state: Mapping[str, str]) -> list[str]:
    """Why ``state`` is not a final-state mapping of ``world`` (empty when it is).

    A final state maps every cube to a bin id, a cube id, ``table``,
    ``held:left``/``held:right`` or ``lost``.
    """
    problems = []
    cube_ids = {c.id for c in world.cubes}
    for cid, support in state.items():
        if cid not in cube_ids:
            problems.append(f"'{cid}' is not a cube of the world")
        elif not isinstance(support, str):
            problems.append(f"'{cid}': support must be a string")
        elif support in (TABLE, "lost", "held:left", "held:right"):
            continue
        elif support not in world or support == cid:
            problems.append(f"'{cid}': unknown support '{support}'")
    return problems
