"""The independent checker: mutants of synthesized controllers against a brute-force re-check.

The brute-force verdict shares nothing with :mod:`ltl.check` either: it enumerates every
input valuation (at most 2**4 here), evaluates formulas with the reference evaluator
:func:`ltl.formula.evaluate`, and finds fair cycles by pairwise reachability instead of
Tarjan's algorithm.
"""
from __future__ import annotations

import itertools
import random

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ltl.check import check_controller, holds_on_lasso
from ltl.controller import ExplicitController, Node
from ltl.formula import FALSE, TRUE, Always, Eventually, Next, Var, evaluate, parse_formula
from ltl.slugs import read_structuredslugs
from ltl.spec import Spec
from ltl.synthesis import synthesize

from random_specs import small_specs


def brute_force_ok(spec: Spec, ctrl: ExplicitController, robotics: bool) -> bool:
    names = spec.inputs + spec.outputs

    def holds(section, cur, nxt=None):
        def value(atom):
            return (nxt if atom.primed else cur)[atom.name]
        return all(evaluate(c.formula, value) for c in spec.section(section))

    def goal(f, cur, nxt):
        return evaluate(f, lambda atom: (nxt if atom.primed else cur)[atom.name])

    vals = [dict(zip(names, n.values)) for n in ctrl.nodes]
    inputs_all = [dict(zip(spec.inputs, bits)) for bits in itertools.product([False, True], repeat=len(spec.inputs))]
    outputs_all = [dict(zip(spec.outputs, bits)) for bits in itertools.product([False, True], repeat=len(spec.outputs))]
    # initial coverage
    starts = []
    if robotics:
        for x in inputs_all:
            for y in outputs_all:
                s = {**x, **y}
                if holds("env_init", s) and holds("sys_init", s):
                    match = [k for k in ctrl.initial if vals[k] == s]
                    if not match:
                        return False
                    starts += match
    else:
        for x in inputs_all:
            if not holds("env_init", x):
                continue
            match = [k for k in ctrl.initial if {n: vals[k][n] for n in spec.inputs} == x]
            if not match:
                return False
            for k in match:
                if not holds("sys_init", vals[k]):
                    return False
            starts += match
    # reachable part and safety
    seen = set(starts)
    todo = list(starts)
    edges: list[tuple[int, int]] = []
    while todo:
        u = todo.pop()
        for x in inputs_all:
            if not holds("env_trans", vals[u], x):
                continue
            succ = [v for v in ctrl.nodes[u].succ if {n: vals[v][n] for n in spec.inputs} == x]
            if not succ:
                return False
            for v in succ:
                if not holds("sys_trans", vals[u], vals[v]):
                    return False
                edges.append((u, v))
                if v not in seen:
                    seen.add(v)
                    todo.append(v)
    # liveness: a cycle avoiding some goal that meets every env goal
    env_goals = [c.formula for c in spec.env_liveness] or [TRUE]
    sys_goals = [c.formula for c in spec.sys_liveness] or [TRUE]
    for g in sys_goals:
        sub = [(u, v) for u, v in edges if not goal(g, vals[u], vals[v])]
        reach = {u: {u} for u in seen}
        changed = True
        while changed:  # transitive closure, one edge at a time
            changed = False
            for u in seen:
                for a, b in sub:
                    if a in reach[u] and b not in reach[u]:
                        reach[u].add(b)
                        changed = True
        for u in seen:
            cls = {v for v in seen if v in reach[u] and u in reach[v]}
            inner = [(a, b) for a, b in sub if a in cls and b in cls]
            if inner and all(any(goal(e, vals[a], vals[b]) for a, b in inner) for e in env_goals):
                return False
    return True


