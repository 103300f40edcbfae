"""Bit-blasting a :class:`~ltl.spec.Spec` onto BDDs (``dd.cudd``, else ``dd.autoref``).

Each Boolean is one BDD variable and each integer ``x: lo...hi`` is ``nbits`` variables
holding ``x - lo`` in binary, little endian, named like slugs' bits (``x@0``, ``x@1``...).
Every bit has a current copy ``b`` and a next copy ``b'``, declared *adjacent* (current,
next, current, next, ...), which keeps the transition relations small and makes
priming a cheap swap of neighbouring levels; CUDD's dynamic reordering (sifting) then
moves the pairs.

Integer arithmetic is exact: ``+`` is a ripple-carry adder that grows by one bit, and
comparisons zero-extend both sides. The implicit range of an integer (see
:mod:`ltl.spec`) is :meth:`Encoding.range_constraint`; the game adds it to the owner's
init and trans.
"""
from __future__ import annotations

import logging
from typing import Any, Callable, Iterable, Mapping, Sequence

from .formula import (Add, And, Bit, Compare, Const, Formula, Iff, Implies, IntVar, Not, Num, Or, Var,
                      Xor, iter_nodes, to_infix)
from .spec import Spec, Variable

logger = logging.getLogger(__name__)

try:  # CUDD backend from the dd wheel; the pure-Python one is a slow fallback.
    import dd.cudd as _backend
    BACKEND = "cudd"
except ImportError:  # pragma: no cover - the wheel ships CUDD
    import dd.autoref as _backend  # type: ignore[no-redef]
    BACKEND = "autoref"
    logger.warning("dd.cudd is not available; using the slow pure-Python dd.autoref backend")

BDDNode = Any  # dd.cudd.Function or dd.autoref.Function


