"""GR(1) specifications: variables, labelled conjuncts and the well-formedness rules.

A spec is the six-section GR(1) form of Piterman, Pnueli and Sa'ar (VMCAI 2006) and
Bloem et al. (JCSS 2012)::

    (env_init -> sys_init) & (G env_trans -> G sys_trans)
        & (&_i GF env_liveness_i -> &_j GF sys_liveness_j)

with slugs' sharper reading of safety (the system must keep ``sys_trans`` for as
long as the environment keeps ``env_trans``). Which variables each section may
mention follows slugs (``src/synthesisContextBasics.cpp``):

=============  ==========================================================
section        may mention
=============  ==========================================================
env_init       current inputs
sys_init       current inputs and outputs
env_trans      current inputs and outputs, next inputs
sys_trans      everything
env_liveness   everything (slugs also allows next outputs here)
sys_liveness   everything
=============  ==========================================================

Integers are bounded (``x: lo...hi``). Their range is *implicit*: the encoder adds
``lo <= x <= hi`` to the owner's init and ``lo <= x' <= hi`` to the owner's trans
(environment for inputs, system for outputs), exactly like slugs' compiler adds its
"Variable limits" lines; the constraints are not conjuncts of the spec.

Every conjunct carries provenance (:class:`Conjunct` ``label`` and ``line``); labels
name conjuncts in cores and errors, and conjuncts without one are named
``"<section> line <n>"`` (see :meth:`Spec.conjunct_name`).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from typing import Iterable, Iterator, Sequence

from .errors import FormulaSyntaxError, SpecError
from .formula import (MAX_LITERAL, TEMPORAL, Bit, Compare, Formula, IntVar, Num, Var, iter_nodes,
                      push_next, to_infix)

SECTIONS = ("env_init", "sys_init", "env_trans", "sys_trans", "env_liveness", "sys_liveness")
GUARANTEE_SECTIONS = ("sys_init", "sys_trans", "sys_liveness")
ASSUMPTION_SECTIONS = ("env_init", "env_trans", "env_liveness")

#: Integer domains larger than this many values are rejected.
MAX_DOMAIN_BITS = 24

_VAR_NAME_RE = re.compile(r"[A-Za-z_.][A-Za-z0-9_.]*")
_RESERVED = frozenset({"X", "F", "G", "U", "W", "next", "TRUE", "FALSE"})

# section -> (may mention outputs, may use primed inputs, may use primed outputs)
_RULES = {
    "env_init": (False, False, False),
    "sys_init": (True, False, False),
    "env_trans": (True, True, False),
    "sys_trans": (True, True, True),
    "env_liveness": (True, True, True),
    "sys_liveness": (True, True, True),
}


@dataclass(frozen=True)
class Variable:
    """A Boolean (``is_bool``) or bounded-integer variable ``lo..hi`` (inclusive)."""

    name: str
    lo: int = 0
    hi: int = 1
    is_bool: bool = True

    @property
    def nbits(self) -> int:
        """Bits in slugs' encoding: the smallest n with 2**n > hi - lo (1 for Booleans)."""
        return 1 if self.is_bool else (self.hi - self.lo).bit_length()

    @property
    def size(self) -> int:
        """Number of values."""
        return self.hi - self.lo + 1

    def values(self) -> range | tuple[bool, bool]:
        return (False, True) if self.is_bool else range(self.lo, self.hi + 1)

    def declaration(self) -> str:
        """The structuredslugs declaration line."""
        return self.name if self.is_bool else f"{self.name}: {self.lo}...{self.hi}"

    @staticmethod
    def integer(name: str, lo: int, hi: int) -> "Variable":
        return Variable(name, lo, hi, is_bool=False)


@dataclass(frozen=True)
class Conjunct:
    """One property line: a formula plus provenance.

    ``label`` is the user's name for it (from a comment line directly above it in the
    file), or None; ``line`` is where it was read (not part of equality, so a spec
    written and read back compares equal).
    """

    formula: Formula
    label: str | None = None
    line: int | None = field(default=None, compare=False)


def _as_conjuncts(items: Iterable[Conjunct | Formula]) -> tuple[Conjunct, ...]:
    return tuple(c if isinstance(c, Conjunct) else Conjunct(c) for c in items)


