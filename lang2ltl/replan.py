"""Re-planning mid-episode: the task carried over to the scene as it is now.

A spec is rebuilt from the current scene when the scene is no longer what the
controller believes (a knocked cube, a drop the spec cannot absorb) and, when
streaming, whenever a new sentence changes the task. The scene comes from
:meth:`sim.session.SimSession.export_world`: cubes where physics has them, held
cubes with ``held_by``, lost cubes gone, cubes still to arrive with their
``arrives_at_ms``.

The goals are always those of the *whole* task so far, resolved in the world the
words were grounded in (so "all the red cubes" and the arm choices mean the same
as in the symbolic prediction); only the starting state changes, and:

* a goal that was passed through already (not the cube's last one, achieved) is
  dropped, with the orderings that waited for it;
* **executed actions are not undone**: a place goal that was achieved and then
  withdrawn (``never mind``) or replaced (``no wait, the right bin``) leaves its
  cube where it is. Goals on that cube from the same instruction (the corrected
  version) are dropped; an instruction from a later sentence still applies;
* a held cube with no goal left (its instruction was withdrawn mid-way, or it was
  being cleared off a cube) is put back where it started when that is still free
  (a bin, or a clear cube no goal moves or builds on), otherwise on the table by
  the contracts' ``place_on_table`` rule;
* a goal on a cube that is lost (off the table) cannot be met: :class:`GoalLost`
  (exit 4).

Goals are compared by :data:`GoalKey` ``(kind, cube, target, sentence)`` where
``sentence`` is the sentence the instruction came from (corrections keep it).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Iterable, Mapping

from .errors import ExecutionFailed
from .task import Goal, Task
from .world import TABLE, World

GoalKey = tuple[str, str, "str | None", int]


class GoalLost(ExecutionFailed):
    """A goal names a cube that is no longer on the table (exit 4)."""


def goal_key(g: Goal) -> GoalKey:
    return (g.kind, g.cube, g.target, g.sentences[0] if g.sentences else -1)


def goal_holds(g: Goal, state: Mapping[str, str | None]) -> bool:
    """Whether ``g``'s condition holds in a final-state mapping."""
    if g.kind == "hold":
        return state.get(g.cube) == f"held:{g.arm}"
    return state.get(g.cube) == g.target


@dataclass
class Rebased:
    """The task on the current scene, and what the carry-over decided."""

    task: Task
    dropped: list[str] = field(default_factory=list)     # plain words, one per dropped goal
    frozen: dict[str, str] = field(default_factory=dict)   # cube -> where it stays (achieved, then withdrawn)
    put_down: dict[str, str] = field(default_factory=dict)  # held cube -> where it is put (goal withdrawn)


def rebase(task: Task, scene: World, achieved: Iterable[GoalKey]) -> Rebased:
    """``task`` (the whole task so far, resolved in the original world) on ``scene``.

    Args:
        task: goals, rules and conditions of every instruction active now.
        scene: the scene as a world (``SimSession.export_world()``).
        achieved: keys of the goals achieved so far in this episode.
    """
    achieved = set(achieved)
    present = {c.id for c in scene.cubes}
    state = {c.id: c.support for c in scene.cubes if c.arrives_at_ms is None}
    new_keys = {goal_key(g) for g in task.goals}
    out = Rebased(task)
    frozen_origin: dict[str, int] = {}
    for kind, cube, target, origin in sorted(achieved, key=str):
        if kind == "place" and (kind, cube, target, origin) not in new_keys and state.get(cube) == target:
            out.frozen[cube] = target  # type: ignore[assignment]
            frozen_origin[cube] = origin
    keep: list[Goal] = []
    dropped_ids: set[str] = set()
    for g in task.goals:
        words = g.describe(task.world)
        origin = g.sentences[0] if g.sentences else -1
        if g.cube in frozen_origin and origin == frozen_origin[g.cube]:
            dropped_ids.add(g.id)
            out.dropped.append(f"{g.label.split(' ')[0]} {words}: {g.cube} stays {_where(out.frozen[g.cube], scene)}, "
                               "where an earlier version of this instruction already put it (not undone)")
            continue
        if not g.persistent and goal_key(g) in achieved:
            dropped_ids.add(g.id)
            out.dropped.append(f"{g.label.split(' ')[0]} {words}: done already")
            continue
        for cube in (g.cube, g.target):
            if cube is not None and cube != TABLE and cube not in present and cube in task.world \
                    and task.world.get(cube).is_cube:
                raise GoalLost(f"{g.label}: {cube} is no longer on the table (lost), so "
                               f"'{words}' cannot be done")
        keep.append(g)
    for c in task.conditions:
        for cube in c.cubes:
            if cube not in present:
                raise GoalLost(f"{c.label}: {cube} is no longer on the table (lost), so the condition "
                               f"'{c.describe()}' can never come true")
    goals = [replace(g, after=tuple(a for a in g.after if a not in dropped_ids)) for g in keep]
    with_goal = {g.cube for g in goals}
    involved = with_goal | {g.target for g in goals if g.target}
    for c in scene.cubes:
        if c.held_by and c.id not in with_goal:
            back = _put_back_target(c.id, task.world, scene, involved)
            goals.append(Goal(f"down_{c.id}", "place", c.id, back, c.held_by,
                              f"[put down] {c.id}: its instruction was withdrawn while the {c.held_by} arm held it",
                              ()))
            out.put_down[c.id] = back
    notes = tuple(task.notes) + tuple(out.dropped) + tuple(
        f"[put down] {c}: held when its instruction was withdrawn; it goes back {_where(w, scene)}"
        for c, w in out.put_down.items())
    out.task = Task(scene, tuple(goals), task.rules, task.conditions, notes, dict(task.sentences))
    return out


def _put_back_target(cube: str, start: World, scene: World, involved: set[str]) -> str:
    """Where a held cube with no goal goes: back where it started if that is still free (a bin, or a cube that
    is on the scene, not held, clear, and not one a goal moves or builds on), otherwise the table."""
    if cube not in start:
        return TABLE
    support = start.get(cube).on
    if support == TABLE or support not in scene or support in involved:
        return TABLE
    obj = scene.get(support)
    if obj.is_bin:
        return support
    if obj.held_by or obj.arrives_at_ms is not None or any(c.on == support for c in scene.cubes):
        return TABLE
    return support


def _where(support: str, world: World) -> str:
    if support == TABLE:
        return "on the table"
    if support in world and world.get(support).is_bin:
        return f"in {support}"
    return f"on {support}"
