"""Differential testing against omega on random small specs, plus checks of every artefact.

For each generated spec (at most 4 input and 4 output Booleans, random init, trans and
liveness) and semantics:

- the verdict equals omega's (``omega.games.gr1``, an independent solver);
- a realizable spec's explicit controller passes the independent checker, and the
  symbolic controller makes the same moves;
- an unrealizable spec's core is unrealizable (for us and for omega) and dropping any
  one member makes it realizable; its counterstrategy run is a real environment win.
"""
from __future__ import annotations

import itertools

from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from ltl.check import check_controller, holds_on_lasso
from ltl.controller import ExplicitController, SymbolicController
from ltl.formula import Always, And, Const, Eventually, evaluate
from ltl.spec import Spec
from ltl.synthesis import synthesize

from omega_bridge import omega_realizable
from random_specs import small_specs


def realizable(spec: Spec, robotics: bool) -> bool:
    return synthesize(spec, robotics_init=robotics, want_strategy=False, want_core=False).realizable


def core_spec(spec: Spec, core: list[str], robotics: bool) -> Spec:
    """The spec with only the core's guarantees (robotics semantics keeps sys_init)."""
    keep = [k for k in spec.guarantees()
            if spec.conjunct_name(*k) in core or (robotics and k[0] == "sys_init")]
    return spec.restrict_guarantees(keep)


def _holds(spec: Spec, section: str, cur, nxt=None) -> bool:
    def value(atom):
        return (nxt if atom.primed else cur)[atom.name]
    return all(evaluate(c.formula, value) for c in spec.section(section))


def assert_counterstrategy_wins(spec: Spec, cs, robotics: bool) -> None:
    """The run obeys the assumptions and the core's guarantees, and the environment wins it."""
    steps = list(cs.steps)
    assert steps
    first = steps[0]
    assert _holds(spec, "env_init", first)
    if cs.kind == "init":
        # no initial outputs satisfy sys_init for these inputs
        for outs in itertools.product([False, True], repeat=len(spec.outputs)):
            assert not _holds(spec, "sys_init", {**first, **dict(zip(spec.outputs, outs))})
        return
    assert _holds(spec, "sys_init", first)
    if robotics:
        assert _holds(spec, "env_init", first) and _holds(spec, "sys_init", first)
    full = steps[:-1] if cs.kind == "deadlock" else steps
    for a, b in zip(full, full[1:]):
        assert _holds(spec, "env_trans", a, b)
        assert _holds(spec, "sys_trans", a, b)
    if cs.kind == "deadlock":
        last, nxt_in = full[-1], steps[-1]
        assert _holds(spec, "env_trans", last, nxt_in)
        for outs in itertools.product([False, True], repeat=len(spec.outputs)):
            assert not _holds(spec, "sys_trans", last, {**nxt_in, **dict(zip(spec.outputs, outs))})
        return
    assert cs.kind == "liveness", cs.kind
    loop = cs.loop_start
    assert loop is not None
    trans = And.of(*[c.formula for c in spec.env_trans + spec.sys_trans], Const(True))
    assert holds_on_lasso(Always(trans), steps, loop)
    for c in spec.env_liveness:
        assert holds_on_lasso(Always(Eventually(c.formula)), steps, loop)
    goal = next(c.formula for i, c in enumerate(spec.sys_liveness)
                if spec.conjunct_name("sys_liveness", i) == cs.goal)
    assert not holds_on_lasso(Always(Eventually(goal)), steps, loop)


def assert_same_moves(spec: Spec, explicit: ExplicitController, symbolic: SymbolicController, seed: int) -> None:
    """Drive both controllers along the explicit machine's transitions (a random walk)."""
    import random
    rng = random.Random(seed)
    if not explicit.initial:  # robotics semantics with no allowed initial state
        return
    start = explicit.initial[rng.randrange(len(explicit.initial))]
    vals = explicit.valuation(start)
    ins = {n: vals[n] for n in spec.inputs}
    outs = {n: vals[n] for n in spec.outputs}
    if explicit.semantics == "robotics":
        assert explicit.reset(ins, outs) == symbolic.reset(ins, outs)
    else:
        assert explicit.reset(ins) == symbolic.reset(ins)
    for _ in range(12):
        succ = explicit.nodes[explicit.current].succ
        if not succ:
            break
        nxt = explicit.valuation(succ[rng.randrange(len(succ))])
        ins = {n: nxt[n] for n in spec.inputs}
        assert explicit.step(ins) == symbolic.step(ins)


@settings(max_examples=520, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(small_specs(), st.booleans())
def test_verdicts_agree_with_omega_and_artefacts_are_correct(spec: Spec, robotics: bool) -> None:
    result = synthesize(spec, robotics_init=robotics)
    assert result.realizable == omega_realizable(spec, robotics)
    event("realizable" if result.realizable else "unrealizable")
    if result.realizable:
        ctrl = result.controller
        assert isinstance(ctrl, ExplicitController)
        verdict = check_controller(spec, ctrl)
        assert verdict.ok, verdict.reason
        again = synthesize(spec, robotics_init=robotics, explicit_limit=0)
        assert isinstance(again.controller, SymbolicController)
        assert_same_moves(spec, ctrl, again.controller, seed=len(spec.sys_trans))
    else:
        core = result.core
        assert core, "an unrealizable spec names at least one guarantee"
        small = core_spec(spec, core, robotics)
        assert not realizable(small, robotics)
        assert not omega_realizable(small, robotics)
        for name in core:
            fewer = core_spec(spec, [c for c in core if c != name], robotics)
            assert realizable(fewer, robotics), f"dropping {name} keeps the core unrealizable"
        assert_counterstrategy_wins(small, result.counterstrategy, robotics)
