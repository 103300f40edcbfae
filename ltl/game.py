"""The GR(1) game of a spec on BDDs: initial conditions, transition relations, goals.

Built from an :class:`~ltl.encoding.Encoding`, with the implicit integer ranges added to
the owner's init and trans (see :mod:`ltl.spec`). Empty liveness sections mean one goal
``TRUE``, as in slugs (otherwise the fixpoints are unsound). A game can be built from
any subset of the system guarantees, which is how :mod:`ltl.core` tests candidate
cores on one BDD manager: each conjunct's BDD is computed once and cached.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Collection

from .encoding import BDDNode, Encoding, and_exists, or_forall
from .spec import Spec

logger = logging.getLogger(__name__)


@dataclass
class Game:
    """Symbolic game; ``sys_live[j]`` and ``env_live[i]`` may mention next bits (slugs)."""

    enc: Encoding
    env_init: BDDNode
    sys_init: BDDNode
    env_trans: BDDNode
    sys_trans: BDDNode
    env_live: list[BDDNode]
    sys_live: list[BDDNode]
    #: ``(section, index)`` of the guarantees this game contains
    guarantees: frozenset[tuple[str, int]]
    robotics_init: bool = False
    #: ``(section, index)`` of each ``sys_live`` entry (None for the implicit TRUE goal)
    sys_live_keys: list[tuple[str, int] | None] = field(default_factory=list)
    #: the kept sys_init / sys_trans conjuncts one by one, for explanations
    sys_init_parts: list[tuple[tuple[str, int], BDDNode]] = field(default_factory=list)
    sys_trans_parts: list[tuple[tuple[str, int], BDDNode]] = field(default_factory=list)

    @property
    def bdd(self) -> Any:
        return self.enc.bdd

    @property
    def spec(self) -> Spec:
        return self.enc.spec

    def cox(self, target: BDDNode) -> BDDNode:
        """States from which the system can force the next *transition* into ``target``.

        ``forall x'. env_trans -> exists y'. sys_trans & target`` (Mealy: the system sees
        ``x'``), computed as two conjoin-and-quantify passes so the conjunction with the
        transition relation is never built.
        """
        return self.cox_moves(target)[0]

    def cox_moves(self, target: BDDNode) -> tuple[BDDNode, BDDNode]:
        """:meth:`cox` and the ``(state, next input)`` pairs that have a move into ``target``
        (``exists y'. sys_trans & target``), which strategy extraction reuses."""
        moves = self.moves_into(target)
        return self.forced(moves), moves

    def moves_into(self, target: BDDNode) -> BDDNode:
        """The ``(state, next input)`` pairs with a move into ``target``: ``exists y'. sys_trans & target``.

        Existential quantification distributes over ``|``, so the moves into a union are
        the union of the moves into its parts; :func:`ltl.fixpoint.solve` builds its
        targets that way, part by part, instead of quantifying over the whole union."""
        return and_exists(self.sys_trans, target, self.enc.post_out)

    def forced(self, moves: BDDNode) -> BDDNode:
        """States where every next input the environment may choose has a move in ``moves``:
        ``forall x'. env_trans -> moves`` (``moves`` over current bits and next inputs)."""
        return or_forall(~self.env_trans, moves, self.enc.post_in)

    @cached_property
    def env_live_split(self) -> list[bool]:
        """Per environment goal: it does not mention next outputs, so ``!E_i`` can be taken
        out of ``exists y'`` (``exists y'. T & !E_i & X' == !E_i & exists y'. T & X'``)."""
        post_out = set(self.enc.post_out)
        return [not (self.bdd.support(e) & post_out) for e in self.env_live]

    def env_pre(self, target: BDDNode) -> BDDNode:
        """States from which the environment can force the next transition into ``target``.

        ``exists x'. env_trans & forall y'. sys_trans -> target``: the dual of :meth:`cox`;
        it includes states where the system has no legal move at all.
        """
        enc = self.enc
        u = or_forall(~self.sys_trans, target, enc.post_out)
        return and_exists(self.env_trans, u, enc.post_in)

    def init_ok(self, win: BDDNode) -> bool:
        """The initial-condition requirement on a winning set ``win`` (current bits).

        Default (slugs): for every input allowed by env_init, some output allowed by
        sys_init is winning. Robotics (slugs' ``--sysInitRoboticsSemantics``): every
        state allowed by env_init & sys_init is winning.
        """
        enc = self.enc
        if self.robotics_init:
            return (self.env_init & self.sys_init & ~win) == self.bdd.false
        good = and_exists(self.sys_init, win, enc.pre_out)
        return (self.env_init & ~good) == self.bdd.false


def conjoin(bdd: Any, parts: list[BDDNode]) -> BDDNode:
    """Conjunction as a balanced tree: intermediate BDDs stay smaller than a left fold
    (measured: 35% less time to build genbuf_40's sys_trans)."""
    if not parts:
        return bdd.true
    while len(parts) > 1:
        parts = [parts[k] & parts[k + 1] if k + 1 < len(parts) else parts[k] for k in range(0, len(parts), 2)]
    return parts[0]


def build_game(enc: Encoding, guarantees: Collection[tuple[str, int]] | None = None,
               robotics_init: bool = False) -> Game:
    """The game of ``enc.spec``, keeping only ``guarantees`` (all when None)."""
    spec = enc.spec
    bdd = enc.bdd
    keep = frozenset(spec.guarantees()) if guarantees is None else frozenset(guarantees)

    def conj(section: str, only: frozenset | None = None) -> BDDNode:
        parts = [enc.formula(c.formula) for i, c in enumerate(spec.section(section))
                 if only is None or (section, i) in only]
        return conjoin(bdd, parts)

    def goals(section: str, only: frozenset | None = None) -> list[BDDNode]:
        out = [enc.formula(c.formula) for i, c in enumerate(spec.section(section))
               if only is None or (section, i) in only]
        return out or [bdd.true]

    def parts(section: str) -> list[tuple[tuple[str, int], BDDNode]]:
        return [((section, i), enc.formula(c.formula)) for i, c in enumerate(spec.section(section))
                if (section, i) in keep]

    env_init = conj("env_init") & enc.ranges(spec.env_vars, False)
    sys_init = conj("sys_init", keep) & enc.ranges(spec.sys_vars, False)
    env_trans = conj("env_trans") & enc.ranges(spec.env_vars, True)
    sys_trans = conj("sys_trans", keep) & enc.ranges(spec.sys_vars, True)
    live_keys: list[tuple[str, int] | None] = [("sys_liveness", i) for i in range(len(spec.sys_liveness))
                                              if ("sys_liveness", i) in keep] or [None]
    return Game(enc, env_init, sys_init, env_trans, sys_trans,
                goals("env_liveness"), goals("sys_liveness", keep), keep, robotics_init,
                live_keys, parts("sys_init"), parts("sys_trans"))
