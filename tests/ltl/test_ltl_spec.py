"""Spec well-formedness: which variables and primes each section may use, literal ranges."""
from __future__ import annotations

import pytest

from ltl.errors import SpecError
from ltl.formula import parse_formula
from ltl.spec import Conjunct, Spec, Variable

INS = [Variable("a"), Variable.integer("n", 0, 3)]
OUTS = [Variable("y"), Variable.integer("m", 1, 6)]


def spec_with(section: str, text: str) -> Spec:
    return Spec(INS, OUTS, **{section: [Conjunct(parse_formula(text), "[s1]", 7)]}, source="t.structuredslugs")


@pytest.mark.parametrize("section, text", [
    ("env_init", "a & n = 2"),
    ("sys_init", "a -> y & m = 1"),
    ("env_trans", "y -> a' & n' = n"),
    ("sys_trans", "a' -> y' & m' = m + 1"),
    ("env_liveness", "a | y'"),  # slugs allows next outputs in env liveness
    ("sys_liveness", "y' & m = 6"),
    ("sys_trans", "m < 7 | m > 0"),  # one step outside the range is a tautology, allowed
    ("sys_trans", "n@1' & m@2"),
])
def test_allowed_uses(section, text):
    spec_with(section, text)


@pytest.mark.parametrize("section, text, words", [
    ("env_init", "a'", "primed variable a' in env_init"),
    ("sys_init", "y'", "primed variable y' in sys_init"),
    ("env_init", "y", "env_init may only mention inputs"),
    ("env_trans", "y'", "primed output y' in env_trans"),
    ("sys_trans", "z", "undeclared variable 'z'"),
    ("sys_trans", "n", "integer (0...3) used as a condition"),
    ("sys_trans", "y + 1 = 2", "Boolean used as a number"),
    ("sys_trans", "m = 7", "integer literal 7 is outside the range 1...6 of m"),
    ("sys_trans", "0 != m", "integer literal 0 is outside the range 1...6"),
    ("sys_trans", "n < 9", "outside the range 0...3"),
    ("sys_trans", "G a", "temporal operator"),
    ("sys_liveness", "a U y", "temporal operator"),
    ("sys_trans", "X a'", "nested next"),
    ("sys_trans", "n@2", "n has only 2 bits"),
    ("sys_trans", "a@0", "a is a Boolean, it has no bits"),
])
def test_rejected_uses_name_file_and_line(section, text, words):
    with pytest.raises(SpecError) as err:
        spec_with(section, text)
    assert words in err.value.reason
    assert str(err.value).startswith("t.structuredslugs:7: ")


def test_next_operator_is_normalised_to_primes():
    spec = spec_with("sys_trans", "X (y & m = 2)")
    assert spec.sys_trans[0].formula == parse_formula("y' & m' = 2")
    assert spec.sys_trans[0].label == "[s1]"


@pytest.mark.parametrize("vars_, words", [
    ([Variable("a"), Variable("a")], "declared twice"),
    ([Variable("bad name")], "invalid variable name"),
    ([Variable("X")], "invalid variable name"),
    ([Variable.integer("w", 3, 1)], "empty range"),
    ([Variable.integer("w", 0, 2**40)], "too large"),
])
def test_bad_declarations(vars_, words):
    with pytest.raises(SpecError, match=words):
        Spec(vars_, [])


def test_equality_ignores_lines_and_source():
    f = parse_formula("a")
    s1 = Spec(INS, OUTS, env_init=[Conjunct(f, "x", 3)], source="one")
    s2 = Spec(INS, OUTS, env_init=[Conjunct(f, "x", 9)], source="two")
    assert s1 == s2
    assert Spec(INS, OUTS, env_init=[Conjunct(f, "y", 3)]) != s1


def test_restrict_guarantees_keeps_assumptions():
    spec = Spec(INS, OUTS, env_trans=[parse_formula("a'")], sys_trans=[parse_formula("y'"), parse_formula("!y'")],
                sys_liveness=[parse_formula("y")])
    small = spec.restrict_guarantees([("sys_trans", 1)])
    assert small.env_trans == spec.env_trans
    assert [c.formula for c in small.sys_trans] == [parse_formula("!y'")]
    assert small.sys_liveness == ()
    assert spec.conjunct_name("sys_trans", 1) == "sys_trans #2"
