"""Geometric validation of worlds: reach, resting contact and overlaps, before anything moves.

A world that passes :mod:`lang2ltl.world`'s schema checks can still be
impossible for the robot: a cube out of reach, two cubes in one place, a cube
floating above its support. :func:`validate_geometry` finds these and raises a
named :class:`GeometryError` (a :class:`lang2ltl.errors.BadInput`, exit code 2)
whose one-line message names the object and the numbers.

Reachable region (CONTRACTS frame, meters; documented in ``sim/README.md``).
Measured with the collision-checked IK of :mod:`sim.ik` (top-down grasp and the
pose 10 cm above it, the other arm at its nominal posture), then shrunk by a
margin. For the *left* arm it is the set of cube centres with

- ``-0.25 <= x <= 0.10`` and ``0 <= z <= 0.22``,
- ``y_in(x) <= y <= 0.55``, where ``y_in(x) = -0.04`` for ``x <= -0.08`` and rises
  linearly to ``+0.08`` at ``x = 0.10`` (the arm reaches less far across the
  centre line the farther forward it goes).

The right arm's region is the mirror image (``y -> -y``). Both arms reach the
centre strip ``|y| <= 0.04`` for ``x <= -0.08`` (narrowing to nothing at
``x = -0.02``): that is where cubes change hands and towers are built.

A cube must lie in the region of at least one arm; a bin's whole inner floor
must lie in the region of at least one arm. :mod:`sim.layout` samples from
inside the regions, and :mod:`sim.skills` reports ``unreachable`` for an arm
asked to go outside its own.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

from lang2ltl.errors import BadInput
from lang2ltl.world import ARMS, TABLE, World, WorldObject

#: Table-top half extents (x, y) in the CONTRACTS frame [m]; the scene builds its table from them.
TABLE_HALF = (0.40, 0.65)
#: A resting cube's centre may be this far from where its support puts it, in z [m].
REST_TOLERANCE = 0.006
#: Two cubes closer than this fraction of their mean size, centre to centre, overlap.
OVERLAP_FRACTION = 0.98
#: Thickness of a bin's floor and walls [m]. A cube resting in a bin has its centre at
#: ``bin.z + BIN_FLOOR_THICKNESS + size / 2``.
BIN_FLOOR_THICKNESS = 0.01
#: Highest cube centre the arms are asked to reach [m].
MAX_REACH_Z = 0.22


@dataclass(frozen=True)
class ReachRegion:
    """One arm's reachable cube centres (see the module docstring); CONTRACTS frame [m].

    ``side`` is +1 for the left arm and -1 for the right; ``u = side * y`` is the
    distance toward the arm's own side.
    """

    side: int
    x: tuple[float, float] = (-0.25, 0.10)
    z: tuple[float, float] = (0.0, MAX_REACH_Z)
    u_outer: float = 0.55
    u_inner_back: float = -0.04
    kink_x: float = -0.08
    u_inner_front: float = 0.08

    def inner(self, x: float) -> float:
        """Smallest ``u = side * y`` reached at depth ``x`` [m]."""
        if x <= self.kink_x:
            return self.u_inner_back
        t = (x - self.kink_x) / (self.x[1] - self.kink_x)
        return self.u_inner_back + t * (self.u_inner_front - self.u_inner_back)

    @property
    def y(self) -> tuple[float, float]:
        """The widest y interval of the region [m]."""
        lo, hi = self.u_inner_back, self.u_outer
        return (lo, hi) if self.side > 0 else (-hi, -lo)

    def contains(self, p: tuple[float, float, float] | list[float] | Any, margin: float = 0.0) -> bool:
        """True when ``p`` lies in the region grown by ``margin`` [m]."""
        x, y, z = float(p[0]), float(p[1]), float(p[2])
        u = self.side * y
        return (self.x[0] - margin <= x <= self.x[1] + margin and self.z[0] - margin <= z <= self.z[1] + margin
                and self.inner(min(max(x, self.x[0]), self.x[1])) - margin <= u <= self.u_outer + margin)

    def describe(self) -> str:
        arm = "left" if self.side > 0 else "right"
        s = "" if self.side > 0 else "-"
        return (f"{arm} arm x {self.x[0]:+.2f}..{self.x[1]:+.2f}, {s}y from {self.u_inner_back:+.2f} "
                f"(rising to {self.u_inner_front:+.2f} at the front) to {self.u_outer:+.2f}")


#: The documented reachable region of each arm (cube centres for top-down grasps).
REACH: dict[str, ReachRegion] = {"left": ReachRegion(+1), "right": ReachRegion(-1)}


class GeometryError(BadInput):
    """A world the robot cannot physically start from (exit code 2)."""


class OutOfReach(GeometryError):
    """A cube or bin outside every arm's reachable region."""


