"""Controllers: explicit Mealy machines and symbolic (BDD) strategies, run from Python.

Both kinds have the same interface: ``inputs`` and ``outputs`` (variable names),
``reset(inputs) -> outputs`` picks the initial state for the observed initial inputs,
and ``step(inputs) -> outputs`` is one Mealy step: it sees the *next* inputs and
returns the outputs that go with them. Values are ``bool`` for Boolean variables and
``int`` for integers. Inputs that break the environment assumptions raise
:class:`~ltl.errors.EnvironmentViolation` (the guarantees only hold while the
assumptions do), so a controller never returns made-up outputs.

An :class:`ExplicitController` is a deterministic machine whose states are
``(valuation, goal)`` pairs reachable from the initial states (Bloem et al., JCSS 2012,
Sec. 5). It exports to JSON in the layout of slugs' ``--explicitStrategy
--jsonOutput`` (``extensionExtractExplicitStrategy.hpp``)::

    {"version": 0, "slugs": "0.0.1",
     "variables": ["a", "x@0.0.5", "x@1", "x@2", "y"],   # bits, inputs first
     "nodes": {"0": {"rank": 0, "state": [0, 1, 0, 1, 1], "trans": [1, 2]}, ...},
     # extensions (slugs readers ignore them):
     "inputs": ["a", "x"], "outputs": ["y"], "domains": {"x": [0, 5]},
     "initial": [0], "semantics": "slugs" | "robotics", "goals": 2}

``rank`` is the system goal being pursued, ``state`` the bit values of the node's
valuation (integers in slugs' offset encoding, see :mod:`ltl.encoding`) and ``trans``
the successor nodes, one per next input. :meth:`ExplicitController.from_json` also
reads plain slugs output (without the extensions) when given the spec.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from .errors import ControllerFormatError, ControllerIncomplete, EnvironmentViolation
from .formula import Bit, evaluate
from .spec import Spec, Variable

logger = logging.getLogger(__name__)

Value = bool | int


@dataclass(frozen=True)
class Node:
    """One machine state: the values of inputs then outputs, the goal index, successors."""

    values: tuple[Value, ...]
    rank: int
    succ: tuple[int, ...]


def _bit_names(var: Variable) -> list[str]:
    if var.is_bool:
        return [var.name]
    return [f"{var.name}@0.{var.lo}.{var.hi}" if i == 0 else f"{var.name}@{i}" for i in range(var.nbits)]


def _to_bits(var: Variable, value: Value) -> list[int]:
    if var.is_bool:
        return [1 if value else 0]
    off = int(value) - var.lo
    return [(off >> i) & 1 for i in range(var.nbits)]


def _from_bits(var: Variable, bits: Sequence[int]) -> Value:
    if var.is_bool:
        return bool(bits[0])
    return var.lo + sum(1 << i for i, b in enumerate(bits) if b)


def check_inputs(variables: Sequence[Variable], values: Mapping[str, Any], what: str = "inputs"
                 ) -> tuple[Value, ...]:
    """Values of ``variables`` from a mapping, type- and range-checked.

    Missing or unknown names are a programming error (``ValueError``); a value out of
    its declared range breaks the environment's implicit range assumption
    (:class:`EnvironmentViolation`).
    """
    names = [v.name for v in variables]
    extra = sorted(set(values) - set(names))
    missing = [n for n in names if n not in values]
    if extra or missing:
        parts = []
        if missing:
            parts.append(f"missing {', '.join(missing)}")
        if extra:
            parts.append(f"unknown {', '.join(extra)}")
        raise ValueError(f"{what}: {'; '.join(parts)} (expected {', '.join(names) or 'none'})")
    out: list[Value] = []
    for v in variables:
        val = values[v.name]
        if v.is_bool:
            if not isinstance(val, (bool, int)) or val not in (0, 1, True, False):
                raise EnvironmentViolation(f"{what}: {v.name} must be a Boolean, got {val!r}", [v.name])
            out.append(bool(val))
        else:
            if isinstance(val, bool) or not isinstance(val, int):
                raise EnvironmentViolation(f"{what}: {v.name} must be an integer, got {val!r}", [v.name])
            if not v.lo <= val <= v.hi:
                raise EnvironmentViolation(f"{what}: {v.name}={val} is outside its range {v.lo}...{v.hi}",
                                           [f"range of {v.name}"])
            out.append(int(val))
    return tuple(out)


def _show(names: Sequence[str], values: Sequence[Value]) -> str:
    return ", ".join(f"{n}={int(v) if isinstance(v, bool) else v}" for n, v in zip(names, values))


def violated_assumptions(spec: Spec, section: str, cur: Mapping[str, Value],
                         nxt: Mapping[str, Value] | None = None) -> list[str]:
    """Names of the conjuncts of an assumption section that a (transition of) valuations breaks."""
    table = {v.name: v for v in spec.variables}

    def value(atom):
        src = nxt if atom.primed else cur
        assert src is not None
        val = src[atom.name]
        if isinstance(atom, Bit):
            var = table[atom.name]
            return bool(((int(val) - var.lo) >> atom.index) & 1)
        return val

    return [spec.conjunct_name(section, i) for i, c in enumerate(spec.section(section))
            if not evaluate(c.formula, value)]


class ExplicitController:
    """A deterministic Mealy machine over ``(valuation, goal)`` states, keeping only the
    reachable part. ``spec`` (optional) lets errors name the assumption an input breaks."""

    def __init__(self, input_vars: Sequence[Variable], output_vars: Sequence[Variable],
                 nodes: Sequence[Node], initial: Sequence[int], semantics: str = "slugs",
                 goals: int = 1, spec: Spec | None = None):
        self.input_vars = tuple(input_vars)
        self.output_vars = tuple(output_vars)
        self.nodes = tuple(nodes)
        self.initial = tuple(initial)
        self.semantics = semantics
        self.goals = goals
        self.spec = spec
        n_in = len(self.input_vars)
        for k, node in enumerate(self.nodes):
            if len(node.values) != n_in + len(self.output_vars):
                raise ControllerFormatError(f"node {k} has {len(node.values)} values, expected "
                                            f"{n_in + len(self.output_vars)}")
            for s in node.succ:
                if not 0 <= s < len(self.nodes):
                    raise ControllerFormatError(f"node {k} has a transition to unknown node {s}")
        for s in self.initial:
            if not 0 <= s < len(self.nodes):
                raise ControllerFormatError(f"unknown initial node {s}")
        # Mealy lookup: node -> next inputs -> successor (first one wins if duplicated).
        self._table: list[dict[tuple[Value, ...], int]] = []
        for node in self.nodes:
            row: dict[tuple[Value, ...], int] = {}
            for s in node.succ:
                row.setdefault(self.nodes[s].values[:n_in], s)
            self._table.append(row)
        self._init_table: dict[tuple[Value, ...], list[int]] = {}
        for s in self.initial:
            self._init_table.setdefault(self.nodes[s].values[:n_in], []).append(s)
        self.current: int | None = None

    # ------------------------------------------------------------ interface
    @property
    def inputs(self) -> list[str]:
        return [v.name for v in self.input_vars]

    @property
    def outputs(self) -> list[str]:
        return [v.name for v in self.output_vars]

    @property
    def num_states(self) -> int:
        return len(self.nodes)

    @property
    def num_transitions(self) -> int:
        return sum(len(n.succ) for n in self.nodes)

    def _outputs_of(self, k: int) -> dict[str, Value]:
        vals = self.nodes[k].values[len(self.input_vars):]
        return dict(zip(self.outputs, vals))

    def valuation(self, k: int) -> dict[str, Value]:
        return dict(zip(self.inputs + self.outputs, self.nodes[k].values))

    def reset(self, inputs: Mapping[str, Value], outputs: Mapping[str, Value] | None = None) -> dict[str, Value]:
        """Start in the initial state for these inputs; returns its outputs.

        Under robotics semantics the initial outputs are part of the given situation:
        pass them as ``outputs`` (otherwise the smallest allowed ones are used).
        """
        key = check_inputs(self.input_vars, inputs)
        cands = self._init_table.get(key)
        if not cands:
            violated = violated_assumptions(self.spec, "env_init", dict(zip(self.inputs, key))) if self.spec else []
            if self.spec and not violated:
                raise ControllerIncomplete(f"controller has no initial state for inputs {_show(self.inputs, key)}")
            names = f" ({', '.join(violated)})" if violated else ""
            raise EnvironmentViolation(f"initial inputs {_show(self.inputs, key)} violate the initial "
                                       f"assumptions{names}", violated)
        if outputs is not None:
            want = check_inputs(self.output_vars, outputs, "outputs")
            match = [s for s in cands if self.nodes[s].values[len(key):] == want]
            if not match:
                raise EnvironmentViolation(f"no initial state with inputs {_show(self.inputs, key)} and "
                                           f"outputs {_show(self.outputs, want)}")
            self.current = match[0]
        else:
            self.current = min(cands, key=lambda s: self._bits_key(s))
        return self._outputs_of(self.current)

    def _bits_key(self, s: int) -> tuple[int, ...]:
        vals = self.nodes[s].values[len(self.input_vars):]
        return tuple(b for v, val in zip(self.output_vars, vals) for b in _to_bits(v, val))

    def step(self, inputs: Mapping[str, Value]) -> dict[str, Value]:
        """One Mealy step for the next inputs; returns the next outputs."""
        if self.current is None:
            raise RuntimeError("call reset() before step()")
        key = check_inputs(self.input_vars, inputs)
        nxt = self._table[self.current].get(key)
        if nxt is None:
            cur = self.valuation(self.current)
            violated = violated_assumptions(self.spec, "env_trans", cur, dict(zip(self.inputs, key))) \
                if self.spec else []
            if self.spec and not violated:
                raise ControllerIncomplete(f"controller state {self.current} has no move for inputs "
                                           f"{_show(self.inputs, key)}, which the assumptions allow")
            names = f" ({', '.join(violated)})" if violated else ""
            raise EnvironmentViolation(f"inputs {_show(self.inputs, key)} after state {self.current} "
                                       f"violate the environment assumptions{names}", violated)
        self.current = nxt
        return self._outputs_of(nxt)

    # ------------------------------------------------------------ JSON
    def to_json(self) -> dict[str, Any]:
        """slugs' ``--explicitStrategy --jsonOutput`` layout plus the documented extensions."""
        vars_ = self.input_vars + self.output_vars
        names = [b for v in vars_ for b in _bit_names(v)]
        nodes = {}
        for k, node in enumerate(self.nodes):
            bits = [b for v, val in zip(vars_, node.values) for b in _to_bits(v, val)]
            nodes[str(k)] = {"rank": node.rank, "state": bits, "trans": list(node.succ)}
        return {
            "version": 0, "slugs": "0.0.1", "variables": names, "nodes": nodes,
            "inputs": self.inputs, "outputs": self.outputs,
            "domains": {v.name: [v.lo, v.hi] for v in vars_ if not v.is_bool},
            "initial": list(self.initial), "semantics": self.semantics, "goals": self.goals,
        }

    @classmethod
    def from_json(cls, data: Any, spec: Spec | None = None, source: str | None = None) -> "ExplicitController":
        """Read :meth:`to_json` output, or plain slugs JSON when ``spec`` says which bits are inputs.

        Without an ``initial`` list, every node whose state satisfies the spec's initial
        conditions is initial. Raises :class:`ControllerFormatError` on malformed data.
        """
        def bad(reason: str) -> ControllerFormatError:
            return ControllerFormatError(reason, source)

        if not isinstance(data, dict):
            raise bad("expected a JSON object")
        names = data.get("variables")
        nodes_json = data.get("nodes")
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise bad("'variables' must be a list of names")
        if not isinstance(nodes_json, dict):
            raise bad("'nodes' must be an object")
        if "inputs" in data and "outputs" in data:
            domains = data.get("domains", {})
            if not isinstance(domains, dict):
                raise bad("'domains' must be an object")

            def mk(n: Any) -> Variable:
                if not isinstance(n, str):
                    raise bad("'inputs'/'outputs' must list names")
                if n in domains:
                    d = domains[n]
                    if not (isinstance(d, list) and len(d) == 2 and all(isinstance(x, int) for x in d)
                            and d[0] <= d[1]):
                        raise bad(f"domain of {n} must be [lo, hi]")
                    return Variable.integer(n, d[0], d[1])
                return Variable(n)
            if not isinstance(data["inputs"], list) or not isinstance(data["outputs"], list):
                raise bad("'inputs'/'outputs' must be lists")
            in_vars = [mk(n) for n in data["inputs"]]
            out_vars = [mk(n) for n in data["outputs"]]
        elif spec is not None:
            in_vars, out_vars = list(spec.env_vars), list(spec.sys_vars)
        else:
            raise bad("no 'inputs'/'outputs' lists (plain slugs output needs the spec)")
        vars_ = in_vars + out_vars
        # Map the listed bit names onto the variables (any order, as slugs lists them).
        position = {name: k for k, name in enumerate(names)}
        layout: list[list[int]] = []
        for v in vars_:
            idx = []
            for b in _bit_names(v):
                if b not in position:
                    raise bad(f"bit {b!r} of variable {v.name} is not among 'variables'")
                idx.append(position[b])
            layout.append(idx)
        if sum(len(x) for x in layout) != len(names):
            raise bad("'variables' lists bits that belong to no declared variable")
        try:
            keys = sorted(nodes_json, key=int)
        except ValueError:
            raise bad("node ids must be integers") from None
        index = {k: n for n, k in enumerate(keys)}
        nodes: list[Node] = []
        for k in keys:
            nd = nodes_json[k]
            if not isinstance(nd, dict):
                raise bad(f"node {k} must be an object")
            state, trans, rank = nd.get("state"), nd.get("trans"), nd.get("rank", 0)
            if not isinstance(state, list) or len(state) != len(names) or not all(x in (0, 1) for x in state):
                raise bad(f"node {k}: 'state' must list {len(names)} bits")
            if not isinstance(trans, list) or not all(isinstance(t, int) for t in trans):
                raise bad(f"node {k}: 'trans' must be a list of node ids")
            if not isinstance(rank, int) or rank < 0:
                raise bad(f"node {k}: 'rank' must be a non-negative integer")
            succ = []
            for t in trans:
                if str(t) not in index:
                    raise bad(f"node {k} has a transition to unknown node {t}")
                succ.append(index[str(t)])
            values = []
            for v, idx in zip(vars_, layout):
                val = _from_bits(v, [state[i] for i in idx])
                if not v.is_bool and not v.lo <= int(val) <= v.hi:
                    raise bad(f"node {k}: {v.name}={val} is outside {v.lo}...{v.hi}")
                values.append(val)
            nodes.append(Node(tuple(values), rank, tuple(succ)))
        if "initial" in data:
            init = data["initial"]
            if not isinstance(init, list) or not all(isinstance(t, int) and str(t) in index for t in init):
                raise bad("'initial' must list node ids")
            initial = [index[str(t)] for t in init]
        elif spec is not None:
            names_all = [v.name for v in vars_]
            initial = [k for k, nd in enumerate(nodes)
                       if not violated_assumptions(spec, "env_init", dict(zip(names_all, nd.values)))
                       and not violated_assumptions(spec, "sys_init", dict(zip(names_all, nd.values)))]
        else:
            raise bad("no 'initial' list (plain slugs output needs the spec)")
        semantics = data.get("semantics", "slugs")
        if semantics not in ("slugs", "robotics"):
            raise bad("'semantics' must be 'slugs' or 'robotics'")
        goals = data.get("goals", 1 + max((n.rank for n in nodes), default=0))
        if not isinstance(goals, int) or goals < 1:
            raise bad("'goals' must be a positive integer")
        try:
            return cls(in_vars, out_vars, nodes, initial, semantics, goals, spec)
        except ControllerFormatError as exc:
            raise bad(exc.reason) from None

    # ------------------------------------------------------------ DOT
    def to_dot(self, name: str = "controller") -> str:
        """Graphviz text: one box per state (its valuation and goal), initial states marked."""
        vars_ = self.input_vars + self.output_vars

        def label(k: int) -> str:
            node = self.nodes[k]
            parts = []
            for v, val in zip(vars_, node.values):
                if v.is_bool:
                    parts.append(v.name if val else f"!{v.name}")
                else:
                    parts.append(f"{v.name}={val}")
            n_in = len(self.input_vars)
            text = f"{k} (goal {node.rank})\\nin: {' '.join(parts[:n_in]) or '-'}\\nout: {' '.join(parts[n_in:]) or '-'}"
            return text.replace('"', '\\"')

        lines = [f'digraph "{name}" {{', "  rankdir=LR;", '  node [shape=box, fontname="monospace"];']
        for k in self.initial:
            lines.append(f'  init{k} [shape=point, label=""];')
            lines.append(f"  init{k} -> n{k};")
        for k in range(len(self.nodes)):
            lines.append(f'  n{k} [label="{label(k)}"];')
        for k, node in enumerate(self.nodes):
            for s in node.succ:
                lines.append(f"  n{k} -> n{s};")
        lines.append("}")
        return "\n".join(lines) + "\n"


