"""A winning strategy from the fixpoint iterates, and the moves it makes.

Strategy extraction follows Bloem et al., JCSS 2012, Sec. 5 (and slugs'
``extensionExtractExplicitStrategy.hpp``): a strategy state is a valuation plus the
index ``j`` of the system goal being pursued. For goal ``j`` the iterates of the last
fixpoint pass give transition sets, in the order they were found::

    T(j, r, i) = sys_trans & ((J_j & Z') | Y(j, r)' | (!E_i & X(j, r, i)'))

and the strategy ``S_j`` takes, for each state and next input, the *first*
``T(j, r, i)`` that has a move. ``S_j`` is never built as one BDD: it is evaluated per
state (a few cofactors of BDDs the fixpoint already computed), which costs far less than
the whole relation for the few hundred states a robot controller reaches. Along any play the rank ``(r, i)`` never increases, and
while it stays put the environment misses goal ``E_i``, so either the environment
breaks an assumption or ``J_j`` is reached; then ``j`` advances (past every goal the
same transition also meets, slugs' "stuttering avoidance").

Determinism: among the moves ``S_j`` allows, an output bit keeps its current value
when it can (bits in declaration order, integers least significant bit first);
initial outputs prefer 0/FALSE the same way. :meth:`Strategy.moves` applies this rule to
all next inputs of a state at once (symbolically) and :meth:`Strategy.successor` to one;
they agree, so explicit and symbolic controllers behave identically.
"""
from __future__ import annotations

import logging
from typing import Iterator, Mapping, Sequence

from .encoding import BDDNode, and_exists, restrict
from .fixpoint import Iterates
from .game import Game

logger = logging.getLogger(__name__)

Bits = tuple[bool, ...]  # values of ``enc.pre`` (current bits) in order


