"""The built-in runs: the default world and monologue, and seeded task worlds feasible for the arms' reach."""
import pytest

from lang2ltl.demo import MONOLOGUES, colours_named, default_demo, task_world
from lang2ltl.pipeline import plan_text
from sim.geometry import validate_geometry


def test_default_demo_sorts_every_cube_into_its_bin():
    world, text = default_demo()
    validate_geometry(world)
    plan = plan_text(world, text)
    assert plan.outcome.check_ok
    assert plan.outcome.run.final_state == {"r1": "left_bin", "r2": "left_bin", "b1": "right_bin",
                                            "b2": "right_bin"}


@pytest.mark.parametrize("seed", range(6))
def test_task_worlds_hold_the_named_colours_and_need_no_handover(seed):
    sort = task_world("sorting", seed)
    validate_geometry(sort)
    assert sorted(c.color for c in sort.cubes) == ["blue", "blue", "red", "red"]
    final = plan_text(sort, MONOLOGUES["sorting"]).outcome.run.final_state
    assert final == {c.id: ("left_bin" if c.color == "red" else "right_bin") for c in sort.cubes}
    stack = task_world("stacking", seed)
    validate_geometry(stack)
    assert len({c.position[1] > 0 for c in stack.cubes}) == 1          # one side: one arm builds it
    ids = {c.color: c.id for c in stack.cubes}
    final = plan_text(stack, MONOLOGUES["stacking"]).outcome.run.final_state
    assert final == {ids["red"]: "table", ids["blue"]: ids["red"], ids["green"]: ids["blue"]}


def test_a_custom_text_gets_the_colours_it_names():
    assert colours_named("Put the yellow cubes on the grey one, then the red.") == ["yellow", "gray", "red"]
    world = task_world("sorting", 1, "Put the yellow cubes in the left bin and the green ones in the right bin.")
    assert {c.color for c in world.cubes} == {"yellow", "green"}
    validate_geometry(world)
