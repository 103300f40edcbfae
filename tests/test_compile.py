"""Compiling hand-grounded instructions: every form synthesizes, passes the independent check, and ends right.

Each case is a small world, root groundings per sentence, and the expected final
state (only the cubes that move are listed). Unrealizable cases name the
conflicting sentences.
"""
import json
import subprocess
import sys

import pytest

from lang2ltl.pipeline import evaluate
from lang2ltl.symbols import parse_symbol
from lang2ltl.task import MissingObject
from lang2ltl.world import parse_world

# Each arm reaches its own side and the centre strip: reds left, blues right, y1 in the middle.
SORT = parse_world({"id": "compile-sort", "objects": [
    {"id": "r1", "type": "cube", "color": "red", "position": [-0.05, 0.20, 0.02]},
    {"id": "r2", "type": "cube", "color": "red", "position": [-0.15, 0.28, 0.02]},
    {"id": "b1", "type": "cube", "color": "blue", "position": [-0.05, -0.20, 0.02]},
    {"id": "b2", "type": "cube", "color": "blue", "position": [-0.15, -0.28, 0.02]},
    {"id": "y1", "type": "cube", "color": "yellow", "position": [-0.17, 0.0, 0.02]},
    {"id": "g1", "type": "cube", "color": "green", "position": [-0.20, 0.12, 0.02], "arrives_at_ms": 3000},
    {"id": "left_bin", "type": "bin", "position": [-0.10, 0.45, 0.0]},
    {"id": "right_bin", "type": "bin", "position": [-0.10, -0.45, 0.0]},
]})
STACK = parse_world({"id": "compile-stack", "objects": [
    {"id": "r1", "type": "cube", "color": "red", "position": [-0.10, 0.15, 0.02]},
    {"id": "g1", "type": "cube", "color": "green", "position": [-0.10, 0.26, 0.02]},
    {"id": "y1", "type": "cube", "color": "yellow", "position": [-0.10, 0.26, 0.06], "on": "g1"},
    {"id": "b1", "type": "cube", "color": "blue", "position": [-0.16, 0.0, 0.02]},
]})