class Strategy:
    """The strategies ``S_j`` (as prioritised fixpoint entries) and the initial states."""

    def __init__(self, game: Game, iterates: Iterates):
        self.game = game
        self.enc = game.enc
        self.bdd = game.bdd
        self.winning = iterates.z
        enc, bdd = self.enc, self.bdd
        self._iterates = iterates
        #: per goal, the ``x`` of each entry in priority order, for :meth:`explicit_moves`
        self._xs: list[list[BDDNode]] = [iterates.xs(game, j) for j in range(len(game.sys_live))]
        # Per goal, the moves and the targets of each entry (same order), built when first
        # needed (an explicit controller mostly does without them), except the moves the
        # fixpoint could not record: those are recomputed now, while the caller may let
        # CUDD sift (see ltl.synthesis).
        self._moves: dict[int, list[BDDNode]] = {
            j: [moves for _, moves in iterates.entries(game, j)]
            for j in range(len(game.sys_live)) if not iterates.has_moves(j)}
        self._ys: dict[int, list[BDDNode]] = {}
        self._trans: BDDNode | None = None
        self._points: dict[Bits, tuple[BDDNode, bool, int | None, dict[int, bool]]] = {}
        self._cofactors: dict[tuple[BDDNode, Bits], BDDNode] = {}
        self._supports: dict[BDDNode, tuple[str, ...]] = {}
        if game.robotics_init:
            self.init = game.env_init & game.sys_init
        else:
            self.init = self._prefer(game.sys_init & iterates.z, enc.pre_out, None) & game.env_init
        self._pre_set = set(enc.pre)
        self._post_set = set(enc.post)
        self._in_set = set(enc.post_in)

    @property
    def num_goals(self) -> int:
        return len(self._xs)

    def entries(self, j: int) -> list[tuple[BDDNode, BDDNode]]:
        """Goal ``j``'s ``(moves, target)`` entries in priority order (see :class:`~ltl.fixpoint.Iterates`)."""
        moves = self._moves.get(j)
        if moves is None:
            moves = self._moves[j] = [m for _, m in self._iterates.entries(self.game, j)]
        return list(zip(moves, self._iterates.aims(self.game, j)))  # the aims are cached there

    def relation(self, j: int) -> BDDNode:
        """``S_j`` as one BDD over current and next bits (for export or inspection; the
        controllers never need it): each (state, next input) takes the moves of the first
        entry that has one."""
        bdd = self.bdd
        covered = bdd.false
        rel = bdd.false
        for moves, aim in self.entries(j):
            new = moves & ~covered
            if new == bdd.false:
                continue
            rel |= new & aim
            covered |= new
        return rel & self.game.sys_trans

    # ------------------------------------------------------------ determinisation
    def _prefer(self, rel: BDDNode, bits: Sequence[str], current: Mapping[str, bool] | None) -> BDDNode:
        """``rel`` made a function of everything but ``bits``: each bit in order keeps its
        preferred value (``current[bit]`` for next bits, FALSE for initial ones) if possible."""
        bdd = self.bdd
        support = bdd.support(rel)
        live = [b for b in bits if b in support]
        for k, b in enumerate(live):
            pref = current[self.enc.unprime_map.get(b, b)] if current is not None else False
            lit = bdd.var(b) if pref else ~bdd.var(b)
            # can the preferred value of b be completed by some value of the later bits?
            can = and_exists(rel, lit, live[k:])
            rel = rel & bdd.ite(can, lit, ~lit)
        # Bits the relation does not mention keep their preferred value too.
        fixed = {b: (current[self.enc.unprime_map.get(b, b)] if current is not None else False)
                 for b in bits if b not in support}
        if fixed:
            rel = rel & bdd.cube(fixed)
        return rel

    # ------------------------------------------------------------ initial states
    def initial_states(self) -> Iterator[Bits]:
        """Every initial state of the strategy, in a deterministic order."""
        enc = self.enc
        for a in self.bdd._pick_iter(self.init, care_vars=self._pre_set):
            yield tuple(a[b] for b in enc.pre)

    def initial_for(self, in_bits: Mapping[str, bool], out_bits: Mapping[str, bool] | None = None) -> Bits | None:
        """The initial state for these current-input bits (and outputs, if given), or None."""
        bdd, enc = self.bdd, self.enc
        u = restrict(bdd, dict(in_bits), self.init) if in_bits else self.init
        if out_bits is not None:
            u = restrict(bdd, dict(out_bits), u) if out_bits else u
            return tuple({**in_bits, **out_bits}[b] for b in enc.pre) if u == bdd.true else None
        if u == bdd.false:
            return None
        u = self._prefer(u, enc.pre_out, None)
        a = bdd.pick(u, care_vars=set(enc.pre_out)) or {}
        full = {**in_bits, **a}
        return tuple(full.get(b, False) for b in enc.pre)

    # ------------------------------------------------------------ moves
    def _state_rel(self, state: Bits, j: int) -> tuple[BDDNode, dict[str, bool]]:
        """The moves of ``S_j`` from one state, over next bits: for each next input the
        environment allows, the responses of the first entry that has one."""
        cur = dict(zip(self.enc.pre, state))
        bdd = self.bdd
        todo = restrict(bdd, cur, self.game.env_trans)
        rel = bdd.false
        for moves, aim in self.entries(j):
            if todo == bdd.false:
                break
            m = restrict(bdd, cur, moves) & todo
            if m == bdd.false:
                continue
            rel |= m & restrict(bdd, cur, aim)
            todo &= ~m
        return rel & restrict(bdd, cur, self.game.sys_trans), cur

    def _choose(self, rel: BDDNode, cur: Mapping[str, bool]) -> dict[str, bool]:
        """Next outputs for one next input: ``rel`` is over next outputs only (non-empty);
        each output bit in order keeps its current value if some completion allows it."""
        bdd, enc = self.bdd, self.enc
        support = bdd.support(rel)
        out: dict[str, bool] = {}
        for b in enc.post_out:
            pref = cur[enc.unprime_map[b]]
            if b in support:
                r = bdd.let({b: pref}, rel)
                if r == bdd.false:
                    pref = not pref
                    r = bdd.let({b: pref}, rel)
                rel = r
            out[b] = pref
        return out

    def moves(self, state: Bits, j: int) -> Iterator[tuple[Bits, int]]:
        """Every ``(next state, next goal)`` for the next inputs the environment may choose.

        The relation is cofactored to the state (small BDDs over next bits); the next
        inputs for which every output can stay unchanged are enumerated at once, and the
        others one by one through :meth:`_choose`, exactly as :meth:`successor` does.
        """
        enc, bdd = self.enc, self.bdd
        rel, cur = self._state_rel(state, j)
        if rel == bdd.false:
            return
        goal = restrict(bdd, cur, self.game.sys_live[j])
        post = enc.post
        stay_cube = {b + "'": cur[b] for b in enc.pre_out}
        if stay_cube:
            stay_inputs = restrict(bdd, stay_cube, rel)
            rest = rel & ~stay_inputs
            det = stay_inputs & bdd.cube(stay_cube)
        else:
            rest, det = bdd.false, rel
        for part, hit in ((det & goal, True), (det & ~goal, False)):
            if part == bdd.false:
                continue
            for a in bdd._pick_iter(part, care_vars=self._post_set):
                yield tuple([a[b] for b in post]), (self._advance(cur, a, j) if hit else j)
        if rest == bdd.false:
            return
        for x in bdd._pick_iter(bdd.exist(enc.post_out, rest), care_vars=self._in_set):
            a = {**x, **self._choose(bdd.let(x, rest) if x else rest, cur)}
            hit = restrict(bdd, a, goal) == bdd.true
            yield tuple([a[b] for b in post]), (self._advance(cur, a, j) if hit else j)

    # ------------------------------------------------------------ explicit moves
    #: :meth:`explicit_moves` lists a state's legal successors one by one; beyond this
    #: many it leaves the state to the symbolic :meth:`moves`.
    EXPLICIT_SUCCESSORS = 256

    def _y_layers(self, j: int) -> list[BDDNode]:
        """``Y_0 = FALSE, Y_1, ..., Y_R`` of goal ``j``'s last pass, rebuilt from its ``x``."""
        ys = self._ys.get(j)
        if ys is None:
            n_env = len(self.game.env_live)
            xs = self._xs[j]
            ys = [self.bdd.false]
            for r in range(len(xs) // n_env):
                y = ys[-1]
                for x in xs[r * n_env:(r + 1) * n_env]:
                    y = y | x
                ys.append(y)
            self._ys[j] = ys
        return ys

    def _point(self, t: Bits, j: int) -> tuple[BDDNode, bool, int | None, dict[int, bool]]:
        """What the ranking needs about a next state ``t`` (current-bit values): its cube,
        whether it is winning, the first ``r`` with ``t`` in ``Y_r``, and its membership in
        the ``x`` of the entries just before that layer. Cached: states recur as successors."""
        key = t + (j,)  # type: ignore[operator]
        hit = self._points.get(key)  # type: ignore[arg-type]
        if hit is not None:
            return hit
        bdd = self.bdd
        false = bdd.false
        cube = bdd.cube(dict(zip(self.enc.pre, t)))
        ys = self._y_layers(j)
        winning = (self.winning & cube) != false
        first: int | None = None
        if len(ys) > 1 and (ys[-1] & cube) != false:
            lo, hi = 1, len(ys) - 1  # smallest r with t in Y_r: Y_r only grows
            while lo < hi:
                mid = (lo + hi) // 2
                if (ys[mid] & cube) != false:
                    hi = mid
                else:
                    lo = mid + 1
            first = lo
        inside: dict[int, bool] = {}
        if first is not None:
            n_env = len(self.game.env_live)
            xs = self._xs[j]
            for k in range((first - 1) * n_env, first * n_env):
                inside[k] = (xs[k] & cube) != false
        out = (cube, winning, first, inside)
        self._points[key] = out  # type: ignore[index]
        return out

    def explicit_moves(self, state: Bits, j: int) -> list[tuple[Bits, int]] | None:
        """The same moves as :meth:`moves`, found by listing the state's legal successors.

        An entry's targets are ``(J_j & Z') | Y_r' | (!E_i & X_(r,i)')`` (see
        :class:`~ltl.fixpoint.Iterates`), so the first entry a successor ``t`` meets
        follows from the first layer ``Y_r`` holding ``t`` (a binary search: the layers
        grow) and the ``x`` of the entries just before it; the first entry with a move
        for a next input is the smallest such rank over that input's successors, and
        the output preference picks among the successors of that rank. For the robot
        specs (a few successors per state) this costs a few BDD-times-minterm
        conjunctions per successor instead of cofactoring every entry per state.
        Returns None when the state has more than :data:`EXPLICIT_SUCCESSORS` legal
        successors (the caller then uses :meth:`moves`), and the moves in input order
        otherwise (the order may differ from :meth:`moves`; the moves do not).
        """
        enc, bdd, game = self.enc, self.bdd, self.game
        if self._trans is None:
            self._trans = game.env_trans & game.sys_trans
        cur = dict(zip(enc.pre, state))
        succ = restrict(bdd, cur, self._trans)
        if succ == bdd.false:
            return []
        n_in = len(enc.post_in)
        by_input: dict[Bits, list[Bits]] = {}
        for count, a in enumerate(bdd._pick_iter(succ, care_vars=self._post_set)):
            if count >= self.EXPLICIT_SUCCESSORS:
                return None
            t = tuple(a[b] for b in enc.post)
            by_input.setdefault(t[:n_in], []).append(t)
        # J_j and the E_i at this state, as functions of the next state on current bits.
        goal = self._at_state(game.sys_live[j], cur)
        envs = [self._at_state(e, cur) for e in game.env_live]
        n_env = len(envs)
        n_entries = len(self._xs[j])
        never = n_entries

        def holds(u: BDDNode, cube: BDDNode) -> bool:
            if u == bdd.true:
                return True
            if u == bdd.false:
                return False
            return (u & cube) != bdd.false

        def rank(t: Bits) -> int:
            cube, winning, first, inside = self._point(t, j)
            if winning and holds(goal, cube):
                return 0
            if first is None:
                return never
            r = first - 1
            for i in range(n_env):
                if inside[r * n_env + i] and not holds(envs[i], cube):
                    return r * n_env + i
            return first * n_env if first * n_env < n_entries else never

        out_pref = [cur[b] for b in enc.pre_out]
        moves: list[tuple[Bits, int]] = []
        for _, group in sorted(by_input.items()):  # inputs in a fixed order (enumeration order is not)
            ranks = [rank(t) for t in group]
            best = min(ranks)
            if best >= never:
                continue  # no entry has a move for this input
            cands = [t for t, k in zip(group, ranks) if k == best]
            for b, pref in enumerate(out_pref):  # each output bit keeps its value if it can
                if len(cands) == 1:
                    break
                keep = [t for t in cands if t[n_in + b] == pref]
                if keep:
                    cands = keep
            t = cands[0]
            nxt = j
            if holds(goal, self._point(t, j)[0]):
                nxt = self._advance(cur, dict(zip(enc.post, t)), j)
            moves.append((t, nxt))
        return moves

    def _at_state(self, u: BDDNode, cur: Mapping[str, bool]) -> BDDNode:
        """``u`` (over current and next bits) at the current state ``cur``, as a set of next
        states on current bits; cached by the current bits ``u`` depends on."""
        key = (u, tuple(cur[b] for b in self._current_support(u)))
        hit = self._cofactors.get(key)
        if hit is None:
            r = restrict(self.bdd, {b: cur[b] for b in self._current_support(u)}, u)
            hit = r if r == self.bdd.true or r == self.bdd.false else self.enc.unprime(r)
            self._cofactors[key] = hit
        return hit

    def _current_support(self, u: BDDNode) -> tuple[str, ...]:
        sup = self._supports.get(u)
        if sup is None:
            sup = tuple(b for b in self.enc.pre if b in self.bdd.support(u))
            self._supports[u] = sup
        return sup

    def successor(self, state: Bits, j: int, in_bits: Mapping[str, bool]) -> tuple[Bits, int] | None:
        """The move for one next input (primed bit names), or None if it has no move."""
        enc, bdd = self.enc, self.bdd
        rel, cur = self._state_rel(state, j)
        rel = restrict(bdd, dict(in_bits), rel)
        if rel == bdd.false:
            return None
        a = {**in_bits, **self._choose(rel, cur)}
        nxt = tuple(a.get(b, False) for b in enc.post)
        hit = restrict(bdd, {**cur, **a}, self.game.sys_live[j]) == bdd.true
        return nxt, (self._advance(cur, a, j) if hit else j)

    def _advance(self, cur: Mapping[str, bool], post: Mapping[str, bool], j: int) -> int:
        """Next goal after a transition that meets goal ``j``: skip goals it also meets."""
        n = self.num_goals
        nxt = (j + 1) % n
        full = None
        while nxt != j:
            if full is None:
                full = {**cur, **post}
            if restrict(self.bdd, full, self.game.sys_live[nxt]) != self.bdd.true:
                break
            nxt = (nxt + 1) % n
        return nxt

    def env_allows(self, state: Bits, in_bits: Mapping[str, bool]) -> bool:
        cur = dict(zip(self.enc.pre, state))
        return restrict(self.bdd, {**cur, **in_bits}, self.game.env_trans) == self.bdd.true
