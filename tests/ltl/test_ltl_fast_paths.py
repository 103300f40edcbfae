"""The synthesizer's shortcuts give the exact answers of the plain algorithm.

- ``solve`` computes each ``cox`` through the moves into the parts of its target
  (``exists y'`` distributes over ``|``, and ``!E_i`` leaves it when it does not mention
  next outputs), keeps the moves into ``Y'`` up to date layer by layer, and primes through
  an equivalence relation while the order is fixed; its winning region, iterates, moves and
  targets must be the BDDs of the textbook three-nested fixpoint with a monolithic ``cox``,
  for both ``cox`` forms, also when sifting starts in the middle of a round;
- ``solve(first_cap=...)`` cuts each goal's first-round ``nu X`` loops short; the
  winning region and the recorded iterates must be the same BDDs as without the cap.
- ``Strategy.explicit_moves`` finds a state's moves by listing its successors; they
  must be the moves :meth:`Strategy.moves` computes symbolically, state by state.
- ``Encoding.formula`` memoises integer comparisons by structure across calls; every formula
  must still be the BDD of its own truth table.
"""
from __future__ import annotations

import warnings

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ltl.encoding import Encoding
from ltl.fixpoint import Iterates, solve
from ltl.formula import Add, Bit, Compare, IntVar, Num, Var, evaluate, parse_formula
from ltl.game import build_game
from ltl.slugs import read_structuredslugs
from ltl.spec import Spec, Variable
from ltl.strategy import Strategy

from random_specs import formulas, small_specs


def _game(spec: Spec, robotics: bool):
    enc = Encoding(spec)
    enc.bdd.configure(reordering=False)  # both solves must share one variable order
    return build_game(enc, robotics_init=robotics)


def _reachable_moves_agree(strategy: Strategy, limit: int = 300) -> int:
    """Walk the strategy's reachable states; at each, compare the two move listings."""
    seen = set()
    todo = [(s, 0) for s in strategy.initial_states()]
    checked = 0
    while todo and checked < limit:
        state, j = todo.pop()
        if (state, j) in seen:
            continue
        seen.add((state, j))
        symbolic = sorted(strategy.moves(state, j))
        listed = strategy.explicit_moves(state, j)
        if listed is not None:
            assert sorted(listed) == symbolic, f"moves differ at {state}, goal {j}"
            checked += 1
        todo.extend(symbolic)
    return checked


