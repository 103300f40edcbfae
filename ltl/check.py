"""An independent checker for explicit controllers (it shares no code with the solver).

:func:`check_controller` explores the product of the controller with every environment
behaviour the assumptions allow, explicitly, and verifies the GR(1) guarantee:

1. *Initial coverage*: every initial input the assumptions allow (default semantics) or
   every state allowed by env_init & sys_init (robotics semantics) has an initial state,
   and initial states satisfy sys_init.
2. *Safety*: from every reachable state, every next input allowed by env_trans has a
   move, and every such move satisfies sys_trans (runs where the environment breaks
   env_trans are won by the system and are not explored).
3. *Liveness*: for each system goal ``J``, the graph without ``J``-transitions has no
   strongly connected component that contains a transition of every environment goal
   (such a component holds a cycle on which the environment meets all its liveness
   assumptions and ``J`` never holds). Components come from Tarjan's algorithm.

Formulas are evaluated directly on integer and Boolean values (no bit-blasting, no
BDDs). Next inputs are never enumerated blindly: they are counted by backtracking over
the input variables with three-valued (Kleene) evaluation of env_trans, so a subtree
whose partial assignment already decides env_trans is counted or pruned at once. With
20 input bits and a transition relation that fixes most of them, a state costs a few
dozen evaluations instead of 2**20.

:func:`holds_on_lasso` evaluates full LTL (``X G F U`` and primes) on a lasso-shaped run.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator, Mapping, Sequence

from .formula import (Add, Always, And, Bit, Compare, Const, Eventually, Formula, Iff, Implies, IntVar, Next,
                      Not, Num, Or, Until, Var, Xor, iter_nodes)
from .spec import Spec, Variable

logger = logging.getLogger(__name__)

Value = bool | int


@dataclass(frozen=True)
class CheckResult:
    """Verdict of :func:`check_controller`.

    ``run`` is a counterexample (valuations of inputs and outputs, by name) when ``ok``
    is false: a path from an initial state ending at the violation, or a lasso whose
    last state steps back to ``loop_start``.
    """

    ok: bool
    reason: str
    run: list[dict[str, Value]] = field(default_factory=list)
    loop_start: int | None = None
    states: int = 0
    transitions: int = 0


# ====================================================================== compiled formulas

class _Compiled:
    """A formula as a list of operations over (current, next) value tuples.

    ``eval2`` gives its truth on complete valuations; ``eval3`` its Kleene value when
    some next values are unknown (``None``).
    """

    def __init__(self, f: Formula, index: Mapping[str, int], variables: Mapping[str, Variable]):
        self.ops: list[tuple] = []
        slot: dict[int, int] = {}
        self.next_vars: set[int] = set()
        for node in iter_nodes(f):
            kids = tuple(slot[id(c)] for c in node.children())
            if isinstance(node, Const):
                op: tuple = ("const", node.value)
            elif isinstance(node, (Var, IntVar)):
                k = index[node.name]
                if node.primed:
                    self.next_vars.add(k)
                op = ("var", node.primed, k)
            elif isinstance(node, Bit):
                k = index[node.name]
                if node.primed:
                    self.next_vars.add(k)
                op = ("bit", node.primed, k, variables[node.name].lo, node.index)
            elif isinstance(node, Num):
                op = ("const", node.value)
            elif isinstance(node, Add):
                op = ("add",) + kids
            elif isinstance(node, Compare):
                op = ("cmp", node.op) + kids
            elif isinstance(node, Not):
                op = ("not",) + kids
            elif isinstance(node, And):
                op = ("and",) + kids
            elif isinstance(node, Or):
                op = ("or",) + kids
            elif isinstance(node, Xor):
                op = ("xor",) + kids
            elif isinstance(node, Implies):
                op = ("implies",) + kids
            elif isinstance(node, Iff):
                op = ("iff",) + kids
            else:
                raise ValueError(f"cannot check temporal operator {type(node).__name__} here")
            slot[id(node)] = len(self.ops)
            self.ops.append(op)
        self.eval2 = self._make_eval2()

    def _make_eval2(self) -> Callable[[Sequence[Value], Sequence[Value]], bool]:
        # Straight-line Python source over local temporaries; names are generated here
        # and constants are numbers, so no user text reaches eval().
        lines = ["def f(c, n):"]
        cmp = {"=": "==", "!=": "!=", "<": "<", "<=": "<=", ">": ">", ">=": ">="}
        for k, op in enumerate(self.ops):
            kind = op[0]
            if kind == "const":
                e = repr(op[1])
            elif kind == "var":
                e = f"{'n' if op[1] else 'c'}[{op[2]}]"
            elif kind == "bit":
                e = f"((({'n' if op[1] else 'c'}[{op[2]}] - {op[3]}) >> {op[4]}) & 1 == 1)"
            elif kind == "add":
                e = f"t{op[1]} + t{op[2]}"
            elif kind == "cmp":
                e = f"t{op[2]} {cmp[op[1]]} t{op[3]}"
            elif kind == "not":
                e = f"not t{op[1]}"
            elif kind == "and":
                e = " and ".join(f"t{a}" for a in op[1:])
            elif kind == "or":
                e = " or ".join(f"t{a}" for a in op[1:])
            elif kind == "xor":
                e = "(" + " ^ ".join(f"bool(t{a})" for a in op[1:]) + ")"
            elif kind == "implies":
                e = f"(not t{op[1]}) or bool(t{op[2]})"
            else:  # iff
                e = f"bool(t{op[1]}) == bool(t{op[2]})"
            lines.append(f"    t{k} = {e}")
        lines.append(f"    return bool(t{len(self.ops) - 1})")
        scope: dict[str, Any] = {}
        exec(compile("\n".join(lines), "<ltl.check>", "exec"), scope)  # noqa: S102 - generated code
        return scope["f"]

    def eval3(self, c: Sequence[Value], n: Sequence[Value | None]) -> bool | None:
        """Kleene truth value; ``None`` where unknown next values leave it open."""
        v: list[Any] = []
        for op in self.ops:
            kind = op[0]
            if kind == "const":
                r: Any = op[1]
            elif kind == "var":
                r = n[op[2]] if op[1] else c[op[2]]
            elif kind == "bit":
                x = n[op[2]] if op[1] else c[op[2]]
                r = None if x is None else bool(((x - op[3]) >> op[4]) & 1)
            elif kind == "add":
                a, b = v[op[1]], v[op[2]]
                r = None if a is None or b is None else a + b
            elif kind == "cmp":
                a, b = v[op[2]], v[op[3]]
                r = None if a is None or b is None else _CMP[op[1]](a, b)
            elif kind == "not":
                a = v[op[1]]
                r = None if a is None else not a
            elif kind == "and":
                r = True
                for a in op[1:]:
                    x = v[a]
                    if x is None:
                        r = None
                    elif not x:
                        r = False
                        break
            elif kind == "or":
                r = False
                for a in op[1:]:
                    x = v[a]
                    if x is None:
                        r = None
                    elif x:
                        r = True
                        break
            elif kind == "xor":
                vals = [v[a] for a in op[1:]]
                r = None if any(x is None for x in vals) else sum(bool(x) for x in vals) % 2 == 1
            elif kind == "implies":
                a, b = v[op[1]], v[op[2]]
                r = True if a is False or b is True else (None if a is None or b is None else bool(b))
            else:  # iff
                a, b = v[op[1]], v[op[2]]
                r = None if a is None or b is None else bool(a) == bool(b)
            v.append(r)
        out = v[-1]
        return None if out is None else bool(out)


_CMP: dict[str, Callable[[int, int], bool]] = {
    "=": lambda a, b: a == b, "!=": lambda a, b: a != b, "<": lambda a, b: a < b,
    "<=": lambda a, b: a <= b, ">": lambda a, b: a > b, ">=": lambda a, b: a >= b,
}


class _Section:
    """The conjuncts of one section, compiled, with their names."""

    def __init__(self, spec: Spec, name: str, index: Mapping[str, int], variables: Mapping[str, Variable]):
        self.parts = [(_Compiled(c.formula, index, variables), spec.conjunct_name(name, k))
                      for k, c in enumerate(spec.section(name))]

    def holds(self, c: Sequence[Value], n: Sequence[Value] = ()) -> bool:
        return all(p.eval2(c, n) for p, _ in self.parts)

    def violated(self, c: Sequence[Value], n: Sequence[Value] = ()) -> list[str]:
        return [name for p, name in self.parts if not p.eval2(c, n)]


# ====================================================================== counting models

def _models(parts: list[_Compiled], c: Sequence[Value], positions: Sequence[int], domains: Sequence[Sequence[Value]],
            width: int, fixed: Mapping[int, Value] | None = None) -> Iterator[tuple[tuple[Value | None, ...], int]]:
    """Partial assignments of the ``positions`` (next values) that satisfy all ``parts``.

    Yields ``(assignment, k)``: every completion of the first ``k`` positions of the
    assignment is a model (the rest are ``None``). Backtracking with Kleene evaluation.
    """
    n: list[Value | None] = [None] * width
    for p, v in (fixed or {}).items():
        n[p] = v

    def rec(depth: int, pending: list[_Compiled]) -> Iterator[tuple[tuple[Value | None, ...], int]]:
        still = []
        for p in pending:
            r = p.eval3(c, n)
            if r is False:
                return
            if r is None:
                still.append(p)
        if not still:
            yield tuple(n), depth
            return
        pos = positions[depth]
        for val in domains[depth]:
            n[pos] = val
            yield from rec(depth + 1, still)
        n[pos] = None

    yield from rec(0, list(parts))


def _count(parts, c, positions, domains, width, fixed=None) -> int:
    total = 0
    for _, depth in _models(parts, c, positions, domains, width, fixed):
        free = 1
        for d in domains[depth:]:
            free *= len(d)
        total += free
    return total


def _expand(assignment: Sequence[Value | None], depth: int, positions: Sequence[int],
            domains: Sequence[Sequence[Value]]) -> Iterator[tuple[Value | None, ...]]:
    """Every completion of a partial assignment from :func:`_models`."""
    if depth == len(positions):
        yield tuple(assignment)
        return
    pos = positions[depth]
    for val in domains[depth]:
        a = list(assignment)
        a[pos] = val
        yield from _expand(a, depth + 1, positions, domains)


# ====================================================================== the checker

def check_controller(spec: Spec, controller: Any, *, robotics_init: bool | None = None) -> CheckResult:
    """Check that ``controller`` (an :class:`~ltl.controller.ExplicitController`) wins ``spec``.

    ``robotics_init`` defaults to the controller's own semantics. Returns a
    :class:`CheckResult`; never raises on a wrong controller.
    """
    if not hasattr(controller, "nodes"):
        raise TypeError(f"check_controller needs an explicit controller, got {type(controller).__name__} "
                        "(synthesize with a larger explicit_limit)")
    if robotics_init is None:
        robotics_init = getattr(controller, "semantics", "slugs") == "robotics"
    variables = list(spec.variables)
    names = [v.name for v in variables]
    table = {v.name: v for v in variables}
    ctrl_vars = list(controller.input_vars) + list(controller.output_vars)
    if [v.name for v in controller.input_vars] != spec.inputs or [v.name for v in controller.output_vars] != spec.outputs:
        return CheckResult(False, f"controller variables (inputs {controller.inputs}, outputs {controller.outputs}) "
                                  f"differ from the spec's (inputs {spec.inputs}, outputs {spec.outputs})")
    for cv in ctrl_vars:
        sv = table[cv.name]
        if (cv.is_bool, cv.lo, cv.hi) != (sv.is_bool, sv.lo, sv.hi):
            return CheckResult(False, f"controller declares {cv.name} as {cv.declaration()}, the spec as "
                                      f"{sv.declaration()}")
    index = {n: k for k, n in enumerate(names)}
    width = len(names)
    n_in = len(spec.env_vars)
    sec = {s: _Section(spec, s, index, table) for s in
           ("env_init", "sys_init", "env_trans", "sys_trans", "env_liveness", "sys_liveness")}
    env_goals = sec["env_liveness"].parts or [(_Compiled(Const(True), index, table), "TRUE")]
    sys_goals = sec["sys_liveness"].parts or [(_Compiled(Const(True), index, table), "TRUE")]
    nodes = controller.nodes
    valid_nodes = [nd.values for nd in nodes]

    def val_dict(values: Sequence[Value]) -> dict[str, Value]:
        return dict(zip(names, values))

    def show(values: Sequence[Value], upto: int | None = None) -> str:
        items = list(zip(names, values))[:upto]
        return ", ".join(f"{k}={int(v) if isinstance(v, bool) else v}" for k, v in items)

    for k, vals in enumerate(valid_nodes):
        for v, x in zip(variables, vals):
            if not v.is_bool and not v.lo <= x <= v.hi:
                return CheckResult(False, f"state {k} has {v.name}={x}, outside {v.lo}...{v.hi}")

    # ---- 1. initial coverage
    init_parts = [p for p, _ in sec["env_init"].parts]
    in_positions = list(range(n_in))
    in_domains = [list(table[names[p]].values()) for p in in_positions]
    if robotics_init:
        init_parts = init_parts + [p for p, _ in sec["sys_init"].parts]
        init_positions = list(range(width))
    else:
        init_positions = in_positions
    init_domains = [list(table[names[p]].values()) for p in init_positions]
    # Initial conditions only mention current values: evaluate them as "next" values of
    # an empty current state by swapping roles (the compiled code reads c for unprimed).
    allowed_init = _count_current(init_parts, init_positions, init_domains, width)
    covered: set[tuple[Value, ...]] = set()
    for k in controller.initial:
        vals = valid_nodes[k]
        if not sec["env_init"].holds(vals):
            continue  # an initial state for inputs that cannot occur is harmless
        if robotics_init and not sec["sys_init"].holds(vals):
            continue
        bad = sec["sys_init"].violated(vals)
        if bad:
            return CheckResult(False, f"initial state {k} violates {', '.join(f'`{b}`' for b in bad)}",
                               [val_dict(vals)], states=len(nodes))
        covered.add(tuple(vals[p] for p in init_positions))
    if len(covered) < allowed_init:
        missing = _first_missing_current(init_parts, init_positions, init_domains, width, covered)
        what = "initial inputs" if not robotics_init else "initial state"
        shown = ", ".join(f"{names[p]}={int(v) if isinstance(v, bool) else v}" for p, v in zip(init_positions, missing))
        run = [{names[p]: v for p, v in zip(init_positions, missing)}]
        return CheckResult(False, f"no initial state for the allowed {what} {shown}", run)

    # ---- 2. safety, exploring reachable states
    starts = [k for k in controller.initial if sec["env_init"].holds(valid_nodes[k])
              and (not robotics_init or sec["sys_init"].holds(valid_nodes[k]))]
    parent: dict[int, int | None] = {k: None for k in starts}
    queue = list(starts)
    edges: dict[int, list[tuple[int, int, int]]] = {}  # node -> [(succ, env-goal mask, sys-goal mask)]
    trans_parts = [p for p, _ in sec["env_trans"].parts]
    static_parts = [p for p in trans_parts if not (p.next_vars & set(in_positions))]
    dynamic_parts = [p for p in trans_parts if p.next_vars & set(in_positions)]
    freq = {p: sum(p in q.next_vars for q in dynamic_parts) for p in in_positions}
    order = sorted(in_positions, key=lambda p: -freq[p])
    order_domains = [list(table[names[p]].values()) for p in order]
    n_trans = 0
    head = 0
    while head < len(queue):
        u = queue[head]
        head += 1
        c = valid_nodes[u]
        if all(p.eval2(c, c) for p in static_parts):  # static parts ignore next values
            allowed = _count(dynamic_parts, c, order, order_domains, width)
        else:
            allowed = 0
        seen_inputs: set[tuple[Value, ...]] = set()
        out_edges = []
        for v in nodes[u].succ:
            nv = valid_nodes[v]
            if not sec["env_trans"].holds(c, nv):
                continue  # the environment broke its assumption: nothing to check
            n_trans += 1
            bad = sec["sys_trans"].violated(c, nv)
            if bad:
                run = _path(parent, u, valid_nodes, val_dict) + [val_dict(nv)]
                return CheckResult(False, f"the move from state {u} to {v} violates "
                                          f"{', '.join(f'`{b}`' for b in bad)}", run,
                                   states=len(parent), transitions=n_trans)
            seen_inputs.add(nv[:n_in])
            emask = sum(1 << i for i, (p, _) in enumerate(env_goals) if p.eval2(c, nv))
            smask = sum(1 << j for j, (p, _) in enumerate(sys_goals) if p.eval2(c, nv))
            out_edges.append((v, emask, smask))
            if v not in parent:
                parent[v] = u
                queue.append(v)
        edges[u] = out_edges
        if len(seen_inputs) < allowed:
            missing = None
            for assignment, depth in _models(dynamic_parts, c, order, order_domains, width):
                for full in _expand(assignment, depth, order, order_domains):
                    key = tuple(full[:n_in])
                    if key not in seen_inputs:
                        missing = key
                        break
                if missing is not None:
                    break
            assert missing is not None
            run = _path(parent, u, valid_nodes, val_dict) + [dict(zip(names[:n_in], missing))]
            return CheckResult(False, f"state {u} has no move for the next inputs {show(missing)}, which "
                                      "env_trans allows", run, states=len(parent), transitions=n_trans)

    # ---- 3. liveness on strongly connected components
    all_env = (1 << len(env_goals)) - 1
    for j, (_, goal_name) in enumerate(sys_goals):
        bit = 1 << j
        sub = {u: [(v, em) for v, em, sm in es if not sm & bit] for u, es in edges.items()}
        for comp in _sccs(sub):
            members = set(comp)
            inner = [(u, v, em) for u in comp for v, em in sub[u] if v in members]
            if not inner:
                continue
            mask = 0
            for _, _, em in inner:
                mask |= em
            if mask != all_env:
                continue
            cycle = _fair_cycle(comp, sub, members, inner, len(env_goals))
            prefix = _path(parent, cycle[0], valid_nodes, val_dict)
            run = prefix + [val_dict(valid_nodes[x]) for x in cycle[1:-1]]
            loop_start = len(prefix) - 1
            meets = ("the environment meets all its liveness assumptions" if spec.env_liveness
                     else "the run repeats forever")
            return CheckResult(False, f"on the cycle through states {', '.join(map(str, _unique(cycle)))} "
                                      f"{meets} but `{goal_name}` never holds", run, loop_start,
                               states=len(parent), transitions=n_trans)
    return CheckResult(True, f"correct: {len(parent)} reachable states and {n_trans} transitions checked",
                       [], None, len(parent), n_trans)


def _count_current(parts: list[_Compiled], positions, domains, width) -> int:
    """Models of current-state conditions over ``positions`` (counted like next values)."""
    total = 0
    for assignment, depth in _models_current(parts, positions, domains, width):
        free = 1
        for d in domains[depth:]:
            free *= len(d)
        total += free
    return total


def _models_current(parts, positions, domains, width):
    """Like :func:`_models`, but for formulas over current values (init sections)."""
    c: list[Value | None] = [None] * width

    def rec(depth: int, pending: list[_Compiled]):
        still = []
        for p in pending:
            r = p.eval3(c, c)
            if r is False:
                return
            if r is None:
                still.append(p)
        if not still:
            yield tuple(c), depth
            return
        pos = positions[depth]
        for val in domains[depth]:
            c[pos] = val
            yield from rec(depth + 1, still)
        c[pos] = None

    yield from rec(0, list(parts))


def _first_missing_current(parts, positions, domains, width, covered) -> tuple[Value, ...]:
    for assignment, depth in _models_current(parts, positions, domains, width):
        for full in _expand(assignment, depth, positions, domains):
            key = tuple(full[p] for p in positions)
            if key not in covered:
                return key
    raise AssertionError("no missing initial valuation")  # pragma: no cover


def _path(parent: Mapping[int, int | None], node: int, values, val_dict) -> list[dict[str, Value]]:
    chain = []
    cur: int | None = node
    while cur is not None:
        chain.append(cur)
        cur = parent[cur]
    return [val_dict(values[k]) for k in reversed(chain)]


def _unique(xs: Sequence[int]) -> list[int]:
    out: list[int] = []
    for x in xs:
        if x not in out:
            out.append(x)
    return out


def _sccs(graph: Mapping[int, list[tuple[int, int]]]) -> Iterator[list[int]]:
    """Strongly connected components (iterative Tarjan)."""
    index: dict[int, int] = {}
    low: dict[int, int] = {}
    on_stack: set[int] = set()
    stack: list[int] = []
    counter = 0
    for root in graph:
        if root in index:
            continue
        work = [(root, 0)]
        while work:
            v, pos = work.pop()
            if pos == 0:
                index[v] = low[v] = counter
                counter += 1
                stack.append(v)
                on_stack.add(v)
            succ = graph.get(v, [])
            recursed = False
            while pos < len(succ):
                w = succ[pos][0]
                pos += 1
                if w not in index:
                    work.append((v, pos))
                    work.append((w, 0))
                    recursed = True
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            if recursed:
                continue
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                yield comp
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[v])


def _fair_cycle(comp, sub, members, inner, n_env: int) -> list[int]:
    """A cycle inside one component through a transition of every environment goal.

    Returned as a node list that starts and ends at the same node.
    """
    def bfs(src: int, dst: int) -> list[int]:
        prev: dict[int, int | None] = {src: None}
        q = [src]
        h = 0
        while h < len(q):
            x = q[h]
            h += 1
            if x == dst:
                break
            for y, _ in sub[x]:
                if y in members and y not in prev:
                    prev[y] = x
                    q.append(y)
        path = []
        cur: int | None = dst
        while cur is not None:
            path.append(cur)
            cur = prev[cur]
        return list(reversed(path))

    wanted = []
    for i in range(max(n_env, 1)):
        e = next((u, v) for u, v, em in inner if em >> i & 1)
        wanted.append(e)
    start = wanted[0][0]
    cycle = [start]
    for u, v in wanted:
        cycle += bfs(cycle[-1], u)[1:]
        cycle.append(v)
    cycle += bfs(cycle[-1], start)[1:]
    if len(cycle) == 1:  # pragma: no cover - a component with an inner edge has a cycle
        cycle.append(start)
    return cycle


# ====================================================================== LTL on lassos

def holds_on_lasso(f: Formula, run: Sequence[Mapping[str, Value]], loop_start: int,
                   variables: Sequence[Variable] = ()) -> bool:
    """Truth of LTL formula ``f`` at position 0 of the infinite run
    ``run[0..loop_start-1] (run[loop_start..])^omega``.

    Primed atoms and ``X`` read the next position; ``G``, ``F`` and ``U`` are the usual
    operators (``F`` and ``U`` strong). ``variables`` gives integer ranges for bits.
    """
    n = len(run)
    if not 0 <= loop_start < n:
        raise ValueError("loop_start must index the run")
    succ = [k + 1 for k in range(n - 1)] + [loop_start]
    los = {v.name: v.lo for v in variables}
    memo: dict[int, list[bool]] = {}
    for node in iter_nodes(f):
        kids = [memo[id(c)] for c in node.children()] if not isinstance(node, Compare) else []
        if isinstance(node, Compare):
            vals = [_term(node, run, succ, k, los) for k in range(n)]
        elif isinstance(node, (Num, IntVar, Add)):
            continue  # handled inside comparisons
        elif isinstance(node, Const):
            vals = [node.value] * n
        elif isinstance(node, Var):
            vals = [bool(run[succ[k] if node.primed else k][node.name]) for k in range(n)]
        elif isinstance(node, Bit):
            vals = [bool(((int(run[succ[k] if node.primed else k][node.name]) - los.get(node.name, 0))
                          >> node.index) & 1) for k in range(n)]
        elif isinstance(node, Not):
            vals = [not x for x in kids[0]]
        elif isinstance(node, And):
            vals = [all(k[i] for k in kids) for i in range(n)]
        elif isinstance(node, Or):
            vals = [any(k[i] for k in kids) for i in range(n)]
        elif isinstance(node, Xor):
            vals = [sum(k[i] for k in kids) % 2 == 1 for i in range(n)]
        elif isinstance(node, Implies):
            vals = [(not a) or b for a, b in zip(*kids)]
        elif isinstance(node, Iff):
            vals = [a == b for a, b in zip(*kids)]
        elif isinstance(node, Next):
            vals = [kids[0][succ[k]] for k in range(n)]
        elif isinstance(node, (Until, Eventually, Always)):
            if isinstance(node, Until):
                a, b = kids
            elif isinstance(node, Eventually):
                a, b = [True] * n, kids[0]
            else:
                a, b = [True] * n, [not x for x in kids[0]]
            # least fixpoint of u = b | (a & X u): two sweeps around the loop suffice
            u = [False] * n
            for _ in range(2):
                for k in reversed(range(n)):
                    u[k] = b[k] or (a[k] and u[succ[k]])
            for _ in range(n):
                changed = False
                for k in reversed(range(n)):
                    new = b[k] or (a[k] and u[succ[k]])
                    if new != u[k]:
                        u[k], changed = new, True
                if not changed:
                    break
            vals = [not x for x in u] if isinstance(node, Always) else u
        else:  # pragma: no cover
            raise TypeError(type(node))
        memo[id(node)] = vals
    return memo[id(f)][0]


def _term(node: Formula, run, succ, k: int, los) -> Any:
    if isinstance(node, Compare):
        return _CMP[node.op](_term(node.left, run, succ, k, los), _term(node.right, run, succ, k, los))
    if isinstance(node, Num):
        return node.value
    if isinstance(node, IntVar):
        return int(run[succ[k] if node.primed else k][node.name])
    if isinstance(node, Add):
        return _term(node.left, run, succ, k, los) + _term(node.right, run, succ, k, los)
    raise TypeError(type(node))  # pragma: no cover
