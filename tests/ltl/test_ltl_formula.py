"""Formula trees: infix and prefix parsing, printing, round trips, precedence and errors."""
from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ltl.errors import FormulaSyntaxError
from ltl.formula import (FALSE, MAX_DEPTH, TRUE, Add, Always, And, Bit, Compare, Eventually, Iff, Implies, IntVar,
                         Next, Not, Num, Or, Until, Var, Xor, evaluate, has_sharing, iter_nodes, parse_formula,
                         parse_prefix, push_next, to_infix, to_prefix)

a, b, c, d = (Var(n) for n in "abcd")


@pytest.mark.parametrize("text, expected", [
    ("a & b | c", Or(And(a, b), c)),
    ("a | b ^ c", Xor(Or(a, b), c)),  # slugs: ^ binds weaker than |
    ("a -> b -> c", Implies(a, Implies(b, c))),
    ("a <-> b -> c", Iff(a, Implies(b, c))),
    ("!a & b", And(Not(a), b)),
    ("! x = 3", Not(Compare("=", IntVar("x"), Num(3)))),
    ("x' = x + 1", Compare("=", IntVar("x", True), Add(IntVar("x"), Num(1)))),
    ("a U b & c", And(Until(a, b), c)),
    ("G F a", Always(Eventually(a))),
    ("[]<> a", Always(Eventually(a))),
    ("X (a & b)", Next(And(a, b))),
    ("next(a)", Next(a)),
    ("(a & b)'", Next(And(a, b))),
    ("a && b || c", Or(And(a, b), c)),
    ("a /\\ b \\/ c", Or(And(a, b), c)),
    ("a --> b <--> c", Iff(Implies(a, b), c)),
    ("~a", Not(a)),
    ("x@1 & y@0.0.3'", And(Bit("x", 1), Bit("y", 0, True))),
    ("x == 2", Compare("=", IntVar("x"), Num(2))),
    ("TRUE | FALSE", Or(TRUE, FALSE)),
    ("a & b & c & d", And(a, b, c, d)),
])
def test_infix_parses_with_slugs_precedence(text, expected):
    assert parse_formula(text) == expected


def test_nary_connectives_are_flat():
    assert And(And(a, b), And(c, d)).args == (a, b, c, d)
    assert parse_formula("(a & b) & (c & d)") == And(a, b, c, d)
    assert Or.of(a) is a


@pytest.mark.parametrize("text, col, words", [
    ("a &", 4, "end of line"),
    ("a b", 3, "unexpected 'b'"),
    ("x = 3 = 4", 7, "do not chain"),
    ("(a", 3, "expected ')'"),
    ("a # c", 3, "'#'"),
    ("x - 1 = 2", 3, "only +"),
    ("a''", 3, "primed twice"),
    ("a W b", 3, "weak until"),
    ("x + 1", 1, "integer expression is used as a condition"),
    ("(a & b) = 1", 9, "condition is used as a number"),
    ("F", 2, "end of line"),
])
def test_infix_errors_name_the_column(text, col, words):
    with pytest.raises(FormulaSyntaxError) as err:
        parse_formula(text)
    assert err.value.column == col
    assert words in str(err.value)


def test_deep_nesting_is_rejected_not_a_recursion_error():
    with pytest.raises(FormulaSyntaxError, match="nested"):
        parse_formula("(" * (MAX_DEPTH + 5) + "a" + ")" * (MAX_DEPTH + 5))
    with pytest.raises(FormulaSyntaxError, match="nested"):
        parse_formula(" <-> ".join(["a"] * (MAX_DEPTH + 5)))
    with pytest.raises(FormulaSyntaxError, match="nested"):
        parse_prefix("! " * 100_000 + "a")


def test_long_prefix_chains_flatten_instead_of_recursing():
    f = parse_prefix("& " * 5000 + " ".join(f"v{k}" for k in range(5001)))
    assert isinstance(f, And) and len(f.args) == 5001 and f.depth == 2


def test_huge_literal_is_rejected():
    with pytest.raises(FormulaSyntaxError, match="larger"):
        parse_formula("x = 99999999999999999999")


# ---------------------------------------------------------------- generated round trips

names = st.sampled_from(["a", "b", "c", "door.open", "_x1"])
ints = st.sampled_from(["n", "m"])