@settings(max_examples=200, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(small_specs(), st.booleans(), st.integers(1, 2))
def test_capped_first_round_and_listed_moves_are_exact(spec: Spec, robotics: bool, cap: int) -> None:
    game = _game(spec, robotics)
    plain = solve(game, reorder=None)
    capped = solve(game, reorder=None, first_cap=cap)
    assert plain.realizable == capped.realizable
    if not plain.realizable:
        return
    assert plain.winning == capped.winning
    assert plain.iterates.recorded == capped.iterates.recorded
    _reachable_moves_agree(Strategy(game, capped.iterates))


ARM = """
[INPUT]
done
[OUTPUT]
grip
move
[ENV_TRANS]
move -> (done' | !done')
[SYS_TRANS]
!(grip & move)
[SYS_LIVENESS]
grip
move
[ENV_LIVENESS]
done
"""


def test_listed_moves_on_a_hand_written_spec():
    spec = read_structuredslugs(ARM)
    game = _game(spec, robotics=False)
    sol = solve(game, reorder=None, first_cap=1)
    assert sol.realizable
    assert _reachable_moves_agree(Strategy(game, sol.iterates)) > 0


def textbook(game):
    """The plain algorithm: ``Z = nu Z. /\\_j mu Y. \\/_i nu X. cox((J_j & Z') | Y' | (!E_i & X'))``
    with every ``nu X`` started from TRUE and ``cox`` on the whole target (``Game.cox_moves``),
    then one pass at ``Z = W`` listing ``(x, moves, target)`` per ``(j, r, i)``. The ``Y``
    loops stop when ``y`` is stable or covers ``z``, as :func:`solve` stops them."""
    enc, bdd = game.enc, game.bdd

    def goal_pass(z, j):
        live = game.sys_live[j] & enc.prime(z)
        y, entries = bdd.false, []
        while True:
            target = live | enc.prime(y)
            y_next = y
            for env_goal in game.env_live:
                x = bdd.true
                while True:
                    aim = target | (enc.prime(x) & ~env_goal)
                    pre, moves = game.cox_moves(aim)
                    if pre & z == x:
                        break
                    x = pre & z
                entries.append((x, moves, aim))
                y_next |= x
            stable = y_next == y or y_next == z
            y = y_next
            if stable:
                return y, entries

    z = bdd.true
    while True:
        z_next = z
        for j in range(len(game.sys_live)):
            z_next &= goal_pass(z, j)[0]
        if z_next == z:
            break
        z = z_next
    return z, [goal_pass(z, j)[1] for j in range(len(game.sys_live))]


def assert_textbook_iterates(game, sol) -> None:
    win, entries = textbook(game)
    assert sol.winning == win
    assert sol.realizable == game.init_ok(win)
    its = sol.iterates
    for split in (True, False):  # nothing recorded: moves recomputed from x, either way
        again = Iterates(its.z, its.x, its.steps, split_cox=split)
        for j, want in enumerate(entries):
            assert not again.has_moves(j)
            assert again.entries(game, j) == [(x, m) for x, m, _ in want]
            assert again.aims(game, j) == [a for _, _, a in want]
    for j, want in enumerate(entries):
        assert its.has_moves(j)
        assert its.entries(game, j) == [(x, m) for x, m, _ in want]
        assert its.aims(game, j) == [a for _, _, a in want]


@settings(max_examples=250, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(small_specs(transition_goals=True), st.booleans(), st.sampled_from([None, 1]), st.booleans())
def test_both_cox_forms_give_the_textbook_fixpoint(spec: Spec, robotics: bool, cap, split: bool) -> None:
    game = _game(spec, robotics)
    sol = solve(game, reorder=None, early_stop=False, first_cap=cap, split_cox=split)
    assert_textbook_iterates(game, sol)
    if sol.realizable:
        strategy = Strategy(game, sol.iterates)
        want = textbook(game)[1]
        for j in range(strategy.num_goals):
            assert strategy.entries(j) == [(m, a) for _, m, a in want[j]]


def test_env_goals_on_next_outputs_stay_inside_the_quantifier():
    """``!E_i`` may only leave ``exists y'`` when it does not mention next outputs: here the
    environment goal is ``y'`` (slugs' transition-based goals), so it must stay inside."""
    spec = read_structuredslugs(TRANSITION_GOALS)
    game = _game(spec, robotics=False)
    assert game.env_live_split == [False, True]
    sol = solve(game, reorder=None, early_stop=False, split_cox=True)
    assert_textbook_iterates(game, sol)


TRANSITION_GOALS = """
[INPUT]
a
[OUTPUT]
y
w
[SYS_TRANS]
a -> (y' <-> !y)
w' <-> (y & a)
[ENV_LIVENESS]
y' | !a
a'
[SYS_LIVENESS]
w
!a' | y'
"""


def test_primer_is_prime_and_falls_back_to_the_swap_when_pairs_separate():
    spec = read_structuredslugs(ARM)
    enc = Encoding(spec)
    enc.bdd.configure(reordering=False)
    bdd = enc.bdd
    prime = enc.primer()
    assert prime != enc.prime  # the pairs are adjacent as declared
    u = (bdd.var("done") & ~bdd.var("grip")) | bdd.apply("xor", bdd.var("move"), bdd.var("grip"))
    assert prime(u) == enc.prime(u) == bdd.let(enc.prime_map, u)
    assert prime(bdd.true) == bdd.true and prime(bdd.false) == bdd.false
    # move every next bit below all current bits: pairs no longer adjacent
    from dd.cudd import reorder
    reorder(bdd, {b: k for k, b in enumerate(enc.pre + enc.post)})
    assert enc.primer() == enc.prime
    assert prime(u) == enc.prime(u)  # still exact, only slower


# ---------------------------------------------------------------- encoding memo

_A, _B = Var("a"), Var("b", True)
_X, _Y = IntVar("x"), IntVar("y", True)
_INT_ATOMS = [_A, _B, Var("a", True), Bit("x", 1), Bit("x", 1, True),
              Compare("=", _X, Num(1)), Compare("=", IntVar("x", True), Num(1)), Compare("!=", _X, Num(1)),
              Compare("<", Add(_X, _Y), Num(4)), Compare("<=", Add(_Y, _X), Num(4)), Compare(">", _X, _Y),
              Compare(">=", Add(_X, Num(1)), Num(3))]


@settings(max_examples=150, deadline=None, derandomize=True)
@given(st.lists(formulas(_INT_ATOMS, max_leaves=6), min_size=1, max_size=6), st.randoms(use_true_random=False))
def test_structural_memo_keeps_every_formula_exact(fs, rng) -> None:
    """Formulas encoded one after another share comparisons through the memo (by
    structure); each must still be the BDD of its own truth table, and an equal formula
    built from fresh objects (printed and parsed back) must give the same BDD."""
    spec = Spec([Variable("a"), Variable.integer("x", -1, 1)], [Variable("b"), Variable.integer("y", 0, 3)])
    enc = Encoding(spec)
    bdd = enc.bdd
    rebuilt = [parse_formula(str(f)) for f in fs]
    encoded = [enc.formula(f) for f in fs]
    for f, g, u in zip(fs, rebuilt, encoded):
        assert g == f and g is not f
        assert enc.formula(g) == u
        for _ in range(12):
            vals = {"a": rng.random() < 0.5, "b": rng.random() < 0.5, "x": rng.randint(-1, 1), "y": rng.randint(0, 3)}
            nxt = {"a": rng.random() < 0.5, "b": rng.random() < 0.5, "x": rng.randint(-1, 1), "y": rng.randint(0, 3)}

            def value(atom):
                val = (nxt if atom.primed else vals)[atom.name]
                if isinstance(atom, Bit):
                    return bool(((val - enc.vars[atom.name].lo) >> atom.index) & 1)
                return val
            bits = {**enc.state_bits(vals, ["a", "b", "x", "y"]), **enc.state_bits(nxt, ["a", "b", "x", "y"], primed=True)}
            assert (bdd.let(bits, u) == bdd.true) == evaluate(f, value), (str(f), vals, nxt)


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(small_specs(transition_goals=True), st.booleans())
def test_both_cox_forms_survive_a_switch_to_sifting(spec: Spec, split: bool) -> None:
    """With the adaptive policy's thresholds at zero, the solver starts sifting at its
    first ``cox`` step, in the middle of a round: the order changes under the kept BDDs
    (``base``, the primer's relation) and nothing is recorded, so the strategy recomputes
    the moves; all must still be the textbook's."""
    import ltl.fixpoint as fixpoint
    game = _game(spec, robotics=False)
    saved = fixpoint.SLOW_STEP_S, fixpoint.SLOW_TOTAL_S
    fixpoint.SLOW_STEP_S = fixpoint.SLOW_TOTAL_S = -1.0
    try:
        sol = solve(game, reorder="adaptive", early_stop=False, split_cox=split)
    finally:
        fixpoint.SLOW_STEP_S, fixpoint.SLOW_TOTAL_S = saved
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # dd's note on the units of 'mem'
        assert game.bdd.statistics()["n_reorderings"] >= 1  # the switch happened
    game.bdd.configure(reordering=False)
    win, entries = textbook(game)
    assert sol.winning == win
    its = sol.iterates
    for j, want in enumerate(entries):
        assert its.entries(game, j) == [(x, m) for x, m, _ in want]
        assert its.aims(game, j) == [a for _, _, a in want]