def mutants(ctrl: ExplicitController, rng: random.Random, count: int):
    """(kind, mutant) pairs: a dropped transition, a flipped output, a redirected transition."""
    n_in = len(ctrl.input_vars)
    out = []
    if not ctrl.nodes:
        return out
    for _ in range(count):
        nodes = list(ctrl.nodes)
        initial = list(ctrl.initial)
        kind = rng.choice(["drop", "flip", "redirect"])
        k = rng.randrange(len(nodes))
        node = nodes[k]
        if kind == "drop" and node.succ:
            s = list(node.succ)
            s.pop(rng.randrange(len(s)))
            nodes[k] = Node(node.values, node.rank, tuple(s))
        elif kind == "flip" and ctrl.output_vars:
            vals = list(node.values)
            j = n_in + rng.randrange(len(ctrl.output_vars))
            vals[j] = not vals[j]
            nodes[k] = Node(tuple(vals), node.rank, node.succ)
        elif kind == "redirect" and node.succ:
            s = list(node.succ)
            i = rng.randrange(len(s))
            same = [t for t in range(len(nodes)) if nodes[t].values[:n_in] == nodes[s[i]].values[:n_in]]
            s[i] = rng.choice(same)
            nodes[k] = Node(node.values, node.rank, tuple(s))
        else:
            continue
        out.append((kind, ExplicitController(ctrl.input_vars, ctrl.output_vars, nodes, initial,
                                             ctrl.semantics, ctrl.goals, ctrl.spec)))
    return out


VERDICTS: dict[str, set[bool]] = {"drop": set(), "flip": set(), "redirect": set()}


