"""Resolving instructions in a world: sets, arms, orderings, towers, sorting, missing objects."""
import pytest

from lang2ltl.discourse import run
from lang2ltl.symbols import parse_symbol
from lang2ltl.task import ArmOutOfReach, BadInstruction, HandoverNeeded, MissingObject, build_task
from lang2ltl.world import parse_world

# Each arm reaches its own half of the table (and a strip along the centre line): reds and the
# arriving green cube are on the left, blues on the right, y1 on the centre strip.
SORT = parse_world({"objects": [
    {"id": "r1", "type": "cube", "color": "red", "position": [0.0, 0.20, 0.02]},
    {"id": "r2", "type": "cube", "color": "red", "position": [-0.12, 0.30, 0.02]},
    {"id": "b1", "type": "cube", "color": "blue", "position": [0.05, -0.15, 0.02]},
    {"id": "b2", "type": "cube", "color": "blue", "position": [-0.15, -0.25, 0.02]},
    {"id": "y1", "type": "cube", "color": "yellow", "position": [-0.16, 0.0, 0.02]},
    {"id": "g1", "type": "cube", "color": "green", "position": [-0.18, 0.12, 0.02], "arrives_at_ms": 3000},
    {"id": "left_bin", "type": "bin", "position": [-0.10, 0.45, 0.0]},
    {"id": "right_bin", "type": "bin", "position": [-0.10, -0.45, 0.0]},
]})


def task(world, *roots, texts=None):
    roots = [frozenset(parse_symbol(s, world) for s in r) for r in roots]
    texts = texts or [f"sentence {i}" for i in range(len(roots))]
    return build_task(world, run(roots, texts)[-1].instructions)


def test_sets_resolve_to_present_cubes_and_reactive_rules_add_arrivals():
    t = task(SORT, ["place(all(colour=red), in(left_bin))"])
    assert sorted(g.cube for g in t.goals) == ["r1", "r2"]
    t = task(SORT, ["whenever(place(all(colour=green), in(left_bin)))"], ["whenever(place(all(colour=red), on(table)))"])
    goals = {g.cube: g for g in t.goals}
    assert set(goals) == {"r1", "r2", "g1"} and goals["g1"].conditional and not goals["r1"].conditional


def test_arm_defaults_to_the_destination_side_and_continues_a_hold():
    t = task(SORT, ["place(y1, in(left_bin))"], ["place(b1, in(right_bin))"])
    assert [g.arm for g in t.goals] == ["left", "right"]
    t = task(SORT, ["place(y1, on(b2))"])
    assert t.goals[0].arm == "right"  # y1 on the centre strip: both reach it, only the right arm reaches b2
    t = task(SORT, ["pick(object=b1, arm=right)"], ["place(b1, in(right_bin))"])
    assert [g.arm for g in t.goals] == ["right", "right"]
    assert t.goals[1].after == ("g0",) and not t.goals[0].persistent and t.goals[1].persistent


def test_handover_is_reported_when_no_arm_reaches_both_ends():
    far = parse_world({"objects": SORT.to_json()["objects"] + [
        {"id": "r3", "type": "cube", "color": "red", "position": [0.08, -0.40, 0.02]}]})
    with pytest.raises(HandoverNeeded, match="handing cubes between arms"):
        task(far, ["place(r3, in(left_bin))"])  # only the right arm reaches r3, only the left the left bin


def test_a_named_arm_must_reach_the_cube_and_its_destination():
    with pytest.raises(ArmOutOfReach, match="left arm cannot reach b2"):
        task(SORT, ["place(b2, in(right_bin), arm=left)"])
    with pytest.raises(ArmOutOfReach, match="right arm cannot reach left_bin"):
        task(SORT, ["place(y1, in(left_bin), arm=right)"])  # y1 is on the centre strip: both arms reach it
    assert task(SORT, ["place(y1, in(left_bin), arm=left)"]).goals[0].arm == "left"
    assert task(SORT, ["pick(b1, arm=right)"], ["place(b1, in(right_bin), arm=right)"]).goals[-1].arm == "right"


