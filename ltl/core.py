"""Minimal unrealizable cores: which system guarantees cannot all hold together.

Delta debugging (Zeller and Hildebrandt, "Simplifying and isolating failure-inducing
input", IEEE TSE 28(2), 2002; the ``ddmin`` algorithm) over the system guarantee
conjuncts (sys_init, sys_trans, sys_liveness); the environment assumptions always stay.
The test is "still unrealizable". The result is *1-minimal*: dropping any one member
makes the spec realizable. (Under robotics semantics sys_init describes the starting
situations, so those conjuncts stay too and only sys_trans / sys_liveness are searched.)

All candidate games share one BDD manager: each conjunct is encoded once (memoised in
the :class:`~ltl.encoding.Encoding`), dynamic reordering is off, and the solver stops as
soon as no initial state can win. Unrealizability is monotone in the guarantees, so
every tested set also answers its subsets (realizable) and supersets (unrealizable).
"""
from __future__ import annotations

import logging
from typing import Callable, Sequence

from .encoding import Encoding
from .fixpoint import solve
from .game import build_game

logger = logging.getLogger(__name__)

Key = tuple[str, int]


def ddmin(items: Sequence[Key], fails: Callable[[frozenset[Key]], bool]) -> list[Key]:
    """A 1-minimal subset of ``items`` on which ``fails`` holds (it must hold on all of them)."""
    current = list(items)
    n = 2
    while len(current) >= 2:
        size = len(current)
        chunks = [current[k * size // n:(k + 1) * size // n] for k in range(n)]
        chunks = [c for c in chunks if c]
        reduced = False
        for c in chunks:  # a single chunk already fails
            if fails(frozenset(c)):
                current, n, reduced = c, 2, True
                break
        if not reduced:
            for c in chunks:  # the complement of a chunk fails
                rest = [x for x in current if x not in c]
                if rest and fails(frozenset(rest)):
                    current, n, reduced = rest, max(n - 1, 2), True
                    break
        if not reduced:
            if n >= len(current):
                break
            n = min(2 * n, len(current))
    return current


def fixed_guarantees(enc: Encoding, robotics_init: bool) -> frozenset[Key]:
    """Guarantees that act as assumptions and are never searched: sys_init under robotics."""
    if not robotics_init:
        return frozenset()
    return frozenset(("sys_init", i) for i in range(len(enc.spec.sys_init)))


def core_game(enc: Encoding, core: Sequence[Key], robotics_init: bool = False):
    """The game of the core (plus the fixed guarantees)."""
    return build_game(enc, frozenset(core) | fixed_guarantees(enc, robotics_init), robotics_init=robotics_init)


def minimal_core(enc: Encoding, robotics_init: bool = False) -> list[Key]:
    """A 1-minimal set of guarantees of ``enc.spec`` that is unrealizable on its own."""
    spec = enc.spec
    fixed = fixed_guarantees(enc, robotics_init)
    candidates = [k for k in spec.guarantees() if k not in fixed]
    realizable_sets: list[frozenset[Key]] = []
    unrealizable_sets: list[frozenset[Key]] = []
    tests = 0

    def fails(subset: frozenset[Key]) -> bool:
        nonlocal tests
        if any(subset <= r for r in realizable_sets):
            return False
        if any(u <= subset for u in unrealizable_sets):
            return True
        tests += 1
        game = build_game(enc, subset | fixed, robotics_init=robotics_init)
        unreal = not solve(game, record=False, reorder=None).realizable
        (unrealizable_sets if unreal else realizable_sets).append(subset)
        return unreal

    enc.bdd.configure(reordering=False)
    if not fails(frozenset(candidates)):
        raise ValueError("the spec is realizable; it has no unrealizable core")
    core = ddmin(candidates, fails)
    logger.info("minimal core of %d of %d guarantees after %d realizability checks",
                len(core), len(candidates), tests)
    order = {k: n for n, k in enumerate(candidates)}
    return sorted(core, key=order.__getitem__)
