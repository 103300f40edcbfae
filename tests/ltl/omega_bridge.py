"""Translate an ``ltl.spec.Spec`` into an ``omega`` GR(1) game (the test and bench oracle).

omega (tulip-control) is an independent GR(1) solver on ``dd``. This translation lives
with the tests and the benchmark only; the ``ltl`` package never imports omega. Goals
must be state predicates (omega's ``[]<>`` / ``<>[]`` lists), so specs with primed
liveness formulas are not translatable.
"""
from __future__ import annotations

import contextlib
import io

from ltl.formula import (Add, And, Bit, Compare, Const, Formula, Iff, Implies, IntVar, Not, Num, Or, Var, Xor,
                         iter_nodes)
from ltl.spec import Spec


def tla(f: Formula) -> str:
    """omega's TLA+-like syntax for a temporal-free formula."""
    memo: dict[int, str] = {}
    for node in iter_nodes(f):
        k = [memo[id(c)] for c in node.children()]
        if isinstance(node, Const):
            s = "TRUE" if node.value else "FALSE"
        elif isinstance(node, (Var, IntVar)):
            s = node.name + ("'" if node.primed else "")
        elif isinstance(node, Bit):
            raise ValueError("bits are not translated")
        elif isinstance(node, Num):
            s = str(node.value)
        elif isinstance(node, Add):
            s = f"({k[0]} + {k[1]})"
        elif isinstance(node, Compare):
            op = {"!=": "#"}.get(node.op, node.op)
            s = f"({k[0]} {op} {k[1]})"
        elif isinstance(node, Not):
            s = f"(~ {k[0]})"
        elif isinstance(node, And):
            s = "(" + r" /\ ".join(k) + ")"
        elif isinstance(node, Or):
            s = "(" + r" \/ ".join(k) + ")"
        elif isinstance(node, Xor):
            s = k[0]
            for x in k[1:]:
                s = f"(~ ({s} <=> {x}))"
        elif isinstance(node, Implies):
            s = f"({k[0]} => {k[1]})"
        elif isinstance(node, Iff):
            s = f"({k[0]} <=> {k[1]})"
        else:
            raise ValueError(f"cannot translate {type(node).__name__}")
        memo[id(node)] = s
    return memo[id(f)]


def _conj(aut, parts: list[str]):
    """Conjunction built in BDD space (one long expression overflows omega's parser)."""
    u = aut.true
    for p in parts:
        u &= aut.add_expr(p)
    return u


def to_omega(spec: Spec, robotics_init: bool = False):
    """An ``omega.symbolic.temporal.Automaton`` for ``spec`` with slugs' semantics."""
    from omega.symbolic import temporal as trl

    aut = trl.Automaton()
    decl = {v.name: ("bool" if v.is_bool else (v.lo, v.hi)) for v in spec.variables}
    aut.declare_variables(**decl)
    aut.varlist["env"] = list(spec.inputs)
    aut.varlist["sys"] = list(spec.outputs)
    aut.prime_varlists()

    def ranges(vars_, primed: bool) -> list[str]:
        p = "'" if primed else ""
        return [f"({v.lo} <= {v.name}{p}) /\\ ({v.name}{p} <= {v.hi})" for v in vars_ if not v.is_bool]

    env_init = [tla(c.formula) for c in spec.env_init] + ranges(spec.env_vars, False)
    sys_init = [tla(c.formula) for c in spec.sys_init] + ranges(spec.sys_vars, False)
    env_trans = [tla(c.formula) for c in spec.env_trans] + ranges(spec.env_vars, True)
    sys_trans = [tla(c.formula) for c in spec.sys_trans] + ranges(spec.sys_vars, True)
    if robotics_init:
        aut.init["env"] = _conj(aut, env_init + sys_init)
        aut.init["sys"] = aut.true
        aut.qinit = r"\A \A"
    else:
        aut.init["env"] = _conj(aut, env_init)
        aut.init["sys"] = _conj(aut, sys_init)
        aut.qinit = r"\A \E"
    aut.action["env"] = _conj(aut, env_trans)
    aut.action["sys"] = _conj(aut, sys_trans)
    env_live = [tla(c.formula) for c in spec.env_liveness] or ["TRUE"]
    sys_live = [tla(c.formula) for c in spec.sys_liveness] or ["TRUE"]
    aut.win["<>[]"] = aut.bdds_from(*[f"~ ({e})" for e in env_live])
    aut.win["[]<>"] = aut.bdds_from(*sys_live)
    aut.moore = False
    aut.plus_one = False
    return aut


def omega_realizable(spec: Spec, robotics_init: bool = False) -> bool:
    """omega's verdict (its solver prints on unrealizability; that output is swallowed)."""
    from omega.games import gr1

    aut = to_omega(spec, robotics_init)
    with contextlib.redirect_stdout(io.StringIO()):
        z, _, _ = gr1.solve_streett_game(aut)
        return bool(gr1.is_realizable(z, aut))
