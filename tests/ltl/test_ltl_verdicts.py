"""Every benchmark verdict the README lists (CI part), with every controller checked."""
from __future__ import annotations

import os

import pytest

from ltl.check import check_controller
from ltl.controller import ExplicitController, SymbolicController
from ltl.slugs import load_spec
from ltl.synthesis import synthesize

BENCH = os.environ.get("GR1_BENCHMARKS", os.path.normpath(
    os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "benchmarks", "gr1")))

SLUGS_EXAMPLES = {
    "networks.slugsin": True,
    "optimisticRecoveryTest.slugsin": True,
    "semantics_diference.slugsin": True,
    "simple_safety_example.slugsin": True,
    "firefighting.slugsin": True,
    "water_reservoir.structuredslugs": True,
    "maximallyPermissiveTest.structuredslugs": True,
    "maximallyPermissiveTestPre.structuredslugs": True,
    "baby_network.slugsin": False,
    "example_outermost_fixed_point_unrealizability.slugsin": False,
    "unrealizable1.slugsin": False,
}


@pytest.mark.parametrize("name, expected", sorted(SLUGS_EXAMPLES.items()))
def test_slugs_example_verdict_and_controller(name, expected):
    spec = load_spec(os.path.join(BENCH, "slugs-examples", name))
    result = synthesize(spec)
    assert result.realizable is expected
    if expected:
        assert isinstance(result.controller, ExplicitController)
        verdict = check_controller(spec, result.controller)
        assert verdict.ok, verdict.reason
        assert result.core is None
    else:
        assert result.controller is None
        assert result.core and result.counterstrategy is not None
        assert result.counterstrategy.explain().startswith("How the environment wins:")


def test_semantics_difference_example_differs_under_robotics_init():
    """slugs' own example: realizable for slugs' default, not for robotics semantics."""
    spec = load_spec(os.path.join(BENCH, "slugs-examples", "semantics_diference.slugsin"))
    assert synthesize(spec).realizable
    robot = synthesize(spec, robotics_init=True)
    assert not robot.realizable
    assert robot.core == ["sys_trans line 17"]


@pytest.mark.parametrize("n", range(2, 11))
def test_genbuf_is_realizable(n):
    """GenBuf 2-4 get explicit controllers (478, 2062 and 5032 states), checked in full;
    from 5 on the reachable machine has over 20,000 states, so the controller stays
    symbolic and is checked along random runs (it keeps sys_trans while env_trans holds)."""
    spec = load_spec(os.path.join(BENCH, "genbuf", f"genbuf_{n}.slugsin"))
    result = synthesize(spec, explicit_limit=6000 if n <= 4 else 0)
    assert result.realizable
    if isinstance(result.controller, ExplicitController):
        verdict = check_controller(spec, result.controller)
        assert verdict.ok, verdict.reason
    else:
        assert isinstance(result.controller, SymbolicController)
        _walk_symbolic(spec, result.controller, steps=30)


def test_jcss12_2_is_realizable():
    spec = load_spec(os.path.join(BENCH, "amba-jcss12", "jcss12_2.slugsin"))
    result = synthesize(spec, explicit_limit=0)
    assert result.realizable
    _walk_symbolic(spec, result.controller, steps=30)


def _walk_symbolic(spec, ctrl, steps):
    """A symbolic controller keeps sys_trans along a run where the environment keeps env_trans."""
    import random

    from ltl.formula import evaluate

    rng = random.Random(7)
    enc = ctrl.enc
    bdd = enc.bdd
    game = ctrl.strategy.game
    x0 = bdd.pick(game.env_init, care_vars=set(enc.pre_in)) or {}
    inputs = enc.decode(x0, spec.inputs)
    outputs = ctrl.reset(inputs)
    cur = {**inputs, **outputs}

    def holds(section, a, b=None):
        return all(evaluate(c.formula, lambda atom: (b if atom.primed else a)[atom.name])
                   for c in spec.section(section))

    assert holds("env_init", cur) and holds("sys_init", cur)
    for _ in range(steps):
        allowed = bdd.let(enc.state_bits(cur, spec.inputs + spec.outputs), game.env_trans)
        options = list(bdd._pick_iter(allowed, care_vars=set(enc.post_in)))
        if not options:
            break
        nxt_in = enc.decode(options[rng.randrange(len(options))], spec.inputs, primed=True)
        nxt = {**nxt_in, **ctrl.step(nxt_in)}
        assert holds("env_trans", cur, nxt)
        assert holds("sys_trans", cur, nxt)
        cur = nxt