class SymbolicController:
    """A strategy kept as BDDs (for specs whose reachable part is too large to list).

    Same interface as :class:`ExplicitController`; each step costs a few BDD operations.
    ``num_states`` is None (the machine is never enumerated).
    """

    def __init__(self, strategy: Any, semantics: str = "slugs"):
        self.strategy = strategy
        self.semantics = semantics
        self.spec: Spec = strategy.enc.spec
        self.enc = strategy.enc
        self.input_vars = tuple(self.spec.env_vars)
        self.output_vars = tuple(self.spec.sys_vars)
        self._state: tuple[bool, ...] | None = None
        self._goal = 0

    @property
    def inputs(self) -> list[str]:
        return self.spec.inputs

    @property
    def outputs(self) -> list[str]:
        return self.spec.outputs

    @property
    def num_states(self) -> None:
        return None

    @property
    def goals(self) -> int:
        return self.strategy.num_goals

    def _decode_outputs(self, state: tuple[bool, ...]) -> dict[str, Value]:
        bits = dict(zip(self.enc.pre, state))
        return self.enc.decode(bits, self.outputs)

    def reset(self, inputs: Mapping[str, Value], outputs: Mapping[str, Value] | None = None) -> dict[str, Value]:
        key = check_inputs(self.input_vars, inputs)
        vals = dict(zip(self.inputs, key))
        in_bits = self.enc.state_bits(vals, self.inputs)
        out_bits = None
        if outputs is not None:
            out_vals = dict(zip(self.outputs, check_inputs(self.output_vars, outputs, "outputs")))
            out_bits = self.enc.state_bits(out_vals, self.outputs)
        state = self.strategy.initial_for(in_bits, out_bits)
        if state is None:
            violated = violated_assumptions(self.spec, "env_init", vals)
            if out_bits is not None and not violated:
                raise EnvironmentViolation(f"no initial state with inputs {_show(self.inputs, key)} and the given "
                                           "outputs")
            if not violated:
                raise ControllerIncomplete(f"no winning initial state for inputs {_show(self.inputs, key)}")
            raise EnvironmentViolation(f"initial inputs {_show(self.inputs, key)} violate the initial assumptions "
                                       f"({', '.join(violated)})", violated)
        self._state, self._goal = state, 0
        return self._decode_outputs(state)

    def step(self, inputs: Mapping[str, Value]) -> dict[str, Value]:
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        key = check_inputs(self.input_vars, inputs)
        vals = dict(zip(self.inputs, key))
        in_bits = self.enc.state_bits(vals, self.inputs, primed=True)
        if not self.strategy.env_allows(self._state, in_bits):
            cur = self.enc.decode(dict(zip(self.enc.pre, self._state)), self.inputs + self.outputs)
            violated = violated_assumptions(self.spec, "env_trans", cur, vals)
            names = f" ({', '.join(violated)})" if violated else ""
            raise EnvironmentViolation(f"inputs {_show(self.inputs, key)} violate the environment "
                                       f"assumptions{names}", violated)
        move = self.strategy.successor(self._state, self._goal, in_bits)
        if move is None:
            raise ControllerIncomplete(f"strategy has no move for inputs {_show(self.inputs, key)}")
        self._state, self._goal = move
        return self._decode_outputs(self._state)


