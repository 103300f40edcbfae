"""Reading and writing slugs' spec formats: ``structuredslugs`` and ``slugsin``.

Both formats are described in slugs' ``doc/input_formats.md``. Shared rules:

- ``[SECTION]`` headers (``INPUT OUTPUT ENV_INIT SYS_INIT ENV_TRANS SYS_TRANS
  ENV_LIVENESS SYS_LIVENESS``), one declaration or one property per line;
- ``#`` starts a comment line; a comment line *directly* above a property line is that
  property's provenance label (leading ``#`` and blanks stripped), per the project's
  contracts: ``# [s2] drop it in the right bin``;
- a property line is infix (structuredslugs only) or slugsin prefix notation; as in
  slugs' compiler, a line that parses as prefix is taken as prefix.

structuredslugs declares integers as ``x: lo...hi``. slugsin only has Booleans; an
integer appears as its bits ``x@0.lo.hi x@1 ...`` (slugs' offset encoding, little
endian), which :func:`read_slugsin` folds back into an integer variable. The range
constraints slugs' compiler emits for such an integer are implicit in :class:`Spec`,
so they are recognised and dropped; if they are missing, the integer is widened to
all ``2**n`` values its bits can take, so the meaning is unchanged.

Files larger than :data:`MAX_SPEC_BYTES` are rejected before reading.
"""
from __future__ import annotations

import logging
import os
import re
from pathlib import Path

from .errors import FormulaSyntaxError, SpecError
from .formula import (Bit, Formula, has_sharing, parse_formula, parse_prefix, to_infix,
                      to_prefix)
from .spec import SECTIONS, Conjunct, Spec, Variable

logger = logging.getLogger(__name__)

#: Spec files above this size are bad input (the largest benchmark is ~50 kB).
MAX_SPEC_BYTES = 4 * 1024 * 1024

_HEADERS = {"[INPUT]": "INPUT", "[OUTPUT]": "OUTPUT", **{f"[{s.upper()}]": s for s in SECTIONS}}
_UNSUPPORTED = {"[OBSERVABLE_INPUT]", "[UNOBSERVABLE_INPUT]", "[CONTROLLABLE_INPUT]"}
_DECL_RE = re.compile(r"^(?P<name>[^:\s]+)\s*(?::\s*(?P<lo>-?\d+)\s*\.\.\.\s*(?P<hi>-?\d+))?$")
_SLUGS_BIT_RE = re.compile(r"^(?P<base>[A-Za-z_.][A-Za-z0-9_.]*)@(?P<idx>\d+)(?:\.(?P<lo>-?\d+)\.(?P<hi>-?\d+))?$")


# ---------------------------------------------------------------- reading

def _read_text(path: str | os.PathLike) -> str:
    p = Path(path)
    try:
        size = p.stat().st_size
    except FileNotFoundError:
        raise SpecError("no such file", str(p)) from None
    except OSError as exc:
        raise SpecError(f"cannot read: {exc.strerror}", str(p)) from None
    if p.is_dir():
        raise SpecError("is a directory, expected a spec file", str(p))
    if size > MAX_SPEC_BYTES:
        raise SpecError(f"file is {size} bytes, over the {MAX_SPEC_BYTES}-byte limit for spec files", str(p), 1)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise SpecError(f"cannot read: {exc.strerror}", str(p)) from None
    return _decode(data, str(p))


def _decode(data: bytes, source: str) -> str:
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise SpecError(f"not UTF-8 text (byte {exc.start})", source, line) from None
    if "\x00" in text:
        raise SpecError("binary data (NUL byte) in a spec file", source, text[: text.index("\x00")].count("\n") + 1)
    return text


class _Lines:
    """The common line structure: sections, declarations, properties with labels."""

    def __init__(self, text: str, source: str):
        self.source = source
        self.decls: dict[str, list[tuple[str, int]]] = {"INPUT": [], "OUTPUT": []}
        self.props: dict[str, list[tuple[str, str | None, int]]] = {s: [] for s in SECTIONS}
        section: str | None = None
        pending: str | None = None
        saw_anything = False
        for lineno, raw in enumerate(text.splitlines(), start=1):
            line = raw.strip()
            if not line:
                pending = None
                continue
            if line.startswith("#"):
                label = line.lstrip("#").strip()
                pending = label or None
                continue
            saw_anything = True
            if line.startswith("["):
                if line in _UNSUPPORTED:
                    raise SpecError(f"section {line} is not supported", source, lineno)
                if line not in _HEADERS:
                    raise SpecError(f"unknown section {_short(line)}", source, lineno)
                section = _HEADERS[line]
                pending = None
                continue
            if section is None:
                raise SpecError(f"{_short(line)!s} is outside any section (expected a header such as [INPUT])",
                                source, lineno)
            if section in self.decls:
                self.decls[section].append((line, lineno))
            else:
                self.props[section].append((line, pending, lineno))
            pending = None
        if not saw_anything:
            raise SpecError("empty specification (no sections)", source, 1)


