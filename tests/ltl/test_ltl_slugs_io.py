"""structuredslugs / slugsin reading and writing: labels, integers, round trips, sniffing."""
from __future__ import annotations

import glob
import os

import pytest

from ltl.errors import SpecError
from ltl.formula import Add, And, Bit, Compare, IntVar, Num, Or, Var, evaluate, parse_formula, parse_prefix
from ltl.slugs import load_spec, range_constraint, read_slugsin, read_structuredslugs, write_structuredslugs
from ltl.spec import Variable

BENCH = os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "benchmarks", "gr1")
BENCH = os.environ.get("GR1_BENCHMARKS", os.path.normpath(BENCH))
ALL_FILES = sorted(glob.glob(os.path.join(BENCH, "*", "*.slugsin")) + glob.glob(os.path.join(BENCH, "*", "*.structuredslugs")))

LABELLED = """\
[INPUT]
done
x: 0...5

[OUTPUT]
pick
count: 2...8

[ENV_INIT]
# [s0] nothing is done at first
!done

[SYS_INIT]
!pick
count = 2

[ENV_TRANS]
# [s1] done follows pick
pick -> done'
x' = x | x' = x + 1

[SYS_TRANS]
## [s2] drop it in the right bin
done' -> !pick'
# a comment separated by a blank line is not a label

count' <= count + 1

[SYS_LIVENESS]
# [s3] keep picking
pick
| ! done pick'
"""


def test_labels_attach_to_the_next_property_line_only():
    spec = read_structuredslugs(LABELLED, "robot.structuredslugs")
    assert [c.label for c in spec.env_init] == ["[s0] nothing is done at first"]
    assert [c.label for c in spec.sys_init] == [None, None]
    assert [c.label for c in spec.env_trans] == ["[s1] done follows pick", None]
    assert [c.label for c in spec.sys_trans] == ["[s2] drop it in the right bin", None]
    assert [c.label for c in spec.sys_liveness] == ["[s3] keep picking", None]
    assert spec.conjunct_name("sys_trans", 1) == "sys_trans line 27"
    assert spec.sys_trans[1].line == 27


def test_prefix_and_infix_lines_mix_in_structuredslugs():
    spec = read_structuredslugs(LABELLED, "robot.structuredslugs")
    assert spec.sys_liveness[1].formula == Or(parse_formula("!done"), Var("pick", True))
    assert spec.var("count") == Variable.integer("count", 2, 8)
    assert spec.env_trans[1].formula == parse_formula("x' = x | x' = x + 1")


def test_structuredslugs_round_trip_keeps_formulas_and_labels():
    spec = read_structuredslugs(LABELLED, "robot.structuredslugs")
    text = write_structuredslugs(spec)
    again = read_structuredslugs(text, "again")
    assert again == spec
    assert "# [s2] drop it in the right bin" in text
    assert "count: 2...8" in text


@pytest.mark.parametrize("path", ALL_FILES, ids=os.path.basename)
def test_every_benchmark_file_reads_and_round_trips(path):
    spec = load_spec(path)
    text = write_structuredslugs(spec)
    again = read_structuredslugs(text, "again")
    assert again == spec
    assert [c.label for c in again.sys_trans] == [c.label for c in spec.sys_trans]


def test_slugsin_integers_fold_from_bits_and_drop_their_range_lines():
    text = """\
[INPUT]
b@0.0.10
b@1
b@2
b@3

[OUTPUT]
c@0.2.8
c@1
c@2
d

[ENV_INIT]
## Variable limits: 0<=b<=10
| ! b@3 & ! b@2 | ! b@1 | ! b@0.0.10 0

[ENV_TRANS]
| ! b@3' & ! b@2' | ! b@1' | ! b@0.0.10' 0
| ! d b@1'

[SYS_INIT]
| ! c@2 | ! c@1 | ! c@0.2.8 0

[SYS_TRANS]
| ! c@2' | ! c@1' | ! c@0.2.8' 0
"""
    spec = read_slugsin(text, "ints.slugsin")
    assert spec.env_vars == (Variable.integer("b", 0, 10),)
    assert spec.sys_vars == (Variable.integer("c", 2, 8), Variable("d"))
    assert spec.env_init == () and spec.sys_init == () and spec.sys_trans == ()
    assert [c.formula for c in spec.env_trans] == [Or(parse_formula("!d"), Bit("b", 1, True))]
    # written as structuredslugs and read back: the same spec
    assert read_structuredslugs(write_structuredslugs(spec)) == spec