def test_then_orders_after_the_previous_sentence_and_before_reverses():
    t = task(SORT, ["place(r1, in(left_bin))"], ["then", "place(b1, in(right_bin))"])
    assert t.goals[1].after == ("g0",)
    t = task(SORT, ["place(r1, in(left_bin))"], ["before", "place(b1, in(right_bin))"])
    assert t.goals[0].after == ("g1",) and t.goals[1].after == ()
    t = task(SORT, ["place(r1, in(left_bin))"], ["place(b1, in(right_bin))"])
    assert all(g.after == () for g in t.goals)


def test_sequence_orders_within_a_sentence():
    t = task(SORT, ["sequence(first=place(b1, in(right_bin)), then=place(r1, in(left_bin)))"])
    assert {g.cube: g.after for g in t.goals} == {"b1": (), "r1": ("g0",)}


def test_later_goals_on_the_same_cube_make_earlier_ones_transient():
    t = task(SORT, ["place(r1, in(left_bin))"], ["place(r1, on(r2))"])
    assert [g.persistent for g in t.goals] == [False, True] and t.goals[1].after == ("g0",)


def test_several_cubes_on_one_cube_make_a_tower_and_stack_keeps_existing_stacks():
    t = task(SORT, ["place(all(colour=red), on(y1))"])
    assert [(g.cube, g.target) for g in t.goals] == [("r2", "y1"), ("r1", "r2")]
    stacked = parse_world({"objects": [
        {"id": "r1", "type": "cube", "color": "red", "position": [0.0, 0.2, 0.02]},
        {"id": "g1", "type": "cube", "color": "green", "position": [0.0, 0.2, 0.06], "on": "r1"},
        {"id": "b1", "type": "cube", "color": "blue", "position": [0.0, 0.1, 0.02]}]})
    t = task(stacked, ["stack(all(type=cube))"])
    assert [(g.cube, g.target) for g in t.goals] == [("g1", "r1"), ("b1", "g1")]  # the r1-g1 stack is kept


def test_unstack_moves_the_cube_and_everything_above_it():
    stacked = parse_world({"objects": [
        {"id": "r1", "type": "cube", "color": "red", "position": [0.0, 0.2, 0.02]},
        {"id": "g1", "type": "cube", "color": "green", "position": [0.0, 0.2, 0.06], "on": "r1"},
        {"id": "b1", "type": "cube", "color": "blue", "position": [0.0, 0.2, 0.10], "on": "g1"}]})
    t = task(stacked, ["unstack(g1)"])
    assert [(g.cube, g.target) for g in t.goals] == [("b1", "table"), ("g1", "table")]


def test_sort_sends_each_colour_to_the_bin_on_its_side():
    t = task(SORT, ["sort(all(type=cube, except=y1))"])
    assert {g.cube: g.target for g in t.goals} == {"r1": "left_bin", "r2": "left_bin", "b1": "right_bin",
                                                   "b2": "right_bin"}


def test_rest_means_cubes_no_earlier_instruction_mentioned():
    t = task(SORT, ["place(all(colour=red), in(left_bin))"], ["place(rest(type=cube), in(right_bin))"])
    assert sorted(g.cube for g in t.goals[2:]) == ["b1", "b2", "y1"]


def test_never_and_until_become_rules():
    t = task(SORT, ["never(place(object=all(type=cube), region=in(left_bin)))"],
             ["until(never(pick(b1)), state(r1, in(left_bin)))"])
    r0, r1 = t.rules
    assert r0.action == "place" and r0.targets == ("left_bin",) and r0.until is None
    assert r1.action == "pick" and r1.cubes == ("b1",) and r1.until == t.conditions[0].id


def test_missing_objects_and_impossible_instructions_are_named():
    with pytest.raises(MissingObject, match="no purple cube"):
        task(SORT, ["place(missing(colour=purple, type=cube), in(left_bin))"])
    with pytest.raises(BadInstruction, match="bin"):
        task(SORT, ["pick(left_bin)"])
    with pytest.raises(BadInstruction, match="itself"):
        task(SORT, ["place(r1, on(r1))"])