def terms():
    leaf = st.one_of(st.builds(IntVar, ints, st.booleans()), st.builds(Num, st.integers(0, 40)))
    return st.recursive(leaf, lambda t: st.builds(Add, t, t), max_leaves=4)


def formulas():
    leaf = st.one_of(
        st.builds(Var, names, st.booleans()),
        st.builds(Bit, ints, st.integers(0, 3), st.booleans()),
        st.sampled_from([TRUE, FALSE]),
        st.builds(Compare, st.sampled_from(["=", "!=", "<", "<=", ">", ">="]), terms(), terms()),
    )

    def extend(ch):
        two = st.tuples(ch, ch)
        return st.one_of(
            st.builds(Not, ch), two.map(lambda t: And(*t)), two.map(lambda t: Or(*t)),
            two.map(lambda t: Xor(*t)), two.map(lambda t: Implies(*t)), two.map(lambda t: Iff(*t)),
            two.map(lambda t: Until(*t)), st.builds(Always, ch), st.builds(Eventually, ch), st.builds(Next, ch),
        )
    return st.recursive(leaf, extend, max_leaves=12)


@settings(max_examples=400, deadline=None, derandomize=True)
@given(formulas())
def test_printed_infix_reads_back_equal(f):
    assert parse_formula(str(f)) == f


def boolean_formulas():
    leaf = st.one_of(st.builds(Var, names, st.booleans()), st.sampled_from([TRUE, FALSE]))

    def extend(ch):
        two = st.tuples(ch, ch)
        return st.one_of(st.builds(Not, ch), two.map(lambda t: And(*t)), two.map(lambda t: Or(*t)),
                         two.map(lambda t: Xor(*t)))
    return st.recursive(leaf, extend, max_leaves=12)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(boolean_formulas())
def test_printed_prefix_reads_back_equal(f):
    assert parse_prefix(to_prefix(f)) == f


def test_memory_buffers_share_and_print_back_as_buffers():
    # slugs' own example: x + 1 <= 2 for x: 0...3 (doc/input_formats.md)
    text = ("$ 5 ^ 1 x@0.0.3 & 1 x@0.0.3 ^ x@1 ? 1 & x@1 ? 1 & ! ? 3 | & ! ? 2 1 & | 1 ! ? 2 "
            "| & ! ? 0 0 & | 0 ! ? 0 1")
    f = parse_prefix(text)
    assert has_sharing(f)
    out = to_prefix(f)
    assert out.startswith("$ ")
    assert parse_prefix(out) == f

    def value_for(x):
        return lambda atom: bool((x >> atom.index) & 1)
    assert [evaluate(f, value_for(x)) for x in range(4)] == [x + 1 <= 2 for x in range(4)]


def test_recall_errors():
    with pytest.raises(FormulaSyntaxError, match="outside a memory buffer"):
        parse_prefix("& ? 0 a")
    with pytest.raises(FormulaSyntaxError, match="not been stored"):
        parse_prefix("$ 2 a ? 1")
    with pytest.raises(FormulaSyntaxError, match="premature"):
        parse_prefix("& a")
    with pytest.raises(FormulaSyntaxError, match="stray"):
        parse_prefix("a b")


def test_push_next_primes_atoms_and_rejects_nested_next():
    assert push_next(parse_formula("X (a & !b')".replace("b'", "b"))) == And(Var("a", True), Not(Var("b", True)))
    assert push_next(parse_formula("X (x = 2)")) == Compare("=", IntVar("x", True), Num(2))
    with pytest.raises(FormulaSyntaxError, match="nested next"):
        push_next(parse_formula("X a'"))


def test_sharing_is_walked_once():
    f = a
    for _ in range(60):  # 2**60 paths, 61 nodes
        f = Or(And(f, b), And(f, c))
    assert len(list(iter_nodes(f))) < 200
    assert evaluate(f, lambda atom: atom.name in "ab") is True


def test_formulas_are_immutable_and_hashable():
    f = parse_formula("a & b")
    with pytest.raises(AttributeError):
        f.args = ()  # type: ignore[misc]
    assert {f: 1}[parse_formula("a & b")] == 1
    assert to_infix(parse_formula("!(a | b)")) == "!(a | b)"
