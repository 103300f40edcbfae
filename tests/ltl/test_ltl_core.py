"""Unrealizable specs: minimal cores named by label, and counterstrategy runs that explain them."""
from __future__ import annotations

import pytest

from ltl.core import ddmin
from ltl.slugs import read_structuredslugs
from ltl.synthesis import core_sentence, synthesize

CONFLICT = """\
[INPUT]
red_sensed

[OUTPUT]
drop_left
drop_right
arm_busy

[ENV_INIT]
red_sensed

[ENV_TRANS]
red_sensed -> red_sensed'

[SYS_INIT]
!drop_left
!drop_right

[SYS_TRANS]
# [s1] put the red cube in the left bin
red_sensed' -> drop_left'
# [s2] never use the left arm
!drop_left'
# [s3] only one arm at a time
!(drop_left' & drop_right')
# [s4] the arm is busy while dropping
arm_busy' <-> (drop_left' | drop_right')

[SYS_LIVENESS]
# [s5] keep the right arm moving
drop_right
"""


def test_core_names_the_two_conflicting_sentences():
    spec = read_structuredslugs(CONFLICT, "conflict.structuredslugs")
    result = synthesize(spec)
    assert not result.realizable
    assert result.core == ["[s1] put the red cube in the left bin", "[s2] never use the left arm"]
    assert result.explain().startswith(
        "unrealizable: `[s1] put the red cube in the left bin` and `[s2] never use the left arm` cannot both hold")
    cs = result.counterstrategy
    assert cs.kind == "deadlock"
    assert set(cs.blocked) == {"[s1] put the red cube in the left bin", "[s2] never use the left arm"}
    assert "no outputs satisfy" in cs.explain()


def test_dropping_any_core_member_is_realizable():
    spec = read_structuredslugs(CONFLICT, "conflict.structuredslugs")
    core = synthesize(spec).core
    keys = [k for k in spec.guarantees() if spec.conjunct_name(*k) in core]
    for k in keys:
        assert synthesize(spec.restrict_guarantees([x for x in keys if x != k]), want_strategy=False).realizable
    assert not synthesize(spec.restrict_guarantees(keys), want_core=False).realizable


LIVENESS = """\
[INPUT]
blocked

[OUTPUT]
go

[ENV_LIVENESS]
# [e1] the way is clear now and then
!blocked
# [e2] and blocked now and then
blocked

[SYS_TRANS]
# [s1] never go while blocked
blocked' -> !go'
# [s2] stay put after going
go -> !go'

[SYS_LIVENESS]
# [s3] go when the way is blocked
go & blocked
# [s4] reach the goal
go
"""


def test_liveness_conflict_gives_a_lasso_where_the_goal_never_holds():
    spec = read_structuredslugs(LIVENESS, "live.structuredslugs")
    result = synthesize(spec)
    assert not result.realizable
    assert result.core == ["[s1] never go while blocked", "[s3] go when the way is blocked"]
    cs = result.counterstrategy
    assert cs.kind == "liveness" and cs.goal == "[s3] go when the way is blocked"
    assert cs.loop_start is not None
    assert "never holds" in cs.explain()


def test_initial_conflict():
    text = "[OUTPUT]\nx\n[SYS_INIT]\n# [s1] start high\nx\n# [s2] start low\n!x\n"
    result = synthesize(read_structuredslugs(text, "init"))
    assert result.core == ["[s1] start high", "[s2] start low"]
    assert result.counterstrategy.kind == "init"
    assert "No initial outputs satisfy `[s1] start high` and `[s2] start low`" in result.counterstrategy.explain()


def test_unlabelled_guarantees_get_line_names():
    text = "[OUTPUT]\nx\n[SYS_TRANS]\nx'\n!x'\n"
    assert synthesize(read_structuredslugs(text, "t")).core == ["sys_trans line 4", "sys_trans line 5"]


def test_robotics_semantics_keeps_sys_init_out_of_the_core():
    text = "[INPUT]\na\n[OUTPUT]\nx\n[SYS_INIT]\n# [s0] start anywhere\nx | !x\n[SYS_TRANS]\n# [s1] x copies a\nx <-> a\n"
    spec = read_structuredslugs(text, "rob")
    assert synthesize(spec).realizable
    robot = synthesize(spec, robotics_init=True)
    assert not robot.realizable and robot.core == ["[s1] x copies a"]


def test_core_sentence_forms():
    assert core_sentence(["a"]) == "`a` cannot hold"
    assert core_sentence(["a", "b"]) == "`a` and `b` cannot both hold"
    assert core_sentence(["a", "b", "c"]) == "`a`, `b` and `c` cannot all hold"


@pytest.mark.parametrize("needed", [{3}, {0, 7}, {1, 2, 9}, set(range(10))])
def test_ddmin_finds_a_one_minimal_subset(needed):
    items = [("sys_trans", k) for k in range(10)]
    calls = []

    def fails(subset):
        calls.append(subset)
        return {k for _, k in subset} >= needed

    core = ddmin(items, fails)
    assert {k for _, k in core} == needed
    assert len(calls) < 60
