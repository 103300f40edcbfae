"""GR(1) synthesis: realizability, a controller, or a core and a counterstrategy.

:func:`synthesize` runs the pipeline on one BDD manager: bit-blast the spec
(:mod:`ltl.encoding`), solve the three-nested fixpoint (:mod:`ltl.fixpoint`, after
Piterman, Pnueli and Sa'ar 2006 / Bloem et al. 2012), then either extract a strategy
(:mod:`ltl.strategy`) as an explicit or symbolic controller (:mod:`ltl.controller`), or
find a minimal unrealizable core (:mod:`ltl.core`) and an environment run that shows
why (:mod:`ltl.counterstrategy`).

Semantics are slugs' unless ``robotics_init`` is set:

- default: for every input valuation allowed by env_init, some output valuation allowed
  by sys_init wins; transitions are Mealy (the system sees the next inputs); the system
  wins every run on which the environment breaks env_trans;
- ``robotics_init`` (slugs' ``--sysInitRoboticsSemantics``): every state allowed by
  env_init & sys_init must win, so sys_init describes the possible starting situations
  rather than a choice of the system.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Any

from .controller import ExplicitController, SymbolicController, TooManyStates, explicit_from_strategy
from .encoding import Encoding
from .fixpoint import solve
from .game import build_game
from .spec import Spec
from .strategy import Strategy

logger = logging.getLogger(__name__)

#: Default cap on the states of an explicit controller; beyond it the controller stays
#: symbolic. Robot specs reach tens to hundreds of states; the cap bounds the time spent
#: enumerating (about 0.2-1 ms per state) before falling back to a symbolic controller.
EXPLICIT_LIMIT = 5_000
#: ``solve``'s ``first_cap`` for FORCE-ordered specs with one system goal (see :func:`ltl.fixpoint.solve`).
FIRST_CAP = 1


@dataclass(frozen=True)
class SynthesisResult:
    """Outcome of :func:`synthesize`; times in milliseconds."""

    realizable: bool
    realizability_ms: float
    strategy_ms: float
    synth_ms: float
    controller: ExplicitController | SymbolicController | None = None
    core: list[str] | None = None
    counterstrategy: Any = None  # ltl.counterstrategy.Counterstrategy
    core_ms: float = 0.0
    robotics_init: bool = False
    stats: dict[str, Any] = field(default_factory=dict, compare=False)

    @property
    def states(self) -> int | None:
        """Explicit controller states, or None (unrealizable or symbolic)."""
        return self.controller.num_states if self.controller is not None else None

    def explain(self) -> str:
        """One paragraph: the verdict, and for unrealizable specs the core and the run."""
        if self.realizable:
            kind = "explicit" if isinstance(self.controller, ExplicitController) else "symbolic"
            size = f" with {self.states} states" if self.states is not None else ""
            return f"realizable; {kind} controller{size}" if self.controller is not None else "realizable"
        text = "unrealizable"
        if self.core:
            text += ": " + core_sentence(self.core)
        if self.counterstrategy is not None:
            text += "\n" + self.counterstrategy.explain()
        return text


def core_sentence(core: list[str]) -> str:
    """``"`[s1]` and `[s3]` cannot both hold"`` and the like."""
    q = [f"`{c}`" for c in core]
    if len(q) == 1:
        return f"{q[0]} cannot hold"
    if len(q) == 2:
        return f"{q[0]} and {q[1]} cannot both hold"
    return f"{', '.join(q[:-1])} and {q[-1]} cannot all hold"


def synthesize(spec: Spec, *, robotics_init: bool = False, explicit_limit: int = EXPLICIT_LIMIT,
               reorder: bool = True, want_strategy: bool = True, want_core: bool = True) -> SynthesisResult:
    """Decide realizability of ``spec`` and build what the caller asks for.

    - ``explicit_limit``: at most this many explicit states, else a symbolic controller
      (0 always gives a symbolic one);
    - ``reorder``: CUDD dynamic reordering while building, and during the fixpoint when
      it is slow on the static order (see :func:`ltl.fixpoint.solve`); off keeps the
      static FORCE order throughout;
    - ``want_strategy``: build a controller when realizable;
    - ``want_core``: when unrealizable, find a minimal core and a counterstrategy run.
    """
    t0 = time.perf_counter()
    enc = Encoding(spec)
    if not reorder:
        enc.bdd.configure(reordering=False)
    game = build_game(enc, robotics_init=robotics_init)
    # A much more local FORCE order is trusted as is (sifting only if the fixpoint turns
    # out slow); slugs' declared orders get sifting in the first pass.
    policy = ("adaptive" if enc.order == "force" else "first-pass") if reorder else None
    # With a single system goal on a FORCE order (the compiler's specs: one conjunctive
    # liveness for the final arrangement) the first round is cheaper with its nu X loops
    # capped at one step (about a quarter of the cox steps, same result: 95 -> 75 ms on
    # the 8-cube sort). With several goals the over-approximated z of a capped round costs
    # extra goal rounds (synthetic 8-cube spec: 17 -> 25 rounds, 400 -> 700 ms), and
    # slugs' declared orders sift during that round, so neither gets the cap.
    cap = FIRST_CAP if enc.order == "force" and len(game.sys_live) == 1 else None
    sol = solve(game, record=want_strategy, reorder=policy, first_cap=cap)
    t1 = time.perf_counter()
    stats: dict[str, Any] = {"goal_rounds": sol.goal_rounds, "stopped_early": sol.stopped_early,
                             "order": enc.order, "reorder": policy}
    realizability_ms = (t1 - t0) * 1e3
    controller = None
    core = counter = None
    strategy_ms = core_ms = 0.0
    if sol.realizable and want_strategy:
        # Moves the fixpoint could not keep (it was sifting) are recomputed, with sifting on;
        # switching sifting on otherwise only triggers an expensive first reordering.
        recompute = any(r is None for r in sol.iterates.recorded)  # type: ignore[union-attr]
        enc.bdd.configure(reordering=bool(reorder and recompute))
        strategy = Strategy(game, sol.iterates)  # type: ignore[arg-type]
        enc.bdd.configure(reordering=False)
        semantics = "robotics" if robotics_init else "slugs"
        try:
            if explicit_limit <= 0:
                raise TooManyStates()
            controller = explicit_from_strategy(strategy, explicit_limit, semantics)
        except TooManyStates:
            logger.info("more than %d reachable states: keeping the strategy symbolic", explicit_limit)
            controller = SymbolicController(strategy, semantics)
        strategy_ms = (time.perf_counter() - t1) * 1e3
    elif not sol.realizable and want_core:
        from .core import core_game, minimal_core
        from .counterstrategy import counterstrategy
        t2 = time.perf_counter()
        core_keys = minimal_core(enc, robotics_init=robotics_init)
        core = [spec.conjunct_name(s, i) for s, i in core_keys]
        counter = counterstrategy(core_game(enc, core_keys, robotics_init))
        core_ms = (time.perf_counter() - t2) * 1e3
    total = (time.perf_counter() - t0) * 1e3
    logger.info("synthesized: realizable=%s realizability %.1f ms, strategy %.1f ms, core %.1f ms",
                sol.realizable, realizability_ms, strategy_ms, core_ms)
    return SynthesisResult(sol.realizable, realizability_ms, strategy_ms, total, controller, core, counter,
                           core_ms, robotics_init, stats)
