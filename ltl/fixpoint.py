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

- Gauss-Seidel update of ``z``: goal ``j`` uses ``z`` already narrowed by the goals
  computed before it. Every step maps a superset of the winning region ``W`` to a
  superset of ``W`` and the loop stops at a post-fixpoint, which for a greatest
  fixpoint can only be ``W``; it saves about half of the outer passes. Goals whose
  ``z`` has not changed since their last computation are not recomputed;
- ``mu Y`` stops as soon as ``Y`` covers ``z`` (it cannot grow further);
- every ``x`` is intersected with ``z`` (``nu X. z & cox(...)``). ``W`` is contained in
  every ``z``, so the intersection removes only states that cannot win, and the final
  pass (``z = W``) computes the same iterates;
- the innermost ``nu X`` is started from the ``X`` that the previous pass
  found at the same ``(j, r, i)`` position instead of from TRUE. ``z`` only shrinks, so
  by monotonicity every iterate of the new pass lies below the old one, and the greatest
  fixpoint below the old value is the one wanted (Browne, Clarke, Jha, Long, Marrero,
  "An improved algorithm for the evaluation of fixpoint expressions", TCS 178, 1997);
- ``cox`` is not computed on the whole target. ``exists y'`` distributes over ``|``, so
  ``exists y'. T & ((J_j & Z') | Y_r' | (!E_i & X'))`` is the union of the moves into
  ``J_j & Z'``, into ``Y_r'`` and into ``!E_i & X'``. The first two are kept as one BDD
  per ``Y`` step, grown by the moves into each new ``x'`` (which its ``nu X`` loop already
  computed on its last step); when ``E_i`` does not mention next outputs, ``!E_i`` is
  taken out of the quantifier, so each step quantifies ``T & X'`` only, a much smaller
  conjunction than ``T`` with the whole target. ``!env_trans`` joins the kept part once
  per ``Y`` step, and the targets themselves are only built when a strategy asks for them
  (:meth:`Iterates.aims`). On the compiler's 8-cube stacking spec this took the fixpoint
  from about 75 to 44 ms. Used on FORCE orders only (``split_cox`` of :func:`solve`);
- while the order is fixed, priming goes through ``exists pre. u & (pre <-> post)``
  (:meth:`ltl.encoding.Encoding.primer`), cached by CUDD, instead of a variable swap
  (the same spec: 44 -> 40 ms);
- the variable order (:func:`ltl.encoding.choose_order`) is refined by CUDD's group
  sifting while the BDDs are built; during the fixpoint sifting runs for one pass at
  most (see the ``reorder`` policies of :func:`solve`);
- the initial condition is checked against every partial ``z``: ``z`` only shrinks, so
  once no initial state wins, the spec is unrealizable and the solver stops early
  (most candidates tried by the core search stop this way).
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from .encoding import BDDNode, or_forall
from .game import Game

logger = logging.getLogger(__name__)


@dataclass
class Iterates:
    """What strategy extraction needs from the fixpoint, once ``z`` is the winning set.

    ``x[(j, r, i)]`` is the ``nu X`` of step ``r`` of the ``Y`` loop of goal ``j`` for
    environment goal ``i``, and ``steps[j]`` the number of steps. Per ``(r, i)``, in the
    order found, an entry aims at the transitions ``(J_j & Z') | Y_r' | (!E_i & X')``
    (:meth:`aims`) and has the (state, next input) pairs with a move into them
    (:meth:`entries` gives ``(x, moves)``). The fixpoint records the moves when that is
    cheap (no reordering going on: kept BDDs make sifting slow) and they are recomputed
    from ``x`` otherwise, the way ``split_cox`` says (see :func:`solve`); every way gives
    the same BDDs. The split ``cox`` never builds the targets: they are built on demand.
    """

    z: BDDNode
    x: dict[tuple[int, int, int], BDDNode]
    steps: list[int]
    #: per goal, ``(x, base, part, target)`` per entry as :func:`solve` found them: the moves are
    #: ``base | part``; the target is None when the split ``cox`` did not build it
    recorded: list[list[tuple[BDDNode, BDDNode, BDDNode, BDDNode | None]] | None] = field(default_factory=list)
    split_cox: bool = True
    _aims: dict[int, list[BDDNode]] = field(default_factory=dict, repr=False, compare=False)

    def has_moves(self, j: int) -> bool:
        """Whether the fixpoint recorded goal ``j``'s moves (else :meth:`entries` recomputes them)."""
        return j < len(self.recorded) and self.recorded[j] is not None

    def entries(self, game: Game, j: int) -> list[tuple[BDDNode, BDDNode]]:
        """``(x, moves)`` per ``(r, i)`` of goal ``j``, in priority order."""
        if self.has_moves(j):
            return [(x, base | part) for x, base, part, _ in self.recorded[j]]  # type: ignore[union-attr]
        xs = self.xs(game, j)
        if not self.split_cox:
            return [(x, game.moves_into(aim)) for x, aim in zip(xs, self.aims(game, j))]
        enc = game.enc
        base = game.moves_into(game.sys_live[j] & enc.prime(self.z))  # as solve builds them
        n_env = len(game.env_live)
        out = []
        for r in range(self.steps[j]):
            layer = []
            for i, env_goal in enumerate(game.env_live):
                x = xs[r * n_env + i]
                px = enc.prime(x)
                into_x = game.moves_into(px)
                if game.env_live_split[i]:
                    moves = base | (~env_goal & into_x)
                else:
                    moves = base | game.moves_into(px & ~env_goal)
                out.append((x, moves))
                layer.append(into_x)
            for into_x in layer:
                base |= into_x
        return out

    def aims(self, game: Game, j: int) -> list[BDDNode]:
        """The target transitions of each entry of goal ``j``, in the order of :meth:`entries`."""
        if self.has_moves(j) and all(e[3] is not None for e in self.recorded[j]):  # type: ignore[union-attr]
            return [e[3] for e in self.recorded[j]]  # type: ignore[union-attr]
        out = self._aims.get(j)
        if out is not None:
            return out
        enc, bdd = game.enc, game.bdd
        live = game.sys_live[j] & enc.prime(self.z)
        xs = self.xs(game, j)
        n_env = len(game.env_live)
        y = bdd.false
        out = []
        for r in range(self.steps[j]):
            target = live | enc.prime(y)
            y_next = y
            for i, env_goal in enumerate(game.env_live):
                x = xs[r * n_env + i]
                out.append(target | (enc.prime(x) & ~env_goal))
                y_next |= x
            y = y_next
        self._aims[j] = out
        return out

    def xs(self, game: Game, j: int) -> list[BDDNode]:
        """The ``x`` of each entry of goal ``j``, in the order of :meth:`entries`."""
        return [self.x[(j, r, i)] for r in range(self.steps[j]) for i in range(len(game.env_live))]