def _short(text: str, n: int = 40) -> str:
    text = text.replace("\t", " ")
    return repr(text if len(text) <= n else text[:n] + "...")


def _parse_property(text: str, source: str, lineno: int, allow_infix: bool) -> Formula:
    try:
        return parse_prefix(text)
    except FormulaSyntaxError as prefix_exc:
        if not allow_infix:
            raise SpecError(f"{prefix_exc.reason} (column {prefix_exc.column})", source, lineno) from None
    try:
        return parse_formula(text)
    except FormulaSyntaxError as exc:
        col = f" (column {exc.column})" if exc.column else ""
        raise SpecError(f"{exc.reason}{col}", source, lineno) from None


def _declare(line: str, source: str, lineno: int, allow_int: bool) -> Variable:
    m = _DECL_RE.match(line)
    if not m:
        raise SpecError(f"malformed declaration {_short(line)} (expected a name or name: lo...hi)", source, lineno)
    name = m.group("name")
    if "'" in name or (allow_int and "@" in name):
        raise SpecError(f"variable name {name!r} must not contain \"'\" or \"@\"", source, lineno)
    if m.group("lo") is None:
        return Variable(name)
    if not allow_int:
        raise SpecError("slugsin declares only Booleans (integers appear as name@bit)", source, lineno)
    lo, hi = int(m.group("lo")), int(m.group("hi"))
    if lo > hi:
        raise SpecError(f"integer {name} has an empty range {lo}...{hi}", source, lineno)
    return Variable.integer(name, lo, hi)


def _build_spec(lines: _Lines, env_vars: list[Variable], sys_vars: list[Variable],
                formulas: dict[str, list[tuple[Formula, str | None, int]]]) -> Spec:
    parts = {s: [Conjunct(f, label, line) for f, label, line in formulas[s]] for s in SECTIONS}
    return Spec(env_vars, sys_vars, source=lines.source, **parts)


def _check_unique(decls: list[tuple[Variable, int]], source: str) -> None:
    seen: dict[str, int] = {}
    for var, lineno in decls:
        if var.name in seen:
            raise SpecError(f"variable {var.name} is declared twice (first on line {seen[var.name]})", source, lineno)
        seen[var.name] = lineno


def read_structuredslugs(text: str, source: str = "<structuredslugs>") -> Spec:
    """Parse structuredslugs ``text``; errors are :class:`SpecError` ``source:line: reason``."""
    lines = _Lines(text, source)
    decl = {k: [(_declare(t, source, n, True), n) for t, n in v] for k, v in lines.decls.items()}
    _check_unique(decl["INPUT"] + decl["OUTPUT"], source)
    formulas = {s: [(_parse_property(t, source, n, True), label, n) for t, label, n in lines.props[s]]
                for s in SECTIONS}
    return _build_spec(lines, [v for v, _ in decl["INPUT"]], [v for v, _ in decl["OUTPUT"]], formulas)


def range_constraint(var: Variable, primed: bool) -> Formula:
    """slugs' compiler's "Variable limits" formula for ``var`` (value - lo < size), as a tree."""
    tokens = ["0"]
    prime = "'" if primed else ""
    for i in range(var.nbits):
        name = _slugs_bit_name(var, i) + prime
        tokens = (["|", "!", name] if (var.size >> i) & 1 else ["&", "!", name]) + tokens
    return parse_prefix(" ".join(tokens))


def _slugs_bit_name(var: Variable, i: int) -> str:
    return f"{var.name}@0.{var.lo}.{var.hi}" if i == 0 else f"{var.name}@{i}"


def read_slugsin(text: str, source: str = "<slugsin>") -> Spec:
    """Parse slugsin ``text`` (prefix notation only); ``x@i`` bits become integer ``x``."""
    lines = _Lines(text, source)
    env_vars, sys_vars, ints = _fold_bits(lines, source)
    formulas = {s: [(_parse_property(t, source, n, False), label, n) for t, label, n in lines.props[s]]
                for s in SECTIONS}
    # Drop the implicit range constraints of folded integers; widen when they are missing.
    for kind, vars_ in (("env", env_vars), ("sys", sys_vars)):
        for k, var in enumerate(vars_):
            if var.is_bool or var.name not in ints or var.size == 2 ** var.nbits:
                continue
            found = True
            for sec, primed in ((f"{kind}_init", False), (f"{kind}_trans", True)):
                target = range_constraint(var, primed)
                before = len(formulas[sec])
                formulas[sec] = [t for t in formulas[sec] if t[0] != target]
                found = found and len(formulas[sec]) < before
            if not found:
                wide = Variable.integer(var.name, var.lo, var.lo + 2 ** var.nbits - 1)
                logger.warning("%s: no range constraints for %s (%d...%d) in %s_init and %s_trans; "
                               "reading it as %d...%d, all values its bits can take",
                               source, var.name, var.lo, var.hi, kind, kind, wide.lo, wide.hi)
                vars_[k] = wide
    return _build_spec(lines, env_vars, sys_vars, formulas)


