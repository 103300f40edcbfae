"""Carrying a task over to the scene as it is: achieved goals, withdrawn goals, held cubes, lost cubes."""
import pytest

from lang2ltl.pipeline import instructions_of, solve_task
from lang2ltl.replan import GoalLost, rebase
from lang2ltl.symbols import parse_symbol
from lang2ltl.task import build_task
from lang2ltl.world import parse_world

OBJECTS = [
    {"id": "r1", "type": "cube", "color": "red", "position": [-0.05, 0.02, 0.02]},
    {"id": "b1", "type": "cube", "color": "blue", "position": [-0.05, 0.25, 0.02]},
    {"id": "left_bin", "type": "bin", "position": [-0.10, 0.45, 0.0]},
    {"id": "right_bin", "type": "bin", "position": [-0.10, -0.45, 0.0]},
]
WORLD = parse_world({"objects": OBJECTS})


def _task(*roots):
    syms = [frozenset(parse_symbol(s, WORLD) for s in r) for r in roots]
    return build_task(WORLD, instructions_of(syms, [f"s{i}" for i in range(len(syms))]))


def _scene(**changes):
    objs = []
    for o in OBJECTS:
        o = dict(o)
        if o["id"] in changes:
            o.update(changes[o["id"]])
        objs.append(o)
    return parse_world({"objects": objs})


IN_LEFT = {"position": [-0.10, 0.45, 0.03], "on": "left_bin"}


def test_a_correction_after_the_goal_was_achieved_leaves_the_cube_where_it_is():
    task = _task(["place(object=r1, region=in(left_bin))"], ["correct(region=in(right_bin))"])
    out = rebase(task, _scene(r1=IN_LEFT), achieved={("place", "r1", "left_bin", 0)})
    assert out.frozen == {"r1": "left_bin"}
    assert out.task.goals == ()
    assert "not undone" in out.dropped[0]


def test_a_cancellation_after_the_goal_was_achieved_keeps_it_achieved():
    task = _task(["place(object=r1, region=in(left_bin))"], ["cancel"])
    out = rebase(task, _scene(r1=IN_LEFT), achieved={("place", "r1", "left_bin", 0)})
    assert out.frozen == {"r1": "left_bin"} and out.task.goals == ()


def test_a_later_instruction_on_a_kept_cube_still_applies():
    task = _task(["place(object=r1, region=in(left_bin))"], ["cancel"], ["place(object=r1, region=on(b1))"])
    out = rebase(task, _scene(r1=IN_LEFT), achieved={("place", "r1", "left_bin", 0)})
    assert [g.describe(WORLD) for g in out.task.goals] == ["r1 on b1"]


def test_a_correction_before_the_goal_was_achieved_replaces_it():
    task = _task(["place(object=r1, region=in(left_bin))"], ["correct(region=in(right_bin))"])
    out = rebase(task, _scene(), achieved=set())
    assert out.frozen == {} and [g.describe(WORLD) for g in out.task.goals] == ["r1 in right_bin"]


def test_a_held_cube_whose_instruction_was_withdrawn_is_put_down():
    task = _task(["place(object=r1, region=in(left_bin))"], ["cancel"])
    held = {"position": [-0.12, 0.32, 0.2], "held_by": "left"}
    out = rebase(task, _scene(r1=held), achieved=set())
    assert out.put_down == {"r1": "table"}
    (goal,) = out.task.goals
    assert (goal.cube, goal.target, goal.arm) == ("r1", "table", "left")
    solved = solve_task(out.task)
    assert solved.realizable and solved.run.final_state["r1"] == "table"


def test_a_held_cube_whose_instruction_was_withdrawn_goes_back_onto_the_cube_it_came_from():
    world = parse_world({"objects": OBJECTS[1:] + [dict(OBJECTS[0], position=[-0.05, 0.25, 0.06], on="b1")]})
    syms = [frozenset([parse_symbol("pick(object=r1)", world)]), frozenset([parse_symbol("cancel", world)])]
    task = build_task(world, instructions_of(syms, ["pick up the red cube", "never mind"]))
    held = dict(OBJECTS[0], position=[-0.12, 0.32, 0.2], held_by="left")
    out = rebase(task, parse_world({"objects": OBJECTS[1:] + [held]}), achieved={("hold", "r1", None, 0)})
    assert out.put_down == {"r1": "b1"}
    solved = solve_task(out.task)
    assert solved.realizable and solved.run.final_state["r1"] == "b1"


def test_a_passed_through_goal_that_was_achieved_is_dropped_with_its_ordering():
    task = _task(["sequence(first=pick(object=r1), then=place(object=r1, region=in(left_bin)))"])
    held = {"position": [-0.12, 0.32, 0.2], "held_by": "left"}
    out = rebase(task, _scene(r1=held), achieved={("hold", "r1", None, 0)})
    (goal,) = out.task.goals
    assert goal.describe(WORLD) == "r1 in left_bin" and goal.after == ()
    solved = solve_task(out.task)
    assert solved.realizable and solved.run.final_state["r1"] == "left_bin"
    assert [a.action for a in solved.run.actions] == ["place_in"]


def test_a_goal_on_a_lost_cube_cannot_be_met():
    task = _task(["place(object=r1, region=in(left_bin))"])
    scene = parse_world({"objects": OBJECTS[1:]})
    with pytest.raises(GoalLost, match="r1 is no longer on the table") as info:
        rebase(task, scene, achieved=set())
    assert info.value.exit_code == 4