@dataclass
class Solution:
    """The outcome of :func:`solve`."""

    winning: BDDNode | None  # None when stopped early
    realizable: bool
    iterates: Iterates | None
    goal_rounds: int  # computations of one goal's mu Y (a full pass is one per goal)
    stopped_early: bool


#: Adaptive reordering: ``cox`` steps slower than SLOW_STEP_S (CPU seconds) count as slow;
#: once they add up to SLOW_TOTAL_S the static order is judged poor and sifting starts.
SLOW_STEP_S = 0.005
SLOW_TOTAL_S = 0.03


def solve(game: Game, record: bool = True, early_stop: bool = True,
          reorder: str | None = "adaptive", first_cap: int | None = None,
          split_cox: bool | None = None) -> Solution:
    """The winning region of ``game`` and, if ``record``, the iterates of its last pass.

    The outer fixpoint is a worklist over the goals: goal ``j`` is recomputed only if
    ``z`` changed since it was last computed, so the confirming pass of the textbook loop
    shrinks to the goals computed before the last change.

    ``reorder`` is the dynamic-reordering policy during the fixpoint: ``"first-pass"``
    keeps CUDD's automatic sifting on for the first pass' worth of goal rounds (one
    round per goal) and then switches it off, because the order found by then is good
    and later sifting costs more than it saves. ``"adaptive"`` (the default) first runs on
    the static order with sifting off; once the ``cox`` steps slower than
    :data:`SLOW_STEP_S` add up to :data:`SLOW_TOTAL_S` of CPU time (a sign of a poor
    order) it sifts once and continues as ``"first-pass"``. Small robot specs never
    switch (their slowest step takes about 13 ms, their typical one 0.5 ms); the AMBA
    specs switch within a few dozen steps. None leaves the manager's setting alone.

    ``first_cap`` (None: off) bounds the ``nu X`` loops of each goal's *first* round to
    that many ``cox`` steps. A loop cut short ends on an iterate above its greatest
    fixpoint, so that round's ``y`` and ``z`` are supersets of the exact ones and still
    contain ``W`` (the early stop stays sound); the goal is then computed again, exactly,
    starting from those iterates. The last round of every goal is exact, with the final
    ``z``, so the winning set and the recorded iterates are the same BDDs as without the
    cap. It saves the step that would confirm each first-round ``x`` (the robot specs'
    first-round loops converge after two steps and need a third to confirm, while the
    exact round after them needs one), at the risk of one more round when an early
    ``z`` came out too large.

    ``split_cox`` picks how each ``cox`` is computed (None: split on FORCE orders): split
    through the moves into the parts of the target (see the module notes), or, like slugs,
    by quantifying ``sys_trans`` with the whole target. Both give the same BDDs. The split
    made the fixpoint of the compiler's and the synthetic robot specs 1.7x faster, but
    GenBuf 20 (declared order, sifting in the first pass) about 15% slower, hence the
    choice by order.
    """
    bdd = game.bdd
    enc = game.enc
    if split_cox is None:
        split_cox = enc.order == "force"
    n_goals = len(game.sys_live)
    z = bdd.true
    memo: dict[tuple[int, int, int], BDDNode] = {}  # (j, r, i) -> x of the previous round
    used: list[BDDNode | None] = [None] * n_goals  # the z goal j was last computed with
    recorded: list[list[tuple[BDDNode, BDDNode, BDDNode, BDDNode | None]] | None] = [None] * n_goals
    steps = [0] * n_goals
    computed = [False] * n_goals  # goal j has had its first (possibly capped) round
    rounds = 0
    j = 0
    reorder_until = n_goals if reorder == "first-pass" else 0
    watch = reorder == "adaptive"
    slow = 0.0
    if reorder is not None:
        bdd.configure(reordering=reorder_until > 0)
    reordering = bool(bdd.configure()["reordering"]) if hasattr(bdd, "configure") else False
    prime, fixed_order = enc.prime, False  # enc.primer() once the order is fixed
    while not all(u is not None and u == z for u in used):
        if used[j] is not None and used[j] == z:
            j = (j + 1) % n_goals  # nothing changed since goal j was computed
            continue
        rounds += 1
        if reorder is not None and rounds == reorder_until + 1:
            bdd.configure(reordering=False)
            reordering = False
        if not reordering and not fixed_order:
            prime, fixed_order = enc.primer(), True  # the order stays as it is from here on

        goal = game.sys_live[j]
        cap = first_cap if first_cap and not computed[j] else None
        computed[j] = True
        cut = False  # some nu X of this round was cut short by the cap
        # Gauss-Seidel: goal j sees the z narrowed by every goal computed before it.
        live = goal & prime(z)
        y = bdd.false
        keep = record and not reordering  # kept BDDs make sifting slow
        layers: list[tuple[BDDNode, BDDNode, BDDNode, BDDNode | None]] = []
        if split_cox:
            # The moves into (J_j & Z') | Y_r', kept up to date as y grows (the moves into a
            # union are the union of the moves into its parts, see Game.moves_into), joined
            # with the states and next inputs that break env_trans.
            base = game.moves_into(live)
        else:
            base = bdd.false
        done: list[tuple[BDDNode, BDDNode | None]] = []  # the last layer's x and its moves into x'
        r = 0
        while True:
            if split_cox:
                for x, into_x in done:
                    base |= into_x if into_x is not None else game.moves_into(prime(x))
                done = []
                blocked_or_base = ~game.env_trans | base
            else:
                target = live | prime(y)
            y_next = y
            for i, env_goal in enumerate(game.env_live):
                x = memo.get((j, r, i), bdd.true) & z
                avoid = ~env_goal
                pull = split_cox and game.env_live_split[i]
                aim = into_x = None
                n_cox = 0
                while True:
                    # cox((J_j & Z') | Y_r' | (!E_i & X')); split: forall x'. blocked_or_base | part
                    started = time.process_time() if watch else 0.0
                    if pull:
                        into_x = game.moves_into(prime(x))
                        part = avoid & into_x
                        pre = or_forall(blocked_or_base, part, enc.post_in)
                    elif split_cox:
                        part = game.moves_into(prime(x) & avoid)
                        pre = or_forall(blocked_or_base, part, enc.post_in)
                    else:
                        aim = target | (prime(x) & avoid)
                        pre, part = game.cox_moves(aim)
                    if watch:
                        took = time.process_time() - started
                        slow += took if took > SLOW_STEP_S else 0.0
                    if watch and slow > SLOW_TOTAL_S:
                        watch = False  # poor static order: sift now, then as "first-pass"
                        bdd.reorder()
                        bdd.configure(reordering=True)
                        reordering, keep = True, False
                        prime, fixed_order = enc.prime, False  # the pairs may not stay adjacent
                        recorded = [None] * n_goals
                        reorder_until = rounds + n_goals
                        logger.debug("slow step in goal round %d: reordering", rounds)
                    x_next = pre & z
                    if x_next == x:
                        break
                    x = x_next
                    into_x = None  # it was computed for the previous x
                    n_cox += 1
                    if cap is not None and n_cox >= cap:
                        cut = True  # x is above the fixpoint: this round is an over-approximation
                        break
                memo[(j, r, i)] = x
                if keep:
                    layers.append((x, base, part, aim))  # moves = base | part
                if split_cox:
                    done.append((x, into_x))
                y_next |= x
            r += 1
            stable = y_next == y or y_next == z  # y cannot grow beyond z
            y = y_next
            if stable:
                break
        for key in [k for k in memo if k[0] == j and k[1] >= r]:
            del memo[key]  # positions the next round may not reach
        z_new = z & y
        used[j] = None if cut else (z_new if z_new == z else z)
        z = z_new
        recorded[j] = layers if keep else None
        steps[j] = r
        if early_stop and not game.init_ok(z):
            logger.debug("initial condition fails after %d goal rounds (goal %d)", rounds, j)
            return Solution(None, False, None, rounds, True)
        j = (j + 1) % n_goals
    realizable = game.init_ok(z)
    its = Iterates(z, memo, steps, recorded, split_cox) if record else None
    logger.debug("winning set after %d goal rounds; realizable=%s", rounds, realizable)
    return Solution(z, realizable, its, rounds, False)