def _fold_bits(lines: _Lines, source: str) -> tuple[list[Variable], list[Variable], set[str]]:
    out: dict[str, list[Variable]] = {"INPUT": [], "OUTPUT": []}
    ints: set[str] = set()
    all_decls: list[tuple[Variable, int]] = []
    for kind in ("INPUT", "OUTPUT"):
        pending: dict[str, tuple[int, int, int, int]] = {}  # base -> (lo, hi, next bit, line)
        for text, lineno in lines.decls[kind]:
            m = _SLUGS_BIT_RE.match(text)
            if not m:
                if "@" in text:
                    raise SpecError(f"malformed integer bit {_short(text)} (expected x@0.lo.hi, x@1, ...)",
                                    source, lineno)
                var = _declare(text, source, lineno, False)
                out[kind].append(var)
                all_decls.append((var, lineno))
                continue
            base, idx = m.group("base"), int(m.group("idx"))
            if idx == 0:
                if m.group("lo") is None:
                    raise SpecError(f"bit 0 of {base} must be written {base}@0.lo.hi", source, lineno)
                lo, hi = int(m.group("lo")), int(m.group("hi"))
                if lo > hi:
                    raise SpecError(f"integer {base} has an empty range {lo}...{hi}", source, lineno)
                var = Variable.integer(base, lo, hi)
                if var.nbits == 0:
                    raise SpecError(f"integer {base} with a single value has no bits", source, lineno)
                pending[base] = (lo, hi, 1, lineno)
                out[kind].append(var)
                all_decls.append((var, lineno))
                ints.add(base)
            else:
                if base not in pending or pending[base][2] != idx or m.group("lo") is not None:
                    raise SpecError(f"bit {text} is out of order (expected after {base}@0.lo.hi)", source, lineno)
                lo, hi, _, first = pending[base]
                pending[base] = (lo, hi, idx + 1, first)
        for base, (lo, hi, got, lineno) in pending.items():
            need = Variable.integer(base, lo, hi).nbits
            if got != need:
                raise SpecError(f"integer {base} ({lo}...{hi}) needs {need} bits but {got} are declared",
                                source, lineno)
    _check_unique(all_decls, source)
    return out["INPUT"], out["OUTPUT"], ints


def load_spec(path: str | os.PathLike) -> Spec:
    """Read a spec file, choosing the format by extension, else by content.

    ``.slugsin`` is slugsin and ``.structuredslugs`` is structuredslugs; otherwise a
    file declaring ``x@...`` bits is slugsin, and anything else is read as
    structuredslugs (which also accepts prefix lines).
    """
    text = _read_text(path)
    source = str(path)
    suffix = Path(path).suffix.lower()
    if suffix == ".slugsin":
        return read_slugsin(text, source)
    if suffix == ".structuredslugs":
        return read_structuredslugs(text, source)
    lines = _Lines(text, source)
    if any("@" in t for decls in lines.decls.values() for t, _ in decls):
        return read_slugsin(text, source)
    return read_structuredslugs(text, source)


# ---------------------------------------------------------------- writing

def _label_lines(label: str | None) -> list[str]:
    if not label:
        return []
    return ["# " + " ".join(label.split())]


def write_structuredslugs(spec: Spec) -> str:
    """structuredslugs text for ``spec``: labels as comment lines directly above their property.

    Formulas print infix, except shared (``$``-buffer) formulas, which print as
    slugsin prefix lines so that sharing is kept. Reading the text back gives an
    equal spec.
    """
    out: list[str] = []
    for header, vars_ in (("[INPUT]", spec.env_vars), ("[OUTPUT]", spec.sys_vars)):
        out.append(header)
        out.extend(v.declaration() for v in vars_)
        out.append("")
    ints = {v.name: v for v in spec.variables if not v.is_bool}

    def bit_name(b: Bit) -> str:
        return _slugs_bit_name(ints[b.name], b.index)

    for section in SECTIONS:
        out.append(f"[{section.upper()}]")
        for c in spec.section(section):
            out.extend(_label_lines(c.label))
            if has_sharing(c.formula):
                out.append(to_prefix(c.formula, bit_name))
            else:
                out.append(to_infix(c.formula))
        out.append("")
    return "\n".join(out)