@settings(max_examples=150, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(small_specs(), st.booleans(), st.integers(0, 2**16))
def test_checker_verdict_on_mutants_equals_brute_force(spec, robotics, seed):
    result = synthesize(spec, robotics_init=robotics, want_core=False)
    if not result.realizable:
        return
    ctrl = result.controller
    assert check_controller(spec, ctrl).ok
    assert brute_force_ok(spec, ctrl, robotics)
    for kind, mutant in mutants(ctrl, random.Random(seed), 4):
        verdict = check_controller(spec, mutant)
        assert verdict.ok == brute_force_ok(spec, mutant, robotics), (kind, verdict.reason)
        VERDICTS[kind].add(verdict.ok)
        if not verdict.ok and verdict.loop_start is not None:
            _assert_counterexample_lasso(spec, verdict)


def test_mutants_covered_both_verdicts():
    """Runs after the hypothesis test in this module: some mutants stay correct, some do not."""
    assert VERDICTS["flip"] == {True, False}
    assert VERDICTS["redirect"] == {True, False}
    assert False in VERDICTS["drop"]


def _assert_counterexample_lasso(spec, verdict):
    """A liveness counterexample is a run that keeps env_trans and every env goal but not some sys goal."""
    run, loop = verdict.run, verdict.loop_start
    from ltl.formula import And
    trans = [c.formula for c in spec.env_trans] + [TRUE]
    assert holds_on_lasso(Always(And.of(*trans)), run, loop)
    for c in spec.env_liveness:
        assert holds_on_lasso(Always(Eventually(c.formula)), run, loop)
    assert not all(holds_on_lasso(Always(Eventually(c.formula)), run, loop) for c in spec.sys_liveness)


# ---------------------------------------------------------------- hand-made cases

ROBOT = """\
[INPUT]
done
[OUTPUT]
pick
[ENV_INIT]
!done
[ENV_TRANS]
# [a1] done follows pick
done' <-> pick
[SYS_INIT]
!pick
[SYS_LIVENESS]
# [g1] get things done
done
"""


def _machine(spec, table, initial=(0,)):
    nodes = [Node(tuple(v), 0, tuple(s)) for v, s in table]
    return ExplicitController(spec.env_vars, spec.sys_vars, nodes, initial, "slugs", 1, spec)


def test_correct_hand_made_controller():
    spec = read_structuredslugs(ROBOT, "robot")
    # (done, pick): 0:(F,F) -> 1:(F,T) -> 2:(T,F) -> 1
    ctrl = _machine(spec, [((False, False), [1]), ((False, True), [2]), ((True, False), [1])])
    r = check_controller(spec, ctrl)
    assert r.ok and r.states == 3 and r.transitions == 3


def test_lazy_controller_fails_liveness_with_a_lasso():
    spec = read_structuredslugs(ROBOT, "robot")
    ctrl = _machine(spec, [((False, False), [0])])
    r = check_controller(spec, ctrl)
    assert not r.ok
    assert "`g1] get things done`" not in r.reason and "`[g1] get things done` never holds" in r.reason
    assert r.loop_start == 0 and r.run == [{"done": False, "pick": False}]


def test_missing_move_and_bad_move_and_missing_init_are_reported():
    spec = read_structuredslugs(ROBOT, "robot")
    missing = _machine(spec, [((False, False), [])])
    r = check_controller(spec, missing)
    assert not r.ok and "no move for the next inputs done=0" in r.reason
    spec2 = read_structuredslugs(ROBOT.replace("[SYS_LIVENESS]", "[SYS_TRANS]\n# [s1] never pick twice\n"
                                               "pick -> !pick'\n[SYS_LIVENESS]"), "robot")
    bad = _machine(spec2, [((False, False), [1]), ((False, True), [2]), ((True, True), [2])])
    r = check_controller(spec2, bad)
    assert not r.ok and "from state 1 to 2 violates `[s1] never pick twice`" in r.reason
    assert r.run == [{"done": False, "pick": False}, {"done": False, "pick": True}, {"done": True, "pick": True}]
    spec3 = read_structuredslugs(ROBOT.replace("!done\n[ENV_TRANS]", "TRUE\n[ENV_TRANS]"), "robot")
    r = check_controller(spec3, _machine(spec3, [((False, False), [1]), ((False, True), [2]),
                                                 ((True, False), [1])]))
    assert not r.ok and "no initial state for the allowed initial inputs done=1" in r.reason


def test_twenty_input_bits_are_counted_not_enumerated():
    """Cubes that arrive in order and stay sensed: 20 input bits, two allowed next inputs per state."""
    n = 20
    ins = "\n".join(f"s{k}" for k in range(n))
    stay = "\n".join(f"s{k} -> s{k}'" for k in range(n))
    order = "\n".join(f"s{k}' -> s{k - 1}" + (f" | s{k}" if k else "") for k in range(1, n))
    one = "\n".join(f"!s{k} & s{k}' -> (" + " & ".join(f"(s{j} <-> s{j}')" for j in range(n) if j != k) + ")"
                    for k in range(n))
    text = (f"[INPUT]\n{ins}\n[OUTPUT]\nack\n[ENV_INIT]\n" + "\n".join(f"!s{k}" for k in range(n)) +
            f"\n[ENV_TRANS]\n{stay}\n{order}\n{one}\n[SYS_TRANS]\nack' <-> s0'\n[SYS_LIVENESS]\nack | !s0\n")
    spec = read_structuredslugs(text, "sensors")
    result = synthesize(spec)
    assert result.realizable and result.states == n + 1
    verdict = check_controller(spec, result.controller)
    assert verdict.ok, verdict.reason
    assert verdict.transitions == 2 * n + 1
    # dropping the transition for the next arrival is found without enumerating 2**20 inputs
    nodes = list(result.controller.nodes)
    nodes[0] = Node(nodes[0].values, nodes[0].rank, nodes[0].succ[:1])
    broken = ExplicitController(spec.env_vars, spec.sys_vars, nodes, result.controller.initial, "slugs", 1, spec)
    r = check_controller(spec, broken)
    assert not r.ok and "no move for the next inputs" in r.reason


def test_holds_on_lasso_basics():
    run = [{"a": False}, {"a": True}, {"a": False}]
    assert holds_on_lasso(Always(Eventually(Var("a"))), run, 1)
    assert not holds_on_lasso(Always(Eventually(Var("a"))), run, 2)
    assert holds_on_lasso(Next(Var("a")), run, 0)
    assert holds_on_lasso(parse_formula("!a U a"), run, 0)
    assert not holds_on_lasso(parse_formula("a U FALSE"), run, 0)
    assert holds_on_lasso(parse_formula("a'"), run, 0)
    assert not holds_on_lasso(FALSE, run, 0)