class OffTable(GeometryError):
    """An object outside the table top."""


class Overlap(GeometryError):
    """Two objects that occupy the same space."""


class NotResting(GeometryError):
    """A cube whose height does not match its support (floating or sunk)."""


def arms_reaching(p: tuple[float, float, float] | list[float], margin: float = 0.0) -> list[str]:
    """The arms whose reachable region holds the point ``p`` (CONTRACTS frame [m])."""
    return [arm for arm in ARMS if REACH[arm].contains(p, margin)]


def can_reach(arm: str, p: tuple[float, float, float] | list[float], margin: float = 0.0) -> bool:
    """True when ``arm``'s reachable region holds ``p``."""
    return REACH[arm].contains(p, margin)


def bin_reachable_by(b: WorldObject) -> list[str]:
    """Arms that reach the whole inner floor of bin ``b`` (at the height of a cube in it)."""
    half = b.size / 2 - BIN_FLOOR_THICKNESS - 0.02
    z = b.position[2] + BIN_FLOOR_THICKNESS + 0.02
    out = []
    for arm in ARMS:
        corners = [(b.position[0] + sx * half, b.position[1] + sy * half, z) for sx in (-1, 1) for sy in (-1, 1)]
        if all(REACH[arm].contains(c) for c in corners):
            out.append(arm)
    return out


def resting_z(world: World, cube: WorldObject) -> float | None:
    """Where the centre of ``cube`` must be in z to rest on its support [m]; None if held or arriving."""
    if cube.held_by:
        return None
    if cube.arrives_at_ms is not None or cube.on == TABLE:
        return cube.size / 2
    support = world.get(cube.on)
    if support.is_bin:
        return support.position[2] + BIN_FLOOR_THICKNESS + cube.size / 2
    return support.position[2] + support.size / 2 + cube.size / 2


def inside_footprint(p: Sequence[float], b: WorldObject, shrink: float = 0.0) -> bool:
    """Whether point ``p``'s x and y lie within ``b``'s square footprint, shrunk by ``shrink`` on each side."""
    half = b.size / 2 - shrink
    return abs(p[0] - b.position[0]) < half and abs(p[1] - b.position[1]) < half