def test_slugsin_integer_without_range_lines_is_widened_to_its_bits():
    text = "[INPUT]\nb@0.0.10\nb@1\nb@2\nb@3\n[OUTPUT]\ny\n"
    spec = read_slugsin(text, "wide.slugsin")
    assert spec.env_vars == (Variable.integer("b", 0, 15),)


def test_range_constraint_matches_slugs_compiler_output():
    # slugs' doc/input_formats.md: "## Variable limits: 0<=b<=10"
    assert range_constraint(Variable.integer("b", 0, 10), False) == parse_prefix(
        "| ! b@3 & ! b@2 | ! b@1 | ! b@0.0.10 0")
    f = range_constraint(Variable.integer("c", 2, 8), True)
    for off in range(8):  # value - 2 < 7: not all three bits set
        bits = {i: bool((off >> i) & 1) for i in range(3)}
        assert evaluate(f, lambda atom: bits[atom.index]) == (off < 7)


@pytest.mark.parametrize("text, line, words", [
    ("[INPUT]\na\n[FOO]\n", 3, "unknown section"),
    ("a\n", 1, "outside any section"),
    ("[INPUT]\na\n[SYS_TRANS]\na &\n", 4, "end of line"),
    ("[INPUT]\na\na\n", 3, "declared twice"),
    ("[INPUT]\nx: 5...2\n", 2, "empty range"),
    ("[INPUT]\nx: 0..2\n", 2, "malformed declaration"),
    ("[INPUT]\na'\n", 2, "must not contain"),
    ("[OBSERVABLE_INPUT]\na\n", 1, "not supported"),
    ("[INPUT]\na\n[SYS_TRANS]\nb\n", 4, "undeclared variable 'b'"),
    ("[INPUT]\na\n[ENV_INIT]\na'\n", 4, "primed variable a'"),
    ("[OUTPUT]\nx: 0...3\n[SYS_TRANS]\nx = 7\n", 4, "outside the range"),
    ("\n\n# only comments\n", 1, "empty specification"),
])
def test_bad_structuredslugs_names_file_and_line(text, line, words):
    with pytest.raises(SpecError) as err:
        read_structuredslugs(text, "bad.structuredslugs")
    assert err.value.line == line
    assert words in err.value.reason
    assert str(err.value).startswith(f"bad.structuredslugs:{line}: ")


def test_bad_slugsin_bits():
    with pytest.raises(SpecError, match="out of order"):
        read_slugsin("[INPUT]\nb@1\n", "x.slugsin")
    with pytest.raises(SpecError, match="needs 4 bits"):
        read_slugsin("[INPUT]\nb@0.0.10\nb@1\n", "x.slugsin")
    with pytest.raises(SpecError, match="column"):
        read_slugsin("[INPUT]\na\n[SYS_TRANS]\na & a\n", "x.slugsin")  # infix is not slugsin


def test_load_spec_sniffs_the_format(tmp_path):
    p = tmp_path / "spec.txt"
    p.write_text("[INPUT]\nb@0.0.2\nb@1\n[ENV_INIT]\n| ! b@1 | ! b@0.0.2 0\n"
                 "[ENV_TRANS]\n| ! b@1' | ! b@0.0.2' 0\n")
    spec = load_spec(p)
    assert spec.env_vars == (Variable.integer("b", 0, 2),)
    assert spec.env_trans == ()
    q = tmp_path / "spec2.txt"
    q.write_text("[OUTPUT]\nn: 0...3\n[SYS_TRANS]\nn' = n + 1 | n = 3\n")
    assert load_spec(q).sys_trans[0].formula == Or(
        Compare("=", IntVar("n", True), Add(IntVar("n"), Num(1))), Compare("=", IntVar("n"), Num(3)))


def test_file_limits_are_checked_before_reading(tmp_path):
    big = tmp_path / "big.structuredslugs"
    with open(big, "wb") as fh:
        fh.truncate(5 * 1024 * 1024)
    with pytest.raises(SpecError, match="over the"):
        load_spec(big)
    with pytest.raises(SpecError, match="no such file"):
        load_spec(tmp_path / "missing.slugsin")
    binary = tmp_path / "b.slugsin"
    binary.write_bytes(b"[INPUT]\n\xff\xfe\n")
    with pytest.raises(SpecError, match="not UTF-8") as err:
        load_spec(binary)
    assert err.value.line == 2


def test_and_chains_from_prefix_lines_are_flat():
    spec = read_slugsin("[INPUT]\na\nb\nc\n[ENV_TRANS]\n& & a b c\n", "x")
    assert spec.env_trans[0].formula == And(Var("a"), Var("b"), Var("c"))