class TooManyStates(Exception):
    """Internal: the reachable machine exceeds the explicit limit."""


def explicit_from_strategy(strategy: Any, limit: int, semantics: str) -> ExplicitController:
    """Enumerate the reachable part of ``strategy`` breadth first; raises
    :class:`TooManyStates` beyond ``limit`` states."""
    enc = strategy.enc
    spec: Spec = enc.spec
    names_in, names_out = spec.inputs, spec.outputs
    index: dict[tuple[tuple[bool, ...], int], int] = {}
    order: list[tuple[tuple[bool, ...], int]] = []
    succ: list[list[int]] = []

    def visit(key: tuple[tuple[bool, ...], int]) -> int:
        k = index.get(key)
        if k is None:
            k = len(order)
            if k >= limit:
                raise TooManyStates()
            index[key] = k
            order.append(key)
            succ.append([])
        return k

    initial = [visit((s, 0)) for s in strategy.initial_states()]
    head = 0
    while head < len(order):
        state, j = order[head]
        row = succ[head]
        listed = strategy.explicit_moves(state, j)
        for nxt in strategy.moves(state, j) if listed is None else listed:
            row.append(visit(nxt))
        head += 1
    nodes = []
    for (state, j), row in zip(order, succ):
        vals = enc.decode(dict(zip(enc.pre, state)), names_in + names_out)
        nodes.append(Node(tuple(vals[n] for n in names_in + names_out), j, tuple(row)))
    logger.debug("explicit controller: %d states, %d transitions", len(nodes), sum(len(r) for r in succ))
    return ExplicitController(spec.env_vars, spec.sys_vars, nodes, initial, semantics,
                              strategy.num_goals, spec)
