"""Counterstrategies: how the environment defeats every controller of an unrealizable spec.

The environment's winning region is the complement of the system's, and dualising the
GR(1) fixpoint (Könighofer, "Debugging formal specifications with simplified
counterstrategies", MSc thesis, TU Graz, 2009, Sec. 4; Bloem et al., JCSS 2012) gives::

    not W = mu Z. \\/_j nu Y. /\\_i mu X. env_pre( (!J_j | Z') & Y' & (E_i | X') )

where ``env_pre(S) = exists x'. env_trans & forall y'. sys_trans -> S`` (it contains the
states where the system has no legal move). The environment keeps a memory ``(j, i)``:
it blocks system goal ``J_j`` forever (a ``J_j`` step may only drop it to a lower ``Z``
layer) while reaching its own goals ``E_i`` in turn.

:func:`counterstrategy` plays that strategy against a system that tries hard (it meets
the blocked goal whenever it legally can, else keeps its outputs) and records the run
until the system has no legal move, the run repeats (a lasso), or a step cap. The result
explains in words which guarantees fail and how.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any, Mapping

from .encoding import BDDNode, and_exists, restrict
from .fixpoint import solve
from .game import Game

logger = logging.getLogger(__name__)

#: Longest run recorded; beyond it the run is cut and says so.
MAX_STEPS = 60

Value = bool | int


@dataclass(frozen=True)
class Counterstrategy:
    """A short run on which the environment wins.

    ``kind`` is ``"init"`` (no initial outputs win), ``"deadlock"`` (at the last step the
    system has no outputs satisfying ``blocked`` together) or ``"liveness"`` (from
    ``loop_start`` the run repeats forever and ``goal`` never holds although the
    environment meets all its liveness assumptions); ``"cut"`` if the cap was hit.
    ``steps`` are valuations of inputs and outputs; for a deadlock the last entry has
    inputs only.
    """

    kind: str
    steps: tuple[dict[str, Value], ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    loop_start: int | None = None
    goal: str | None = None
    blocked: tuple[str, ...] = ()

    def explain(self) -> str:
        """The run in words, one line per step, and what it shows."""
        def show(d: Mapping[str, Value], names: tuple[str, ...]) -> str:
            return " ".join(f"{n}={int(d[n]) if isinstance(d[n], bool) else d[n]}" for n in names if n in d) or "-"

        lines = ["How the environment wins:"]
        for k, st in enumerate(self.steps):
            outs = show(st, self.outputs) if any(n in st for n in self.outputs) else "(none possible)"
            lines.append(f"  step {k}: inputs {show(st, self.inputs)}; outputs {outs}")
        blocked = " and ".join(f"`{b}`" for b in self.blocked)
        if self.kind == "init":
            lines.append(f"  No initial outputs satisfy {blocked} for these initial inputs."
                         if self.blocked else "  No initial outputs allowed here can win.")
        elif self.kind == "deadlock":
            last = len(self.steps) - 1
            lines.append(f"  At step {last} no outputs satisfy {blocked} together." if blocked
                         else f"  At step {last} the system has no legal outputs.")
        elif self.kind == "liveness":
            loop = f"steps {self.loop_start}-{len(self.steps) - 1}" if self.loop_start is not None else "the run"
            lines.append(f"  The environment repeats {loop} forever, meeting all its liveness "
                         f"assumptions, and `{self.goal}` never holds.")
        else:
            lines.append(f"  (run cut after {len(self.steps)} steps)")
        return "\n".join(lines)


class _EnvStrategy:
    """The layered fixpoint of the environment's winning region."""

    def __init__(self, game: Game):
        self.game = game
        bdd, enc = game.bdd, game.enc
        self.z_layers: list[BDDNode] = [bdd.false]  # Z_0 = {} < Z_1 < ...
        # per layer k (building Z_{k+1} from Z_k): per j: (Y, [per i: [X_1, X_2, ...]])
        self.detail: list[list[tuple[BDDNode, list[list[BDDNode]]]]] = []
        while True:
            z = self.z_layers[-1]
            zp = enc.prime(z)
            z_next = z
            per_j = []
            for goal in game.sys_live:
                block = ~goal | zp
                y = bdd.true
                while True:
                    guard = block & enc.prime(y)
                    y_next = bdd.true
                    xs_all = []
                    for env_goal in game.env_live:
                        x = bdd.false
                        xs: list[BDDNode] = []
                        while True:
                            x_next = game.env_pre(guard & (env_goal | enc.prime(x)))
                            if x_next == x:
                                break
                            x = x_next
                            xs.append(x)
                        xs_all.append(xs)
                        y_next &= x
                    if y_next == y:
                        break
                    y = y_next
                per_j.append((y, xs_all))
                z_next |= y
            if z_next == z:
                break
            self.detail.append(per_j)
            self.z_layers.append(z_next)

    def hardest_first(self, u: BDDNode, primed: bool) -> BDDNode:
        """The part of ``u`` (a set of states, or of next states if ``primed``) in the
        environment's highest layer: the system's best try, so the run is convincing."""
        bdd, enc = self.game.bdd, self.game.enc
        for k in range(len(self.z_layers) - 1, 0, -1):
            band = self.z_layers[k] & ~self.z_layers[k - 1]
            part = u & (enc.prime(band) if primed else band)
            if part != bdd.false:
                return part
        return u

    def rank(self, state: Mapping[str, bool]) -> tuple[int, int] | None:
        """``(k, j)``: the first layer whose ``Y_j`` holds ``state``, or None if the system wins."""
        bdd = self.game.bdd
        for k, per_j in enumerate(self.detail):
            for j, (y, _) in enumerate(per_j):
                if restrict(bdd, dict(state), y) == bdd.true:
                    return k, j
        return None

    def target(self, k: int, j: int, i: int, state: Mapping[str, bool]) -> BDDNode:
        """Transitions (over next bits) the environment must force from ``state``."""
        game, enc, bdd = self.game, self.game.enc, self.game.bdd
        y, xs_all = self.detail[k][j]
        xs = xs_all[i]
        cur = dict(state)
        m = next((m for m, x in enumerate(xs) if restrict(bdd, cur, x) == bdd.true), None)
        lower = xs[m - 1] if m else bdd.false
        guard = (~game.sys_live[j] | enc.prime(self.z_layers[k])) & enc.prime(y)
        if m is None:  # not in this X: just stay blocking (cannot happen on a winning run)
            return restrict(bdd, cur, guard)
        return restrict(bdd, cur, guard & (game.env_live[i] | enc.prime(lower)))


