"""Hypothesis strategies for small random GR(1) specs (Booleans only; goals are state-based
unless ``transition_goals`` lets them mention next values, as slugs allows).

Used by the differential tests against omega and by the checker's mutation tests. Each
conjunct gets a label ``[sN]`` so cores can be compared by name.
"""
from __future__ import annotations

from hypothesis import strategies as st

from ltl.formula import And, Formula, Iff, Implies, Not, Or, Var, Xor
from ltl.spec import Conjunct, Spec, Variable


def formulas(atoms: list[Formula], max_leaves: int = 5) -> st.SearchStrategy[Formula]:
    leaves = st.sampled_from(atoms)

    def extend(children):
        return st.one_of(
            children.map(Not),
            st.tuples(children, children).map(lambda t: And(*t)),
            st.tuples(children, children).map(lambda t: Or(*t)),
            st.tuples(children, children).map(lambda t: Implies(*t)),
            st.tuples(children, children).map(lambda t: Iff(*t)),
            st.tuples(children, children).map(lambda t: Xor(*t)),
        )

    return st.recursive(leaves, extend, max_leaves=max_leaves)


@st.composite
def small_specs(draw, max_in: int = 4, max_out: int = 4, transition_goals: bool = False) -> Spec:
    n_in = draw(st.integers(0, max_in))
    n_out = draw(st.integers(1, max_out))
    ins = [f"a{k}" for k in range(n_in)]
    outs = [f"y{k}" for k in range(n_out)]
    cur_in = [Var(n) for n in ins]
    cur_all = cur_in + [Var(n) for n in outs]
    nxt_in = [Var(n, True) for n in ins]
    nxt_all = nxt_in + [Var(n, True) for n in outs]
    counter = iter(range(1000))

    def section(atoms: list[Formula], lo: int, hi: int) -> list[Conjunct]:
        if not atoms:
            return []
        k = draw(st.integers(lo, hi))
        return [Conjunct(draw(formulas(atoms)), f"[s{next(counter)}]") for _ in range(k)]

    return Spec(
        [Variable(n) for n in ins], [Variable(n) for n in outs],
        env_init=section(cur_in, 0, 2),
        sys_init=section(cur_all, 0, 2),
        env_trans=section(cur_all + nxt_in, 0, 2),
        sys_trans=section(cur_all + nxt_all, 0, 3),
        env_liveness=section(cur_all + nxt_all if transition_goals else cur_all, 0, 2),
        sys_liveness=section(cur_all + nxt_all if transition_goals else cur_all, 0, 2),
    )