FORMS = {
    "pick": (SORT, [["pick(r1)"]], {"r1": "held:left"}),
    "pick_with_arm": (SORT, [["pick(object=y1, arm=right)"]], {"y1": "held:right"}),
    "place_in_bin": (SORT, [["place(b1, in(right_bin))"]], {"b1": "right_bin"}),
    "place_on_cube": (SORT, [["place(r2, on(r1))"]], {"r2": "r1"}),
    "place_on_table_from_a_stack": (STACK, [["place(y1, on(table))"]], {"y1": "table"}),
    "all_of_a_colour": (SORT, [["place(all(colour=red), in(left_bin))"]], {"r1": "left_bin", "r2": "left_bin"}),
    "all_except": (SORT, [["place(all(colour=blue, except=b2), in(right_bin))"]], {"b1": "right_bin"}),
    "rest": (SORT, [["place(r1, in(left_bin))"], ["place(rest(colour=red), on(y1))"]],
             {"r1": "left_bin", "r2": "y1"}),
    "stack_a_set": (STACK, [["stack(all(type=cube))"]], {"r1": "y1", "b1": "r1"}),
    "unstack": (STACK, [["unstack(g1)"]], {"y1": "table"}),
    "sort": (SORT, [["sort(all(type=cube, except=y1))"]],
             {"r1": "left_bin", "r2": "left_bin", "b1": "right_bin", "b2": "right_bin"}),
    "sequence": (SORT, [["sequence(first=place(b1, in(right_bin)), then=place(r1, in(left_bin)))"]],
                 {"b1": "right_bin", "r1": "left_bin"}),
    "then": (SORT, [["place(r1, in(left_bin))"], ["then", "place(b1, in(right_bin))"]],
             {"r1": "left_bin", "b1": "right_bin"}),
    "before": (SORT, [["place(r1, in(left_bin))"], ["before", "place(b1, in(right_bin))"]],
               {"r1": "left_bin", "b1": "right_bin"}),
    "finally": (SORT, [["place(r1, in(left_bin))"], ["place(b2, in(right_bin))"], ["finally", "place(b1, on(b2))"]],
                {"r1": "left_bin", "b2": "right_bin", "b1": "b2"}),
    "never_place": (SORT, [["place(b1, in(right_bin))"],
                           ["never(place(object=all(type=cube), region=in(left_bin)))"]], {"b1": "right_bin"}),
    "never_arm": (SORT, [["never(arm(left))"], ["place(y1, on(b1))"]], {"y1": "b1"}),
    "whenever_arrival": (SORT, [["whenever(place(object=all(colour=green), region=in(left_bin)))"]],
                         {"g1": "left_bin"}),
    "repeat": (SORT, [["repeat(place(all(colour=red), in(left_bin)))"]], {"r1": "left_bin", "r2": "left_bin"}),
    "until": (SORT, [["until(never(pick(b2)), state(b1, in(right_bin)))"], ["place(b2, in(right_bin))"],
                     ["place(b1, in(right_bin))"]], {"b1": "right_bin", "b2": "right_bin"}),
    "until_a_group": (SORT, [["until(never(pick(all(colour=blue))), state(all(colour=red), in(left_bin)))"],
                             ["place(all(type=cube, rel=right), in(right_bin))"],
                             ["place(all(colour=red), in(left_bin))"]],
                      {"r1": "left_bin", "r2": "left_bin", "b1": "right_bin", "b2": "right_bin"}),
    "cancel": (SORT, [["place(b1, in(right_bin))"], ["place(r1, in(left_bin))"], ["cancel"]], {"b1": "right_bin"}),
    "correct": (SORT, [["place(r1, in(left_bin))"], ["correct(region=on(y1))"]], {"r1": "y1"}),
    "hold_then_place": (SORT, [["pick(object=b1, arm=right)"], ["place(b1, in(right_bin))"]], {"b1": "right_bin"}),
    "tower_on_a_cube": (SORT, [["place(all(colour=red), on(y1))"]], {"r2": "y1", "r1": "r2"}),
}


def _run(world, roots, **kw):
    syms = [frozenset(parse_symbol(s, world) for s in r) for r in roots]
    return evaluate(world, syms, [f"sentence {i}" for i in range(len(roots))], **kw)


@pytest.mark.parametrize("name", sorted(FORMS))
def test_instruction_form_compiles_checks_and_ends_right(name):
    world, roots, moved = FORMS[name]
    out = _run(world, roots)
    assert out.realizable, out.core_text
    assert out.check_ok, out.check_reason
    expected = {**{c.id: c.support for c in world.present_cubes}, **moved}
    assert out.run.stopped == "goals"
    assert out.run.final_state == expected
    arms_used = {a.arm for a in out.run.actions}
    if name == "never_arm":
        assert arms_used == {"right"}


def _place_step(out, cube):
    return next(a.step for a in out.run.actions if a.object == cube and a.action.startswith("place"))


def test_ordering_words_order_the_moves():
    assert _place_step(_run(*FORMS["sequence"][:2]), "b1") < _place_step(_run(*FORMS["sequence"][:2]), "r1")
    out = _run(*FORMS["then"][:2])
    assert _place_step(out, "r1") < _place_step(out, "b1")
    out = _run(*FORMS["before"][:2])
    assert _place_step(out, "b1") < _place_step(out, "r1")
    out = _run(*FORMS["until"][:2])
    assert _place_step(out, "b1") < min(a.step for a in out.run.actions if a.object == "b2")
    # "Don't touch the blues until both reds are in the left bin": no blue moves before the second red lands.
    out = _run(*FORMS["until_a_group"][:2])
    reds_in = max(_place_step(out, "r1"), _place_step(out, "r2"))
    assert reds_in < min(a.step for a in out.run.actions if a.object in ("b1", "b2"))