def _pick_pref(bdd: Any, u: BDDNode, bits: list[str], pref: Mapping[str, bool]) -> dict[str, bool] | None:
    """An assignment of ``bits`` satisfying ``u`` that keeps preferred values where it can."""
    if u == bdd.false:
        return None
    out: dict[str, bool] = {}
    for b in bits:
        want = pref.get(b, False)
        v = restrict(bdd, {b: want}, u)
        if v == bdd.false:
            want = not want
            v = restrict(bdd, {b: want}, u)
        out[b] = want
        u = v
    return out


def counterstrategy(game: Game) -> Counterstrategy:
    """A run of the environment's winning strategy on the (unrealizable) ``game``."""
    enc, bdd, spec = game.enc, game.bdd, game.spec
    inputs, outputs = tuple(spec.inputs), tuple(spec.outputs)
    sol = solve(game, record=False, early_stop=False, reorder=None)
    win = sol.winning
    names = {k: spec.conjunct_name(*k) for k, _ in game.sys_init_parts + game.sys_trans_parts}

    def values(bits: Mapping[str, bool], primed: bool = False, which=None) -> dict[str, Value]:
        return enc.decode(bits, list(which or inputs + outputs), primed)

    # ---- initial state
    if game.robotics_init:
        bad = game.env_init & game.sys_init & ~win
        start = bdd.pick(bad, care_vars=set(enc.pre))
        assert start is not None, "counterstrategy of a realizable game"
        state = {b: start.get(b, False) for b in enc.pre}
    else:
        bad_in = game.env_init & ~and_exists(game.sys_init, win, enc.pre_out)
        x0 = bdd.pick(bad_in, care_vars=set(enc.pre_in))
        assert x0 is not None, "counterstrategy of a realizable game"
        x0 = {b: x0.get(b, False) for b in enc.pre_in}
        choices = restrict(bdd, x0, game.sys_init) if x0 else game.sys_init
        if choices == bdd.false:
            blocked = _blocking(bdd, [(k, restrict(bdd, x0, u) if x0 else u) for k, u in game.sys_init_parts],
                                enc.pre_out, names) or ["the ranges of the outputs"]
            return Counterstrategy("init", (values(x0, which=inputs),), inputs, outputs, blocked=tuple(blocked))
        env = _EnvStrategy(game)
        y0 = _pick_pref(bdd, env.hardest_first(choices, primed=False), enc.pre_out, {}) or {}
        state = {**x0, **y0}
    if game.robotics_init:
        env = _EnvStrategy(game)
    steps: list[dict[str, Value]] = [values(state)]
    rank = env.rank(state)
    if rank is None:  # pragma: no cover - contradicts the fixpoint
        raise AssertionError("initial state is not losing for the system")
    k, j = rank
    i = 0
    seen: dict[tuple, int] = {}
    goal_names = [spec.conjunct_name(*key) if key else "TRUE" for key in game.sys_live_keys]
    while len(steps) <= MAX_STEPS:
        key = (tuple(state[b] for b in enc.pre), k, j, i)
        if key in seen:
            return Counterstrategy("liveness", tuple(steps[:-1]), inputs, outputs, seen[key], goal_names[j])
        seen[key] = len(steps) - 1
        must = env.target(k, j, i, state)            # over next bits
        trans_here = restrict(bdd, state, game.sys_trans)   # over next bits
        env_here = restrict(bdd, state, game.env_trans)
        good_inputs = env_here & ~and_exists(trans_here, ~must, enc.post_out)
        pref_in = {b + "'": state[b] for b in enc.pre_in}
        xp = _pick_pref(bdd, good_inputs, enc.post_in, pref_in)
        if xp is None:  # pragma: no cover - contradicts the fixpoint
            raise AssertionError("environment strategy has no move")
        legal = restrict(bdd, xp, trans_here) if xp else trans_here
        if legal == bdd.false:
            blocked = _blocking(bdd, [(kk, restrict(bdd, {**state, **xp}, u)) for kk, u in game.sys_trans_parts],
                                enc.post_out, names) or ["the ranges of the outputs"]
            steps.append(values(xp, primed=True, which=inputs))
            return Counterstrategy("deadlock", tuple(steps), inputs, outputs, blocked=tuple(blocked))
        # The system tries hard: stay where the environment has the most work left,
        # then meet the blocked goal if it can, then keep its outputs.
        best = env.hardest_first(legal, primed=True)
        goal_here = restrict(bdd, {**state, **xp}, game.sys_live[j])
        try_goal = best & goal_here
        pref_out = {b + "'": state[b] for b in enc.pre_out}
        yp = _pick_pref(bdd, try_goal if try_goal != bdd.false else best, enc.post_out, pref_out) or {}
        full = {**state, **xp, **yp}
        env_met = restrict(bdd, full, game.env_live[i]) == bdd.true
        state = {b: full[b + "'"] for b in enc.pre}
        steps.append(values(state))
        new_rank = env.rank(state)
        if new_rank is None:  # pragma: no cover - the environment strategy keeps the play losing
            raise AssertionError("environment strategy let the system win")
        if new_rank[0] < k:
            k, j = new_rank
            i = 0
            seen.clear()
        elif env_met:
            i = (i + 1) % len(game.env_live)
    return Counterstrategy("cut", tuple(steps), inputs, outputs)


def _blocking(bdd: Any, parts: list[tuple[tuple[str, int], BDDNode]], qvars: list[str],
              names: Mapping[tuple[str, int], str]) -> list[str]:
    """A minimal subset of ``parts`` with no common satisfying assignment of ``qvars``."""
    def sat(sub: list[tuple[tuple[str, int], BDDNode]]) -> bool:
        u = bdd.true
        for _, v in sub:
            u &= v
        return (bdd.exist(qvars, u) if qvars else u) != bdd.false

    if sat(parts):
        return []
    keep = list(parts)
    for p in list(parts):
        trial = [q for q in keep if q is not p]
        if not sat(trial):
            keep = trial
    return [names[k] for k, _ in keep]
