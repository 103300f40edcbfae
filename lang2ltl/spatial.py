"""What relation and region symbols mean in a world: one place for their semantics.

The grounder asks "does object ``o`` satisfy ``leftmost`` among these
candidates?" to build features; the task builder asks the same question to
resolve ``all(type=cube, rel=left)`` to cube ids. Both call :func:`satisfies`,
so a relation means the same thing to learning and to execution.
"""
from __future__ import annotations

from typing import Iterable, Sequence

from .symbols import Symbol
from .world import TABLE, World

#: How far apart sideways (m) cubes must be to make a row with a middle one: half a cube.
ROW_GAP = 0.02


def satisfies(world: World, obj_id: str, rel: Symbol, among: Sequence[str] | None = None) -> bool:
    """Whether ``obj_id`` satisfies relation or region ``rel``.

    ``among`` is the set the description ranges over (for superlatives such as
    ``leftmost`` and ``closest``); by default, all objects of the same type.
    """
    f = world.facts
    o = world.get(obj_id)
    if among is None:
        among = [x.id for x in world.objects if x.type == o.type and x.arrives_at_ms is None]
    among = [a for a in among if a in world]
    kind = rel.kind
    ref = rel.get("ref")
    ref_id = ref.id if isinstance(ref, Symbol) else None
    if kind in ("left", "right"):
        return f.side(obj_id) == kind
    if kind in ("front", "back"):
        x = o.position[0]
        centre = sum(world.get(a).position[0] for a in among) / max(1, len(among)) if among else 0.0
        return x > centre + 0.01 if kind == "front" else x < centre - 0.01
    if kind == "middle":
        if o.is_cube and f.below(obj_id) is not None and f.above(obj_id) is not None:
            return True  # the middle of a stack: a cube under one and on one
        # the middle one from left to right, when the row is clearly a row (half a cube apart)
        if f.middle(among) != obj_id:
            return False
        ys = sorted(world.get(a).position[1] for a in among)
        return all(b - a >= ROW_GAP for a, b in zip(ys, ys[1:]))
    if kind in ("leftmost", "rightmost"):
        return f.extreme(among, "left" if kind == "leftmost" else "right") == obj_id
    if kind == "top":
        return o.is_cube and f.below(obj_id) is not None and f.is_clear(obj_id)
    if kind == "bottom":
        return o.is_cube and f.below(obj_id) is None and not f.is_clear(obj_id)
    if ref_id is None:
        return False
    if ref_id == obj_id:
        return False
    if kind == "near":
        return ref_id != TABLE and f.is_near(obj_id, ref_id)
    if kind == "next_to":
        return ref_id != TABLE and (f.is_adjacent(obj_id, ref_id) or
                                    (world.get(ref_id).is_bin and f.distance(obj_id, ref_id) <= 0.2))
    if kind == "closest":
        return ref_id != TABLE and f.nearest(ref_id, [a for a in among if a != ref_id]) == obj_id
    if kind == "left_of":
        return ref_id != TABLE and f.is_left_of(obj_id, ref_id)
    if kind == "right_of":
        return ref_id != TABLE and f.is_right_of(obj_id, ref_id)
    if kind == "in_front_of":
        return ref_id != TABLE and f.is_in_front_of(obj_id, ref_id)
    if kind == "behind":
        return ref_id != TABLE and f.is_behind(obj_id, ref_id)
    if kind == "under":
        return o.is_cube and ref_id != TABLE and f.above(obj_id) == ref_id
    if kind == "in":
        return o.is_cube and f.bin_of(obj_id) == ref_id
    if kind == "on":
        if not o.is_cube:
            return False
        if ref_id == TABLE:
            return o.support == TABLE
        return o.support == ref_id
    return False


def select(world: World, rel: Symbol, among: Iterable[str]) -> list[str]:
    """The ids in ``among`` that satisfy ``rel`` (relative to ``among``)."""
    ids = list(among)
    return [i for i in ids if satisfies(world, i, rel, ids)]