def validate_geometry(world: World, source: str = "<world>") -> None:
    """Raise a :class:`GeometryError` naming the first geometric problem of ``world``.

    Checks, in order: objects on the table top; bins at table height, apart, and
    reachable; every cube resting on its support (table, cube or bin) within
    :data:`REST_TOLERANCE`, centred over a supporting cube, inside its bin; no two
    cubes (present ones, and arriving ones at their arrival spots) overlapping;
    no table cube inside a bin's footprint; every cube within some arm's reach.
    Held cubes (``held_by``) are in a gripper and skip position checks.
    """
    where = lambda o: f"{source}: '{o.id}'"  # noqa: E731
    for o in world.objects:
        if o.held_by:
            continue
        half = (o.size / 2) if o.is_cube else (o.size / 2)
        if abs(o.position[0]) + half > TABLE_HALF[0] + 1e-9 or abs(o.position[1]) + half > TABLE_HALF[1] + 1e-9:
            raise OffTable(f"{where(o)} at ({o.position[0]:.3f}, {o.position[1]:.3f}) is off the table "
                           f"(table top spans x +-{TABLE_HALF[0]:.2f} m, y +-{TABLE_HALF[1]:.2f} m)")
    bins = world.bins
    for b in bins:
        if abs(b.position[2]) > REST_TOLERANCE:
            raise NotResting(f"{where(b)}: a bin stands on the table, so its floor centre has z = 0, "
                             f"not {b.position[2]:.3f} m")
        if not bin_reachable_by(b):
            raise OutOfReach(f"{where(b)}: bin at ({b.position[0]:.3f}, {b.position[1]:.3f}) is out of reach of "
                             f"both arms; {_region_text()}")
    for i, a in enumerate(bins):
        for b in bins[i + 1:]:
            if abs(a.position[0] - b.position[0]) < (a.size + b.size) / 2 and \
                    abs(a.position[1] - b.position[1]) < (a.size + b.size) / 2:
                raise Overlap(f"{source}: bins '{a.id}' and '{b.id}' overlap")
    for c in world.cubes:
        if c.held_by:
            continue
        z = resting_z(world, c)
        assert z is not None
        if abs(c.position[2] - z) > REST_TOLERANCE:
            support = "the table" if c.on == TABLE or c.arrives_at_ms is not None else f"'{c.on}'"
            verb = "floats above" if c.position[2] > z else "sinks into"
            raise NotResting(f"{where(c)}: centre at z={c.position[2]:.3f} m {verb} {support}; "
                             f"resting there puts it at z={z:.3f} m")
        if c.on != TABLE and c.arrives_at_ms is None:
            support = world.get(c.on)
            if support.is_cube:
                off = math.hypot(c.position[0] - support.position[0], c.position[1] - support.position[1])
                if off > support.size / 2:
                    raise NotResting(f"{where(c)}: centre is {off * 100:.1f} cm off the centre of '{support.id}', "
                                     f"so it cannot rest on it")
            elif not inside_footprint(c.position, support, shrink=BIN_FLOOR_THICKNESS + c.size / 2 - 1e-9):
                raise NotResting(f"{where(c)}: said to be in bin '{support.id}' but lies outside its walls")
        elif c.arrives_at_ms is None or c.on == TABLE:
            for b in bins:
                if inside_footprint(c.position, b, shrink=-c.size / 2):
                    raise Overlap(f"{where(c)}: a table cube at ({c.position[0]:.3f}, {c.position[1]:.3f}) "
                                  f"overlaps bin '{b.id}'")
        if not arms_reaching(c.position):
            raise OutOfReach(f"{where(c)} at ({c.position[0]:.3f}, {c.position[1]:.3f}, {c.position[2]:.3f}) "
                             f"is out of reach of both arms; {_region_text()}")
    placed = [c for c in world.cubes if not c.held_by]
    for i, a in enumerate(placed):
        for b in placed[i + 1:]:
            d = math.dist(a.position, b.position)
            if d < OVERLAP_FRACTION * (a.size + b.size) / 2:
                when = ""
                if a.arrives_at_ms is not None or b.arrives_at_ms is not None:
                    when = " (arrival spots count from the start)"
                raise Overlap(f"{source}: cubes '{a.id}' and '{b.id}' overlap: centres {d * 100:.1f} cm apart, "
                              f"less than a cube{when}")


def _region_text() -> str:
    return "reachable: " + "; ".join(REACH[arm].describe() for arm in ARMS) + " (meters, table-centre frame)"


__all__ = ["REACH", "ReachRegion", "GeometryError", "OutOfReach", "OffTable", "Overlap", "NotResting",
           "arms_reaching", "can_reach", "bin_reachable_by", "resting_z", "validate_geometry",
           "BIN_FLOOR_THICKNESS", "TABLE_HALF"]
