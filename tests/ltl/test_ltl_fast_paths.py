"""The synthesizer's two shortcuts give the exact answers of the plain algorithm.

- ``solve(first_cap=...)`` cuts each goal's first-round ``nu X`` loops short; the
  winning region and the recorded iterates must be the same BDDs as without the cap.
- ``Strategy.explicit_moves`` finds a state's moves by listing its successors; they
  must be the moves :meth:`Strategy.moves` computes symbolically, state by state.
"""
from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ltl.encoding import Encoding
from ltl.fixpoint import solve
from ltl.game import build_game
from ltl.slugs import read_structuredslugs
from ltl.spec import Spec
from ltl.strategy import Strategy

from random_specs import small_specs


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