def test_without_ordering_words_both_arms_work_at_once():
    out = _run(SORT, [["place(r1, in(left_bin))"], ["place(b1, in(right_bin))"]])
    picks = [a.step for a in out.run.actions if a.action == "pick"]
    places = [a.step for a in out.run.actions if a.action.startswith("place")]
    assert {a.arm for a in out.run.actions} == {"left", "right"}
    assert max(picks) < min(places)  # the second arm starts before the first one is done


@pytest.mark.parametrize("roots, core", [
    ([["place(r1, in(left_bin))"], ["never(place(object=all(type=cube), region=in(left_bin)))"]], [0, 1]),
    ([["place(r2, on(r1))"], ["place(r1, on(r2))"]], [0, 1]),
    ([["never(pick(r2))"], ["place(b1, in(right_bin))"], ["place(all(colour=red), in(left_bin))"]], [0, 2]),
])
def test_unrealizable_forms_name_the_conflicting_sentences(roots, core):
    out = _run(SORT, roots)
    assert out.realizable is False
    assert out.core == core
    assert "cannot both be done" in out.core_text


def test_a_missing_object_is_named():
    with pytest.raises(MissingObject, match="no purple cube"):
        _run(SORT, [["place(missing(colour=purple, type=cube), in(left_bin))"]])


def test_compile_cli_writes_checkable_outputs(tmp_path):
    world = tmp_path / "w.json"
    world.write_text(json.dumps(SORT.to_json()))
    g = tmp_path / "g.json"
    g.write_text(json.dumps({"sentences": [{"text": "Put the blue cube in the right bin.",
                                            "root": ["place(object=b1, region=in(right_bin))"]}]}))
    out = tmp_path / "out"
    cli = [sys.executable, "-m", "lang2ltl"]
    res = subprocess.run(cli + ["compile", str(world), str(g), "--json", "--out", str(out)],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    report = json.loads(res.stdout)
    assert report["realizable"] is True and report["final_state"]["b1"] == "right_bin"
    assert {"spec", "actions", "core", "timings"} <= set(report)
    assert all(k.endswith("_ms") for k in report["timings"])
    check = subprocess.run(cli + ["check", str(out / "spec.structuredslugs"), str(out / "controller.json")],
                           capture_output=True, text=True)
    assert check.returncode == 0, check.stderr
    g.write_text(json.dumps({"sentences": [
        {"text": "put it in the left bin", "root": ["place(object=r1, region=in(left_bin))"]},
        {"text": "never put anything in the left bin",
         "root": ["never(place(object=all(type=cube), region=in(left_bin)))"]}]}))
    res = subprocess.run(cli + ["compile", str(world), str(g)], capture_output=True, text=True)
    assert res.returncode == 3
    assert 'sentence 1 ("put it in the left bin") and sentence 2' in res.stderr
    g.write_text('{"sentences": [{"root": ["place(object=r9, region=in(left_bin))"]}]}')
    res = subprocess.run(cli + ["compile", str(world), str(g)], capture_output=True, text=True)
    assert res.returncode == 2 and "unknown object 'r9'" in res.stderr and "Traceback" not in res.stderr
    g.write_text('{"sentences": [{"root": ["place(object=b2, region=in(right_bin), arm=left)"]}]}')
    res = subprocess.run(cli + ["compile", str(world), str(g)], capture_output=True, text=True)
    assert res.returncode == 4 and "left arm cannot reach b2" in res.stderr and "Traceback" not in res.stderr


def test_a_correction_that_changes_nothing_is_reported_in_the_notes():
    # "Leave the blue one alone. Sorry, I meant on the yellow one."
    out = _run(SORT, [["never(pick(b1))"], ["correct(region=on(y1))"]])
    assert out.realizable
    assert any(n.startswith("[s1] ignored:") for n in out.to_json()["notes"])
    assert not any("ignored" in n for n in _run(SORT, [["place(r1, in(left_bin))"], ["correct(region=on(y1))"]]).task.notes)