@dataclass(frozen=True)
class Spec:
    """A GR(1) specification; construction validates it and normalises ``X f`` to primes.

    Raises :class:`~ltl.errors.SpecError` (``file:line: reason``) when a conjunct names an
    undeclared variable, uses a prime where its section forbids one, compares a
    variable with an out-of-range literal, or uses G/F/U.
    """

    env_vars: tuple[Variable, ...]
    sys_vars: tuple[Variable, ...]
    env_init: tuple[Conjunct, ...] = ()
    sys_init: tuple[Conjunct, ...] = ()
    env_trans: tuple[Conjunct, ...] = ()
    sys_trans: tuple[Conjunct, ...] = ()
    env_liveness: tuple[Conjunct, ...] = ()
    sys_liveness: tuple[Conjunct, ...] = ()
    source: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "env_vars", tuple(self.env_vars))
        object.__setattr__(self, "sys_vars", tuple(self.sys_vars))
        self._check_variables()
        table = {v.name: v for v in self.variables}
        for section in SECTIONS:
            checked = tuple(self._checked(section, c, table) for c in _as_conjuncts(getattr(self, section)))
            object.__setattr__(self, section, checked)

    # ------------------------------------------------------------ validation
    def _error(self, reason: str, line: int | None) -> SpecError:
        return SpecError(reason, self.source, line)

    def _check_variables(self) -> None:
        seen: set[str] = set()
        for v in self.variables:
            if not isinstance(v, Variable):
                raise self._error(f"expected a Variable, got {v!r}", None)
            if not _VAR_NAME_RE.fullmatch(v.name) or v.name in _RESERVED:
                raise self._error(f"invalid variable name {v.name!r}", None)
            if v.name in seen:
                raise self._error(f"variable {v.name} is declared twice", None)
            seen.add(v.name)
            if not v.is_bool:
                if v.lo > v.hi:
                    raise self._error(f"integer {v.name} has an empty range {v.lo}...{v.hi}", None)
                if max(abs(v.lo), abs(v.hi)) > MAX_LITERAL or v.nbits > MAX_DOMAIN_BITS:
                    raise self._error(f"integer {v.name} range {v.lo}...{v.hi} is too large "
                                      f"(at most 2**{MAX_DOMAIN_BITS} values)", None)
            elif (v.lo, v.hi) != (0, 1):
                raise self._error(f"Boolean {v.name} must have lo=0, hi=1", None)

    def _checked(self, section: str, c: Conjunct, table: dict[str, Variable]) -> Conjunct:
        where = c.line
        if not isinstance(c.formula, Formula):
            raise self._error(f"{section}: expected a Formula, got {c.formula!r}", where)
        try:
            f = push_next(c.formula)
        except FormulaSyntaxError as exc:
            raise self._error(exc.reason, where) from None
        outputs_ok, primed_in_ok, primed_out_ok = _RULES[section]
        inputs = {v.name for v in self.env_vars}
        for node in iter_nodes(f):
            if isinstance(node, TEMPORAL):
                raise self._error(f"temporal operator in {section}: {to_infix(node)} "
                                  "(GR(1) sections take state or transition formulas; use primes for next)", where)
            if isinstance(node, (Var, Bit, IntVar)):
                var = table.get(node.name)
                shown = to_infix(node)
                if var is None:
                    raise self._error(f"undeclared variable {node.name!r} in {section}", where)
                if isinstance(node, Var) and not var.is_bool:
                    raise self._error(f"{node.name} is an integer ({var.lo}...{var.hi}) used as a condition "
                                      f"in {section}; compare it, e.g. {node.name} = {var.lo}", where)
                if isinstance(node, IntVar) and var.is_bool:
                    raise self._error(f"{node.name} is a Boolean used as a number in {section}", where)
                if isinstance(node, Bit):
                    if var.is_bool:
                        raise self._error(f"{shown}: {node.name} is a Boolean, it has no bits", where)
                    if node.index >= var.nbits:
                        raise self._error(f"{shown}: {node.name} has only {var.nbits} bits", where)
                is_input = node.name in inputs
                if not is_input and not outputs_ok:
                    raise self._error(f"{section} may only mention inputs, but {node.name} is an output "
                                      "(put conditions on outputs in sys_init)", where)
                if node.primed:
                    if section.endswith("_init"):
                        raise self._error(f"primed variable {shown} in {section} "
                                          "(initial conditions talk about the first state only)", where)
                    if is_input and not primed_in_ok or not is_input and not primed_out_ok:
                        raise self._error(f"primed output {shown} in {section}: the environment cannot "
                                          "depend on the system's next move", where)
            if isinstance(node, Compare):
                self._check_literal(node, table, section, where)
        return c if f is c.formula else replace(c, formula=f)

    def _check_literal(self, node: Compare, table: dict[str, Variable], section: str, where: int | None) -> None:
        pairs = [(node.left, node.right), (node.right, node.left)]
        for var_side, num_side in pairs:
            if isinstance(var_side, IntVar) and isinstance(num_side, Num):
                var = table.get(var_side.name)
                if var is None or var.is_bool:
                    return
                slack = 0 if node.op in ("=", "!=") else 1
                if not var.lo - slack <= num_side.value <= var.hi + slack:
                    raise self._error(f"integer literal {num_side.value} is outside the range "
                                      f"{var.lo}...{var.hi} of {var.name} in {section}: {to_infix(node)}", where)

    # ------------------------------------------------------------ access
    @property
    def variables(self) -> tuple[Variable, ...]:
        """Inputs then outputs."""
        return self.env_vars + self.sys_vars

    @property
    def inputs(self) -> list[str]:
        return [v.name for v in self.env_vars]

    @property
    def outputs(self) -> list[str]:
        return [v.name for v in self.sys_vars]

    def var(self, name: str) -> Variable:
        for v in self.variables:
            if v.name == name:
                return v
        raise KeyError(name)

    def section(self, name: str) -> tuple[Conjunct, ...]:
        if name not in SECTIONS:
            raise KeyError(name)
        return getattr(self, name)

    def conjunct_name(self, section: str, index: int) -> str:
        """The label of a conjunct, or a generated one such as ``sys_trans line 14``."""
        c = self.section(section)[index]
        if c.label:
            return c.label
        if c.line is not None:
            return f"{section} line {c.line}"
        return f"{section} #{index + 1}"

    def guarantees(self) -> Iterator[tuple[str, int]]:
        """``(section, index)`` of every system guarantee, in file section order."""
        for s in GUARANTEE_SECTIONS:
            for i in range(len(self.section(s))):
                yield s, i

    def restrict_guarantees(self, keep: Iterable[tuple[str, int]]) -> "Spec":
        """This spec with only the listed guarantees (assumptions unchanged)."""
        keep = set(keep)
        parts = {s: tuple(c for i, c in enumerate(self.section(s)) if (s, i) in keep) for s in GUARANTEE_SECTIONS}
        return replace(self, **parts)

    def with_conjuncts(self, **sections: Sequence[Conjunct | Formula]) -> "Spec":
        """A copy with some sections replaced (validated again)."""
        return replace(self, **{k: _as_conjuncts(v) for k, v in sections.items()})