def test_a_sentence_marker_orders_against_other_sentences_not_within_its_own():
    t = task(SORT, ["place(b1, in(right_bin))"], ["first", "pick(r1)", "place(r1, in(left_bin))"])
    goals = {(g.cube, g.kind): g for g in t.goals}
    assert goals[("r1", "place")].after == ("g1",)        # after its own pick, by the same-cube rule
    assert goals[("b1", "place")].after == ("g1", "g2")   # "first": the earlier sentence waits


def test_an_arm_banned_for_a_cube_is_not_chosen_to_pick_it():
    """y1 is on the centre strip, so both arms reach it and its side would pick the left arm; "keep your
    left hand off the yellow ones" makes the right arm pick it (and the place continues with it)."""
    assert task(SORT, ["pick(y1)"]).goals[0].arm == "left"
    t = task(SORT, ["pick(y1)", "place(y1, on(b2))"], ["never(pick(object=all(colour=yellow), arm=left))"])
    assert [g.arm for g in t.goals] == ["right", "right"]
    t = task(SORT, ["pick(y1)"], ["never(pick(object=all(colour=red), arm=left))"])  # a ban on other cubes
    assert t.goals[0].arm == "left"


def test_rest_leaves_out_cubes_a_rule_leaves_alone_for_good():
    """"Don't touch the first red one. Put the other red ones in the left bin": r1 is not part of
    "the rest"; a ban for one arm only does not take a cube out of the task."""
    t = task(SORT, ["never(pick(r1))"], ["place(rest(colour=red), in(left_bin))"])
    assert [g.cube for g in t.goals] == ["r2"]
    t = task(SORT, ["never(pick(object=r1, arm=right))"], ["place(rest(colour=red), in(left_bin))"])
    assert sorted(g.cube for g in t.goals) == ["r1", "r2"]


def test_rest_leaves_out_a_cube_an_earlier_instruction_builds_on():
    """"Red on the other red one first. Then put whatever's left in the left bin": r2 was named as the
    destination and carries r1, so no red is left; a cube only put on the table is no destination."""
    t = task(SORT, ["place(r1, on(r2))"], ["place(rest(colour=red), in(left_bin))"])
    assert [(g.cube, g.target) for g in t.goals] == [("r1", "r2")]
    t = task(SORT, ["place(r1, on(table))"], ["place(rest(colour=red), in(left_bin))"])
    assert [(g.cube, g.target) for g in t.goals] == [("r1", "table"), ("r2", "left_bin")]


def test_a_placement_without_destination_is_bad_input_outside_a_rule():
    from lang2ltl.symbols import Symbol
    # parse_symbol refuses it; a symbol built in code must still fail cleanly, not with a KeyError
    open_place = Symbol("whenever", (("rule", Symbol("place", (("object", parse_symbol("r1")),))),))
    with pytest.raises(BadInstruction, match="does not say where"):
        build_task(SORT, run([frozenset([open_place])], ["when it comes, it goes"])[-1].instructions)
    t = task(SORT, ["never(place(object=r1))"])   # "don't let go of it" is fine
    assert t.rules and not t.goals


def test_a_free_tower_order_puts_a_cube_nothing_may_go_on_at_the_top():
    world = parse_world({"objects": [
        {"id": "b1", "type": "cube", "color": "blue", "position": [-0.10, 0.20, 0.02]},
        {"id": "r1", "type": "cube", "color": "red", "position": [-0.10, 0.30, 0.02]}]})
    free = task(world, ["stack(all(type=cube))"])
    assert {(g.cube, g.target) for g in free.goals} == {("r1", "b1")}  # a tie: the first id at the bottom
    # "Stack the two, but nothing may go on the blue one."
    ruled = task(world, ["stack(all(type=cube))", "never(place(object=all(type=cube), region=on(b1)))"])
    assert {(g.cube, g.target) for g in ruled.goals} == {("b1", "r1")}
