r"""The GR(1) winning region: the three-nested fixpoint of Piterman, Pnueli and Sa'ar.

Piterman, Pnueli, Sa'ar, "Synthesis of Reactive(1) Designs", VMCAI 2006, and
Bloem, Jobstmann, Piterman, Pnueli, Sa'ar, "Synthesis of Reactive(1) Designs",
JCSS 78(3), 2012, Sec. 4. In the transition-based form slugs uses
(``src/synthesisAlgorithm.cpp``), which lets goals mention next bits::

    Z = nu Z. /\_j mu Y. \/_i nu X. cox( (J_j & Z') | Y' | (!E_i & X') )

``J_j`` are the system goals, ``E_i`` the environment goals and ``cox`` the
controllable predecessor of a set of transitions (:meth:`ltl.game.Game.cox`).
The names ``z``, ``y``, ``x`` follow the paper.

Speed-ups over the textbook loop (each measured in ``bench/results``):

- Gauss-Seidel update of ``z``: goal ``j`` uses ``z`` already narrowed by goals
  ``0..j-1`` of the same pass. Every step maps a superset of the winning region ``W`` to
  a superset of ``W`` and the loop stops at a post-fixpoint, which for a greatest
  fixpoint can only be ``W``; it saves about half of the outer passes;
- every ``x`` is intersected with ``z`` (``nu X. z & cox(...)``). ``W`` is contained in
  every ``z``, so the intersection removes only states that cannot win, and the final
  pass (``z = W``) computes the same iterates;
- the innermost ``nu X`` is started from the ``X`` that the previous pass
  found at the same ``(j, r, i)`` position instead of from TRUE. ``z`` only shrinks, so
  by monotonicity every iterate of the new pass lies below the old one, and the greatest
  fixpoint below the old value is the one wanted (Browne, Clarke, Jha, Long, Marrero,
  "An improved algorithm for the evaluation of fixpoint expressions", TCS 178, 1997);
- dynamic reordering (CUDD group sifting) runs while the BDDs are built and during the
  first pass only;
- the initial condition is checked against every partial ``z``: ``z`` only shrinks, so
  once no initial state wins, the spec is unrealizable and the solver stops early
  (most candidates tried by the core search stop this way).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any

from .encoding import BDDNode
from .game import Game

logger = logging.getLogger(__name__)


@dataclass
class Iterates:
    """What strategy extraction needs from the last pass of the outer fixpoint.

    ``layers[j][r] = (y, [x_0 .. x_{m-1}])``: ``y`` is the ``Y`` iterate *before* step ``r``
    of goal ``j`` and ``x_i`` the ``nu X`` found in that step for environment goal ``i``.
    """

    z: BDDNode
    layers: list[list[tuple[BDDNode, list[BDDNode]]]] = field(default_factory=list)


@dataclass
class Solution:
    """The outcome of :func:`solve`."""

    winning: BDDNode | None  # None when stopped early
    realizable: bool
    iterates: Iterates | None
    z_iterations: int
    stopped_early: bool


def solve(game: Game, record: bool = True, early_stop: bool = True,
          reorder_passes: int | None = 1) -> Solution:
    """The winning region of ``game`` and, if ``record``, the iterates of its last pass.

    ``reorder_passes``: dynamic reordering stays on for this many passes of the outer
    fixpoint and is then switched off (the order found in the first pass is good, and
    later sifting costs more than it saves); None leaves the setting alone.
    """
    bdd = game.bdd
    enc = game.enc
    z = bdd.true
    memo: dict[tuple[int, int, int], BDDNode] = {}  # (j, r, i) -> x of the previous pass
    passes = 0
    while True:
        passes += 1
        if reorder_passes is not None and passes == reorder_passes + 1:
            bdd.configure(reordering=False)
        z_old = z
        layers_all: list[list[tuple[BDDNode, list[BDDNode]]]] = []
        for j, goal in enumerate(game.sys_live):
            # Gauss-Seidel: goal j already sees the z narrowed by goals 0..j-1.
            live = goal & enc.prime(z)
            y = bdd.false
            layers: list[tuple[BDDNode, list[BDDNode]]] = []
            r = 0
            while True:
                target = live | enc.prime(y)
                xs: list[BDDNode] = []
                y_next = y
                for i, env_goal in enumerate(game.env_live):
                    x = memo.get((j, r, i), bdd.true) & z
                    avoid = ~env_goal
                    while True:
                        x_next = game.cox(target | (enc.prime(x) & avoid)) & z
                        if x_next == x:
                            break
                        x = x_next
                    memo[(j, r, i)] = x
                    xs.append(x)
                    y_next |= x
                if record:
                    layers.append((y, xs))
                r += 1
                if y_next == y:
                    break
                y = y_next
            for key in [k for k in memo if k[0] == j and k[1] >= r]:
                del memo[key]  # positions the next pass may not reach
            z = z & y
            layers_all.append(layers)
            if early_stop and not game.init_ok(z):
                logger.debug("initial condition fails in pass %d after goal %d", passes, j)
                return Solution(None, False, None, passes, True)
        if z == z_old:
            break
    realizable = game.init_ok(z)
    its = Iterates(z, layers_all) if record else None
    logger.debug("winning set after %d passes; realizable=%s", passes, realizable)
    return Solution(z, realizable, its, passes, False)
