"""The symbolic state read from physics, and the task checks that judge a run.

The symbolic state is the CONTRACTS final-state mapping (cube id -> ``table``,
a cube id, a bin id, ``held:left``/``held:right`` or ``lost``) for the cubes
that exist now, together with which arm holds what. It is read from MuJoCo
body positions, not from what the skills believe, so a cube knocked off the
table reads ``lost`` and a dropped cube reads where it fell.

Rules, for a cube of edge ``s`` with centre ``p`` (CONTRACTS frame):

- ``held:<arm>`` when the session's grasp monitor says the arm holds it (the
  cube has stayed within 2 cm of its grasp pose every control step since the grasp);
- ``lost`` when ``p`` is below the table top or outside the table's footprint;
- a bin id when ``p`` lies inside the bin's walls and below their top (+ 3 cm);
- a cube id when it rests on that cube: footprints overlapping and the height
  difference within 1.2 cm of the two half-sizes;
- ``table`` otherwise (on the table top, possibly tilted against something).

Task checks (:func:`check_tasks`) compare an expected final state with this one
and add the stack alignment rule: a cube on a cube must be within
:data:`ALIGN_TOLERANCE` of its support's centre in x and in y.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Mapping

import numpy as np

from lang2ltl.world import ARMS, BIN_WALL_HEIGHT, TABLE, World, describe_support

from .geometry import BIN_FLOOR_THICKNESS, TABLE_HALF

if TYPE_CHECKING:
    from .context import SkillContext

#: Stack alignment tolerance in x and in y [m] (CONTRACTS, "Judging a run").
ALIGN_TOLERANCE = 0.015
#: Height tolerance of "resting on" [m].
REST_TOLERANCE = 0.012
#: How far above its walls' top a cube still counts as in a bin [m].
BIN_ABOVE = 0.03


def bin_containing(world: World, p: np.ndarray | tuple[float, float, float]) -> str | None:
    """The bin whose walls enclose the point ``p`` (CONTRACTS frame), if any."""
    for b in world.bins:
        half = b.size / 2 - BIN_FLOOR_THICKNESS + 0.005
        if (abs(p[0] - b.position[0]) < half and abs(p[1] - b.position[1]) < half
                and b.position[2] - 0.01 < p[2] < b.position[2] + BIN_WALL_HEIGHT + BIN_ABOVE):
            return b.id
    return None


def is_off_table(p: np.ndarray | tuple[float, float, float]) -> bool:
    """True for a point below the table top or outside its footprint."""
    return p[2] < -0.01 or abs(p[0]) > TABLE_HALF[0] + 0.01 or abs(p[1]) > TABLE_HALF[1] + 0.01


def support_from_positions(cube: str, positions: Mapping[str, np.ndarray], sizes: Mapping[str, float],
                           world: World) -> str:
    """The support of a cube that no arm holds, from centre positions (CONTRACTS frame)."""
    p = positions[cube]
    s = sizes[cube]
    if is_off_table(p):
        return "lost"
    b = bin_containing(world, p)
    if b is not None:
        return b
    best: tuple[float, str] | None = None
    for other, q in positions.items():
        if other == cube:
            continue
        so = sizes[other]
        reach = (s + so) / 2
        if abs(q[0] - p[0]) < 0.9 * reach and abs(q[1] - p[1]) < 0.9 * reach \
                and abs((p[2] - q[2]) - reach) < REST_TOLERANCE:
            if best is None or q[2] > best[0]:
                best = (float(q[2]), other)
    if best is not None:
        return best[1]
    return TABLE


def read_state(ctx: "SkillContext") -> dict[str, str]:
    """The final-state mapping for the cubes that exist now (arrived ones included)."""
    held = {cube: arm for arm, cube in ctx.holding.items() if cube is not None}
    present = sorted(ctx.present)
    positions = {c: ctx.cube_world(c) for c in present if c not in ctx.lost and c not in held}
    sizes = {c: ctx.index.cube_size[c] for c in present}
    out: dict[str, str] = {}
    for c in [o.id for o in ctx.world.cubes if o.id in ctx.present]:
        if c in ctx.lost:
            out[c] = "lost"
        elif c in held:
            out[c] = f"held:{held[c]}"
        else:
            out[c] = support_from_positions(c, positions, sizes, ctx.world)
    return out


def holding(ctx: "SkillContext") -> dict[str, str | None]:
    """Arm -> the cube it holds (or None)."""
    return {arm: ctx.holding[arm] for arm in ARMS}


def check_tasks(ctx: "SkillContext", expected: Mapping[str, str]) -> list[str]:
    """Failing checks of ``expected`` (a final-state mapping) against physics; empty when all pass.

    Cubes that never arrived are not judged. Each failure is one line, e.g.
    ``"b1: expected on r1, found table"`` or ``"stack misaligned: b1 on r1 off by 2.3 cm"``.
    """
    state = read_state(ctx)
    problems = []
    for cube, want in expected.items():
        if cube not in ctx.world or not ctx.world.get(cube).is_cube:
            problems.append(f"{cube}: not a cube of the world")
            continue
        if cube not in state:
            continue  # never arrived in this episode
        got = state[cube]
        if got != want:
            problems.append(f"{cube}: expected {describe_support(want, ctx.world)}, "
                            f"found {describe_support(got, ctx.world)}")
            continue
        if want in ctx.index.cube_size:
            pc, pt = ctx.cube_world(cube), ctx.cube_world(want)
            off = float(max(abs(pc[0] - pt[0]), abs(pc[1] - pt[1])))
            if off > ALIGN_TOLERANCE:
                problems.append(f"stack misaligned: {cube} on {want} off by {off * 100:.1f} cm")
    return problems