def new_manager(memory_bytes: int | None = None) -> Any:
    """A BDD manager that starts small and may grow to ``memory_bytes``.

    CUDD's start-up cost grows with the memory it is told about (about 6 ms for 2 GiB,
    0.3 ms for 64 MiB), which matters for the many small robot specs, so the manager is
    created small and then allowed to grow (default limit: 2 GiB, or a quarter of
    physical memory if that is less).
    """
    if BACKEND != "cudd":  # pragma: no cover
        return _backend.BDD()
    if memory_bytes is None:
        try:
            from dd import _utils
            total = _utils.total_memory()
        except Exception:  # noqa: BLE001 - memory probing is best effort
            total = None
        memory_bytes = min(2 * 2**30, total // 4) if total else 2**30
    bdd = _backend.BDD(memory_estimate=min(memory_bytes, 2**26), initial_cache_size=2**12)
    # Sifting may grow the BDDs by 5% while moving a variable (CUDD's default is 20%):
    # cheaper reorderings that find orders as good (see bench/results).
    bdd.configure(max_memory=memory_bytes, loose_up_to=max(memory_bytes // 160, 2**16), max_growth=1.05)
    return bdd


def and_exists(u: BDDNode, v: BDDNode, qvars: Iterable[str]) -> BDDNode:
    """``exists qvars. u & v`` in one CUDD pass (no intermediate conjunction)."""
    if BACKEND == "cudd":
        return _backend.and_exists(u, v, qvars)
    return u.bdd.exist(qvars, u & v)  # pragma: no cover


def or_forall(u: BDDNode, v: BDDNode, qvars: Iterable[str]) -> BDDNode:
    """``forall qvars. u | v`` in one CUDD pass."""
    if BACKEND == "cudd":
        return _backend.or_forall(u, v, qvars)
    return u.bdd.forall(qvars, u | v)  # pragma: no cover


def restrict(bdd: Any, values: Mapping[str, bool], u: BDDNode) -> BDDNode:
    """``u`` with the named bits fixed (like ``bdd.let``), and a no-op for no bits."""
    return bdd.let(dict(values), u) if values else u


def _edges(spec: Spec) -> list[list[str]]:
    """Hyperedges for ordering: the variables of each conjunct (each top-level ``&`` argument)."""
    edges: list[list[str]] = []
    for section in ("env_init", "sys_init", "env_trans", "sys_trans", "env_liveness", "sys_liveness"):
        for c in spec.section(section):
            parts = c.formula.args if isinstance(c.formula, And) else (c.formula,)
            for part in parts:
                support = sorted({n.name for n in iter_nodes(part) if isinstance(n, (Var, Bit, IntVar))})
                if len(support) > 1:
                    edges.append(support)
    return edges


def _span(edges: list[list[str]], pos: Mapping[str, float]) -> float:
    return sum(max(pos[v] for v in e) - min(pos[v] for v in e) for e in edges)


def force_order(spec: Spec, iterations: int = 30, edges: list[list[str]] | None = None) -> list[str]:
    """A static variable order that keeps variables of the same constraints together.

    The FORCE heuristic (Aloul, Markov, Sakallah, "FORCE: a fast and easy-to-implement
    variable-ordering heuristic", GLSVLSI 2003): each conjunct (each top-level ``&``
    argument) is a hyperedge over its variables; every variable moves to the mean centre
    of its hyperedges, repeatedly, and the order with the smallest total edge span wins.
    Starts from the declaration order (so it never does worse by this measure) and stops
    when the order stops changing.
    """
    names = [v.name for v in spec.variables]
    edges = _edges(spec) if edges is None else edges
    if not edges:
        return names
    index = {n: k for k, n in enumerate(names)}
    ids = [[index[v] for v in e] for e in edges]
    pos = list(range(len(names)))
    best, best_span = list(pos), sum(max(pos[v] for v in e) - min(pos[v] for v in e) for e in ids)
    for _ in range(iterations):
        total = [0.0] * len(names)
        count = [0] * len(names)
        for e in ids:
            centre = sum(pos[v] for v in e) / len(e)
            for v in e:
                total[v] += centre
                count[v] += 1
        order = sorted(range(len(names)), key=lambda v: (total[v] / count[v] if count[v] else pos[v], pos[v]))
        new = [0] * len(names)
        for k, v in enumerate(order):
            new[v] = k
        if new == pos:
            break
        pos = new
        span = sum(max(pos[v] for v in e) - min(pos[v] for v in e) for e in ids)
        if span < best_span:
            best, best_span = list(pos), span
    return sorted(names, key=lambda n: best[index[n]])


#: ``order="auto"`` uses the FORCE order when it cuts the total constraint span to at most
#: this fraction of the declared order's. Measured ratios: 0.36 for the compiler's 8-cube
#: sorting spec and 0.27-0.38 for most synthetic robot specs, where FORCE makes synthesis
#: 2-4x faster; 0.41-0.44 for AMBA and 0.43-0.80 for GenBuf, whose declared order suits
#: CUDD's sifting better. A heuristic with a thin margin (AMBA jcss12_3: 0.413).
FORCE_GAIN = 0.40


def choose_order(spec: Spec) -> tuple[str, list[str]]:
    """``("force", order)`` if FORCE makes the constraints much more local, else ``("declared", ...)``."""
    declared = [v.name for v in spec.variables]
    edges = _edges(spec)
    if not edges:
        return "declared", declared
    forced = force_order(spec, edges=edges)
    span_declared = _span(edges, {n: float(k) for k, n in enumerate(declared)})
    span_forced = _span(edges, {n: float(k) for k, n in enumerate(forced)})
    if span_forced <= FORCE_GAIN * span_declared:
        return "force", forced
    return "declared", declared


class Encoding:
    """The variables of ``spec`` as BDD bits, and a memoised formula-to-BDD translation.

    ``order``: ``"force"`` declares the variables in :func:`force_order`, ``"declared"``
    keeps the spec's order (inputs, then outputs) like slugs, and ``"auto"`` (default)
    picks one by :func:`choose_order`; ``self.order`` says which was used.
    """

    def __init__(self, spec: Spec, bdd: Any | None = None, order: str = "auto"):
        self.spec = spec
        self.bdd = bdd if bdd is not None else new_manager()
        #: variable name -> its current-state bit names, least significant first
        self.bits: dict[str, list[str]] = {}
        self.vars: dict[str, Variable] = {v.name: v for v in spec.variables}
        self.pre_in: list[str] = []
        self.pre_out: list[str] = []
        for owner, vars_ in ((self.pre_in, spec.env_vars), (self.pre_out, spec.sys_vars)):
            for v in vars_:
                names = [v.name] if v.is_bool else [f"{v.name}@{i}" for i in range(v.nbits)]
                self.bits[v.name] = names
                owner.extend(names)
        if order == "auto":
            order, names = choose_order(spec)
        elif order == "force":
            names = force_order(spec)
        elif order == "declared":
            names = [v.name for v in spec.variables]
        else:
            raise ValueError(f"unknown variable order {order!r}")
        self.order = order
        declared = [b for name in names for b in self.bits[name]]
        for name in declared:
            self.bdd.add_var(name)
            self.bdd.add_var(name + "'")
        self.post_in = [b + "'" for b in self.pre_in]
        self.post_out = [b + "'" for b in self.pre_out]
        self.pre = self.pre_in + self.pre_out
        self.post = self.post_in + self.post_out
        self.prime_map = dict(zip(self.pre, self.post))
        self.unprime_map = dict(zip(self.post, self.pre))
        self._memo: dict[tuple[int, Formula], BDDNode] = {}
        self._compares: dict[Formula, BDDNode] = {}  # by structure, see formula()

    # ------------------------------------------------------------ renaming
    def prime(self, u: BDDNode) -> BDDNode:
        """``u`` over current bits, moved to next bits (``u`` must not mention next bits)."""
        if BACKEND == "cudd":
            return self.bdd._swap(u, self.prime_map)
        return self.bdd.let(self.prime_map, u)  # pragma: no cover

    def primer(self) -> Callable[[BDDNode], BDDNode]:
        """A function that does what :meth:`prime` does, as fast as the current order allows.

        CUDD's variable swap rebuilds its argument through a table local to the call, so
        nothing carries over from one call to the next. When every current bit sits
        directly above its next bit, ``exists pre. u & (pre <-> post)`` is the same BDD, is
        computed through CUDD's shared cache, and measured about twice as fast on the
        compiler's specs; the equivalence relation then has three nodes per bit. After
        sifting has pulled pairs apart it grows (20,000 nodes for GenBuf 20, where it is 17
        times slower than the swap), so then the swap is returned. The result is exact
        either way; only the speed depends on the order, so a caller that lets the order
        change should ask again.
        """
        if BACKEND != "cudd" or not self.pre:
            return self.prime
        bdd = self.bdd
        if any(bdd.level_of_var(b) + 1 != bdd.level_of_var(b + "'") for b in self.pre):
            return self.prime
        eq = bdd.true
        for b in reversed(self.pre):
            eq &= bdd.apply("equiv", bdd.var(b), bdd.var(b + "'"))
        pre = self.pre

        def prime(u: BDDNode) -> BDDNode:
            return and_exists(u, eq, pre)
        return prime

    def unprime(self, u: BDDNode) -> BDDNode:
        """``u`` over next bits, moved to current bits (``u`` must not mention current bits)."""
        if BACKEND == "cudd":
            return self.bdd._swap(u, self.prime_map)
        return self.bdd.let(self.unprime_map, u)  # pragma: no cover

    # ------------------------------------------------------------ formulas
    def formula(self, f: Formula) -> BDDNode:
        """The BDD of a temporal-free formula (memoised per node).

        Integer comparisons are also memoised *by structure* across formulas: they are the
        costly nodes (adders and comparators, bit by bit) and recur across conjuncts (the
        compiler's 8-cube specs have 84 distinct comparisons among 364), so each is encoded
        once and the walk does not descend into one already encoded. Boolean connectives
        cost one BDD operation each and are encoded per formula, in the same order as
        always: that order decides where CUDD's sifting runs while the game is built, and
        a structural memo for every node, which changes it, found orders that made the
        GenBuf 20 and 30 fixpoints 1.25-1.5x slower (and GenBuf 10 2.6x faster).
        """
        key = (id(f), f)
        hit = self._memo.get(key)
        if hit is not None:
            return hit
        compares = self._compares
        vals: dict[int, Any] = {}
        seen: set[int] = set()
        stack: list[tuple[Formula, bool]] = [(f, False)]
        while stack:  # children before parents, each node once (as iter_nodes walks)
            node, expanded = stack.pop()
            if expanded:
                r = self._node(node, [vals[id(c)] for c in node.children()])
                vals[id(node)] = r
                if type(node) is Compare:
                    compares[node] = r
                continue
            if id(node) in seen:
                continue
            seen.add(id(node))
            if type(node) is Compare:
                hit = compares.get(node)
                if hit is not None:
                    vals[id(node)] = hit
                    continue
            stack.append((node, True))
            for c in reversed(node.children()):
                if id(c) not in seen:
                    stack.append((c, False))
        result = vals[id(f)]
        self._memo[key] = result
        return result

    def _node(self, node: Formula, k: list[Any]) -> Any:
        """The BDD (or, for an integer term, the bit vector and offset) of one node, given
        those of its children."""
        bdd = self.bdd
        if isinstance(node, Const):
            return bdd.true if node.value else bdd.false
        if isinstance(node, Var):
            return bdd.var(node.name + ("'" if node.primed else ""))
        if isinstance(node, Bit):
            return bdd.var(self.bits[node.name][node.index] + ("'" if node.primed else ""))
        if isinstance(node, IntVar):
            var = self.vars[node.name]
            suffix = "'" if node.primed else ""
            return ([bdd.var(b + suffix) for b in self.bits[node.name]], var.lo)
        if isinstance(node, Num):
            return ([], node.value)
        if isinstance(node, Add):
            (xa, ca), (xb, cb) = k
            return (self._add(xa, xb), ca + cb)
        if isinstance(node, Compare):
            return self._compare(node.op, k[0], k[1])
        if isinstance(node, Not):
            return ~k[0]
        if isinstance(node, And):
            r = k[0]
            for x in k[1:]:
                r = r & x
            return r
        if isinstance(node, Or):
            r = k[0]
            for x in k[1:]:
                r = r | x
            return r
        if isinstance(node, Xor):
            r = k[0]
            for x in k[1:]:
                r = bdd.apply("xor", r, x)
            return r
        if isinstance(node, Implies):
            return ~k[0] | k[1]
        if isinstance(node, Iff):
            return bdd.apply("equiv", k[0], k[1])
        raise ValueError(f"cannot encode {type(node).__name__}: {to_infix(node)}")

    def _const_bits(self, c: int) -> list[BDDNode]:
        out = []
        while c:
            out.append(self.bdd.true if c & 1 else self.bdd.false)
            c >>= 1
        return out

    def _add(self, xs: Sequence[BDDNode], ys: Sequence[BDDNode]) -> list[BDDNode]:
        """Ripple-carry sum of two unsigned bit vectors (one bit wider)."""
        bdd = self.bdd
        false = bdd.false
        n = max(len(xs), len(ys))
        carry = false
        out = []
        for i in range(n):
            a = xs[i] if i < len(xs) else false
            b = ys[i] if i < len(ys) else false
            half = bdd.apply("xor", a, b)
            out.append(bdd.apply("xor", half, carry))
            carry = (a & b) | (carry & half)
        out.append(carry)
        return out

    def _compare(self, op: str, left: tuple[list, int], right: tuple[list, int]) -> BDDNode:
        (xa, ca), (xb, cb) = left, right
        # Move the constants to one side so both sides are unsigned bit vectors.
        d = ca - cb
        if d > 0:
            xa = self._add(xa, self._const_bits(d))
        elif d < 0:
            xb = self._add(xb, self._const_bits(-d))
        if op in (">", ">="):
            xa, xb = xb, xa
            op = "<" if op == ">" else "<="
        n = max(len(xa), len(xb))
        false = self.bdd.false
        xa = list(xa) + [false] * (n - len(xa))
        xb = list(xb) + [false] * (n - len(xb))
        bdd = self.bdd
        if op in ("=", "!="):
            eq = bdd.true
            for a, b in zip(xa, xb):
                eq &= bdd.apply("equiv", a, b)
            return eq if op == "=" else ~eq
        # Least significant bit first: the most significant differing bit decides.
        r = bdd.true if op == "<=" else bdd.false
        for a, b in zip(xa, xb):
            r = (~a & b) | (bdd.apply("equiv", a, b) & r)
        return r

    def range_constraint(self, var: Variable, primed: bool) -> BDDNode:
        """``var - lo <= hi - lo`` on its bits (TRUE when every bit pattern is a value)."""
        if var.is_bool or var.size == 2 ** var.nbits:
            return self.bdd.true
        suffix = "'" if primed else ""
        bits = [self.bdd.var(b + suffix) for b in self.bits[var.name]]
        return self._compare("<=", (bits, 0), (self._const_bits(var.hi - var.lo), 0))

    def ranges(self, vars_: Iterable[Variable], primed: bool) -> BDDNode:
        u = self.bdd.true
        for v in vars_:
            u &= self.range_constraint(v, primed)
        return u

    # ------------------------------------------------------------ valuations
    def state_bits(self, values: Mapping[str, bool | int], names: Iterable[str], primed: bool = False
                   ) -> dict[str, bool]:
        """Bit assignment for variable ``values`` (bools or ints) of the variables ``names``."""
        suffix = "'" if primed else ""
        out: dict[str, bool] = {}
        for name in names:
            var = self.vars[name]
            val = values[name]
            if var.is_bool:
                out[name + suffix] = bool(val)
            else:
                off = int(val) - var.lo
                for i, b in enumerate(self.bits[name]):
                    out[b + suffix] = bool((off >> i) & 1)
        return out

    def decode(self, bits: Mapping[str, bool], names: Iterable[str], primed: bool = False
               ) -> dict[str, bool | int]:
        """Variable values from a bit assignment (missing bits read as 0)."""
        suffix = "'" if primed else ""
        out: dict[str, bool | int] = {}
        for name in names:
            var = self.vars[name]
            if var.is_bool:
                out[name] = bool(bits.get(name + suffix, False))
            else:
                off = 0
                for i, b in enumerate(self.bits[name]):
                    if bits.get(b + suffix, False):
                        off |= 1 << i
                out[name] = var.lo + off
        return out
