"""LTL formula trees over Boolean and bounded-integer variables, with parsers and printers.

Two notations are read:

- *infix*, the structuredslugs / gr1c syntax (``a & X b -> (x' = x + 1)``), by
  :func:`parse_formula`; ``str(f)`` prints infix that :func:`parse_formula` reads back;
- *prefix* (Polish) slugsin notation (``| ! a b'``) with ``$ n`` memory buffers and
  ``? i`` recalls, by :func:`parse_prefix`; :func:`to_prefix` prints it, turning shared
  sub-formulas back into buffers.

Operator precedence follows slugs' ``doc/input_formats.md`` (high to low): unary
(``! ~ X next () G [] F <>``), ``+``, comparators, ``U``, ``&``, ``|``, ``^``, ``->``
(right-associative), ``<->``. Note that ``^`` binds *weaker* than ``|``, as in slugs.

Nodes are immutable and hashable; ``&``, ``|`` and ``^`` are n-ary and flattened, so
long chains do not make deep trees. Prefix buffers produce DAGs (shared sub-trees);
every walker here memoises by node identity so sharing never blows up.

Integer variables are bounded; their values are exact integers (``+`` does not
wrap). :class:`Bit` names one bit of an integer's slugs encoding (``x@i``: bit ``i``
of ``x - lo``, little-endian), as in slugsin files.
"""
from __future__ import annotations

import re
from typing import Callable, Iterator

from .errors import FormulaSyntaxError

#: Formulas nested deeper than this (after flattening ``& | ^``) are rejected, so
#: recursive walkers stay far from Python's recursion limit.
MAX_DEPTH = 100
#: Integer literals above this are rejected (they would only blow up bit-blasting).
MAX_LITERAL = 2**31

_NAME_RE = re.compile(r"[A-Za-z_.@][A-Za-z0-9_.@]*")
KEYWORDS = frozenset({"X", "F", "G", "U", "W", "next", "TRUE", "FALSE"})


class Formula:
    """Base of all formula and term nodes: immutable, structurally compared, hash cached."""

    __slots__ = ("_hash", "depth")
    _fields: tuple[str, ...] = ()

    def _init(self, *children: "Formula", extra: tuple = ()) -> None:
        object.__setattr__(self, "_hash", hash((type(self).__name__, extra, tuple(c._hash for c in children))))
        object.__setattr__(self, "depth", 1 + max((c.depth for c in children), default=0))

    def __setattr__(self, name, value):  # noqa: D401 - immutability guard
        raise AttributeError(f"{type(self).__name__} is immutable")

    def __hash__(self) -> int:
        return self._hash

    def __eq__(self, other: object) -> bool:
        if self is other:
            return True
        if type(self) is not type(other) or self._hash != other._hash:  # type: ignore[attr-defined]
            return False
        return all(getattr(self, f) == getattr(other, f) for f in self._fields)

    def __ne__(self, other: object) -> bool:
        return not self == other

    def children(self) -> tuple["Formula", ...]:
        return ()

    def __repr__(self) -> str:
        return f"{type(self).__name__}({', '.join(repr(getattr(self, f)) for f in self._fields)})"

    def __str__(self) -> str:
        return to_infix(self)

    # Operator sugar for building formulas in code (tests, the language compiler).
    def __and__(self, other: "Formula") -> "Formula":
        return And.of(self, other)

    def __or__(self, other: "Formula") -> "Formula":
        return Or.of(self, other)

    def __invert__(self) -> "Formula":
        return Not(self)

    def __xor__(self, other: "Formula") -> "Formula":
        return Xor.of(self, other)


# ---------------------------------------------------------------- Boolean atoms

class Const(Formula):
    """TRUE or FALSE."""

    __slots__ = ("value",)
    _fields = ("value",)

    def __init__(self, value: bool):
        object.__setattr__(self, "value", bool(value))
        self._init(extra=(self.value,))


TRUE = Const(True)
FALSE = Const(False)


class Var(Formula):
    """A Boolean variable, current (``a``) or next (``a'``)."""

    __slots__ = ("name", "primed")
    _fields = ("name", "primed")

    def __init__(self, name: str, primed: bool = False):
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "primed", bool(primed))
        self._init(extra=(name, self.primed))


class Bit(Formula):
    """Bit ``index`` of integer variable ``name`` in slugs' offset encoding (``x@index``)."""

    __slots__ = ("name", "index", "primed")
    _fields = ("name", "index", "primed")

    def __init__(self, name: str, index: int, primed: bool = False):
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "index", int(index))
        object.__setattr__(self, "primed", bool(primed))
        self._init(extra=(name, self.index, self.primed))


# ---------------------------------------------------------------- integer terms

class Term(Formula):
    """An integer-valued expression (only allowed under a comparison)."""

    __slots__ = ()


class IntVar(Term):
    """A bounded integer variable, current or next."""

    __slots__ = ("name", "primed")
    _fields = ("name", "primed")

    def __init__(self, name: str, primed: bool = False):
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "primed", bool(primed))
        self._init(extra=(name, self.primed))


class Num(Term):
    """A non-negative integer literal."""

    __slots__ = ("value",)
    _fields = ("value",)

    def __init__(self, value: int):
        object.__setattr__(self, "value", int(value))
        self._init(extra=(self.value,))


class Add(Term):
    """Exact integer sum (no wrap-around)."""

    __slots__ = ("left", "right")
    _fields = ("left", "right")

    def __init__(self, left: Term, right: Term):
        object.__setattr__(self, "left", left)
        object.__setattr__(self, "right", right)
        self._init(left, right)

    def children(self):
        return (self.left, self.right)


COMPARATORS = ("=", "!=", "<", "<=", ">", ">=")


class Compare(Formula):
    """``left op right`` over integer terms; ``op`` is one of :data:`COMPARATORS`."""

    __slots__ = ("op", "left", "right")
    _fields = ("op", "left", "right")

    def __init__(self, op: str, left: Term, right: Term):
        if op not in COMPARATORS:
            raise ValueError(f"unknown comparator {op!r}")
        object.__setattr__(self, "op", op)
        object.__setattr__(self, "left", left)
        object.__setattr__(self, "right", right)
        self._init(left, right, extra=(op,))

    def children(self):
        return (self.left, self.right)


# ---------------------------------------------------------------- connectives

class Not(Formula):
    __slots__ = ("arg",)
    _fields = ("arg",)

    def __init__(self, arg: Formula):
        object.__setattr__(self, "arg", arg)
        self._init(arg)

    def children(self):
        return (self.arg,)


class _NAry(Formula):
    """Associative connective with at least two arguments."""

    __slots__ = ("args",)
    _fields = ("args",)
    symbol = "?"

    def __init__(self, *args: Formula):
        flat: list[Formula] = []
        for a in args:  # always flat, so printing and re-parsing give an equal tree
            flat.extend(a.args if type(a) is type(self) else (a,))  # type: ignore[attr-defined]
        if len(flat) < 2:
            raise ValueError(f"{type(self).__name__} needs at least two arguments")
        object.__setattr__(self, "args", tuple(flat))
        self._init(*self.args)

    def children(self):
        return self.args

    @classmethod
    def of(cls, *args: Formula) -> Formula:
        """Build a node; a single argument is returned as is."""
        if not args:
            raise ValueError(f"{cls.__name__}.of needs an argument")
        return args[0] if len(args) == 1 else cls(*args)


class And(_NAry):
    __slots__ = ()
    symbol = "&"


class Or(_NAry):
    __slots__ = ()
    symbol = "|"


class Xor(_NAry):
    __slots__ = ()
    symbol = "^"


class _Binary(Formula):
    __slots__ = ("left", "right")
    _fields = ("left", "right")

    def __init__(self, left: Formula, right: Formula):
        object.__setattr__(self, "left", left)
        object.__setattr__(self, "right", right)
        self._init(left, right)

    def children(self):
        return (self.left, self.right)


class Implies(_Binary):
    __slots__ = ()


class Iff(_Binary):
    __slots__ = ()


# ---------------------------------------------------------------- temporal

class _Unary(Formula):
    __slots__ = ("arg",)
    _fields = ("arg",)

    def __init__(self, arg: Formula):
        object.__setattr__(self, "arg", arg)
        self._init(arg)

    def children(self):
        return (self.arg,)


class Next(_Unary):
    """``X f``; in GR(1) sections it is pushed onto the atoms (see :func:`push_next`)."""

    __slots__ = ()


class Always(_Unary):
    """``G f``: for display and run checking only, not in GR(1) sections."""

    __slots__ = ()


class Eventually(_Unary):
    """``F f``: for display and run checking only."""

    __slots__ = ()


class Until(_Binary):
    """``f U g`` (strong until): for display and run checking only."""

    __slots__ = ()


TEMPORAL = (Next, Always, Eventually, Until)


# ============================================================== walking helpers

def iter_nodes(f: Formula) -> Iterator[Formula]:
    """Every distinct node of the DAG ``f`` once (by identity), children before parents."""
    seen: set[int] = set()
    stack: list[tuple[Formula, bool]] = [(f, False)]
    while stack:
        node, expanded = stack.pop()
        if expanded:
            yield node
            continue
        if id(node) in seen:
            continue
        seen.add(id(node))
        stack.append((node, True))
        for c in reversed(node.children()):
            if id(c) not in seen:
                stack.append((c, False))


def atoms(f: Formula) -> set[Formula]:
    """The variable atoms (:class:`Var`, :class:`Bit`, :class:`IntVar`) occurring in ``f``."""
    return {n for n in iter_nodes(f) if isinstance(n, (Var, Bit, IntVar))}


def transform(f: Formula, fn: Callable[[Formula, tuple[Formula, ...]], Formula]) -> Formula:
    """Rebuild ``f`` bottom-up: ``fn(node, new_children)`` returns the new node; sharing is kept."""
    memo: dict[int, Formula] = {}
    for node in iter_nodes(f):
        kids = tuple(memo[id(c)] for c in node.children())
        memo[id(node)] = fn(node, kids)
    return memo[id(f)]


def rebuild(node: Formula, kids: tuple[Formula, ...]) -> Formula:
    """``node`` with its children replaced by ``kids`` (the node itself if unchanged)."""
    if all(a is b for a, b in zip(node.children(), kids)):
        return node
    if isinstance(node, _NAry):
        return type(node).of(*kids)
    if isinstance(node, Compare):
        return Compare(node.op, kids[0], kids[1])  # type: ignore[arg-type]
    return type(node)(*kids)


def has_sharing(f: Formula) -> bool:
    """True if some non-atomic node is reachable along two paths (the formula is a DAG)."""
    count: dict[int, int] = {}
    for node in iter_nodes(f):
        for c in node.children():
            if c.children():
                count[id(c)] = count.get(id(c), 0) + 1
                if count[id(c)] > 1:
                    return True
    return False


def prime_all(f: Formula) -> Formula:
    """``f`` with every atom primed; raises if some atom is already primed (nested next)."""
    def fn(node: Formula, kids: tuple[Formula, ...]) -> Formula:
        if isinstance(node, (Var, Bit, IntVar)):
            if node.primed:
                raise FormulaSyntaxError(f"nested next: {to_infix(node)} is already primed")
            if isinstance(node, Bit):
                return Bit(node.name, node.index, True)
            return type(node)(node.name, True)
        if isinstance(node, TEMPORAL):
            raise FormulaSyntaxError(f"temporal operator inside next: {to_infix(node)}")
        return rebuild(node, kids)
    return transform(f, fn)


def push_next(f: Formula) -> Formula:
    """Replace every ``X g`` by ``g`` with its atoms primed (GR(1) normal form)."""
    def fn(node: Formula, kids: tuple[Formula, ...]) -> Formula:
        if isinstance(node, Next):
            return prime_all(kids[0])
        return rebuild(node, kids)
    return transform(f, fn)


# ============================================================== infix printing

_PREC = {Iff: 1, Implies: 2, Xor: 3, Or: 4, And: 5, Until: 6, Compare: 7}
_UNARY_PREC = 8
_ADD_PREC = 9
_ATOM_PREC = 10


def _prec(node: Formula) -> int:
    if isinstance(node, (Not, Next, Always, Eventually)):
        return _UNARY_PREC
    if isinstance(node, Add):
        return _ADD_PREC
    return _PREC.get(type(node), _ATOM_PREC)


def to_infix(f: Formula) -> str:
    """Infix text that :func:`parse_formula` reads back to an equal formula."""
    memo: dict[int, str] = {}

    def wrap(child: Formula, need: int) -> str:
        s = memo[id(child)]
        return f"({s})" if _prec(child) < need else s

    for node in iter_nodes(f):
        if isinstance(node, Const):
            s = "TRUE" if node.value else "FALSE"
        elif isinstance(node, (Var, IntVar)):
            s = node.name + ("'" if node.primed else "")
        elif isinstance(node, Bit):
            s = f"{node.name}@{node.index}" + ("'" if node.primed else "")
        elif isinstance(node, Num):
            s = str(node.value)
        elif isinstance(node, Add):
            s = f"{wrap(node.left, _ADD_PREC)} + {wrap(node.right, _ADD_PREC + 1)}"
        elif isinstance(node, Compare):
            s = f"{wrap(node.left, _ADD_PREC)} {node.op} {wrap(node.right, _ADD_PREC)}"
        elif isinstance(node, Not):
            s = "!" + wrap(node.arg, _UNARY_PREC)
        elif isinstance(node, (Next, Always, Eventually)):
            kw = {Next: "X", Always: "G", Eventually: "F"}[type(node)]
            s = f"{kw} " + wrap(node.arg, _UNARY_PREC)
        elif isinstance(node, _NAry):
            p = _PREC[type(node)]
            s = f" {node.symbol} ".join(wrap(a, p + 1) for a in node.args)
        elif isinstance(node, Implies):  # right-associative
            s = f"{wrap(node.left, 3)} -> {wrap(node.right, 2)}"
        elif isinstance(node, Iff):  # left-associative
            s = f"{wrap(node.left, 1)} <-> {wrap(node.right, 2)}"
        elif isinstance(node, Until):  # always parenthesised operands below U
            s = f"{wrap(node.left, 7)} U {wrap(node.right, 7)}"
        else:  # pragma: no cover - all node types are listed
            raise TypeError(type(node))
        memo[id(node)] = s
    return memo[id(f)]


# ============================================================== infix parsing

_TOKEN_RE = re.compile(
    r"\s*(?:(?P<num>\d+)|(?P<name>[A-Za-z_.@][A-Za-z0-9_.@]*)"
    r"|(?P<op><-->|-->|<->|->|\[\]|<>|\(\)|&&|\|\||/\\|\\/|==|!=|<=|>=|[!~&|^()<>=+'*/-]))"
)


class _Tok:
    __slots__ = ("kind", "text", "col")

    def __init__(self, kind: str, text: str, col: int):
        self.kind, self.text, self.col = kind, text, col


def _tokenize(text: str) -> list[_Tok]:
    toks: list[_Tok] = []
    pos, n = 0, len(text)
    while pos < n:
        m = _TOKEN_RE.match(text, pos)
        if not m or m.end() == pos:
            rest = text[pos:].lstrip()
            if not rest:
                break
            col = n - len(rest) + 1
            raise FormulaSyntaxError(f"unexpected character {rest[0]!r}", col)
        kind = m.lastgroup or ""
        tok_text = m.group(kind)
        toks.append(_Tok(kind, tok_text, m.start(kind) + 1))
        pos = m.end()
    toks.append(_Tok("end", "", n + 1))
    return toks


class _Name(Formula):
    """Parser placeholder: a name whose type (Boolean or integer) its context decides."""

    __slots__ = ("name", "primed", "col")
    _fields = ("name", "primed")

    def __init__(self, name: str, primed: bool, col: int):
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "primed", primed)
        object.__setattr__(self, "col", col)
        self._init(extra=(name, primed))


_BIT_RE = re.compile(r"^(?P<base>[A-Za-z_.][A-Za-z0-9_.]*)@(?P<idx>\d+)(?:\.(?P<lo>-?\d+)\.(?P<hi>-?\d+))?$")


def _as_bool(node: Formula, col: int) -> Formula:
    if isinstance(node, _Name):
        m = _BIT_RE.match(node.name)
        if m:
            return Bit(m.group("base"), int(m.group("idx")), node.primed)
        if "@" in node.name:
            raise FormulaSyntaxError(f"malformed bit name {node.name!r} (expected name@index)", node.col)
        return Var(node.name, node.primed)
    if isinstance(node, Term):
        raise FormulaSyntaxError("an integer expression is used as a condition (compare it with = != < <= > >=)", col)
    return node


def _as_term(node: Formula, col: int) -> Term:
    if isinstance(node, _Name):
        if "@" in node.name:
            raise FormulaSyntaxError(f"bit {node.name!r} used as a number", node.col)
        return IntVar(node.name, node.primed)
    if isinstance(node, Term):
        return node
    raise FormulaSyntaxError("a condition is used as a number", col)


_BINARY = {  # token -> (precedence, kind); higher binds tighter
    "<->": (1, "iff"), "<-->": (1, "iff"),
    "->": (2, "implies"), "-->": (2, "implies"),
    "^": (3, "xor"),
    "|": (4, "or"), "||": (4, "or"), "\\/": (4, "or"),
    "&": (5, "and"), "&&": (5, "and"), "/\\": (5, "and"),
    "U": (6, "until"),
    **{op: (7, "cmp") for op in COMPARATORS + ("==",)},
    "+": (9, "add"),
}
_UNARY = {"!": Not, "~": Not, "X": Next, "next": Next, "()": Next,
          "G": Always, "[]": Always, "F": Eventually, "<>": Eventually}
_NARY = {"xor": Xor, "or": Or, "and": And}


class _InfixParser:
    """Precedence climbing: one frame pair per nesting level, bounded by :data:`MAX_DEPTH`."""

    def __init__(self, text: str):
        self.toks = _tokenize(text)
        self.i = 0
        self.nesting = 0

    def peek(self) -> _Tok:
        return self.toks[self.i]

    def take(self) -> _Tok:
        t = self.toks[self.i]
        self.i += 1
        return t

    def parse(self) -> Formula:
        f = self.expr(1)
        t = self.peek()
        if t.kind != "end":
            raise FormulaSyntaxError(f"unexpected {_describe(t)}", t.col)
        f = _as_bool(f, 1)
        if f.depth > MAX_DEPTH:
            raise FormulaSyntaxError(f"formula nested more than {MAX_DEPTH} levels deep", 1)
        return f

    def _enter(self, col: int) -> None:
        self.nesting += 1
        if self.nesting > MAX_DEPTH:
            raise FormulaSyntaxError(f"formula nested more than {MAX_DEPTH} levels deep", col)

    def _binary(self, t: _Tok) -> tuple[int, str] | None:
        if t.kind == "op" or (t.kind == "name" and t.text in ("U", "W")):
            if t.text == "W":
                raise FormulaSyntaxError("weak until (W) is not supported", t.col)
            if t.text in ("-", "*", "/"):
                raise FormulaSyntaxError(f"arithmetic operator {t.text!r} is not supported (only +)", t.col)
            return _BINARY.get(t.text)
        return None

    def expr(self, min_prec: int) -> Formula:
        left = self.unary()
        while True:
            t = self.peek()
            info = self._binary(t)
            if info is None or info[0] < min_prec:
                return left
            prec, kind = info
            self.take()
            if kind in _NARY:
                args = [left, self.expr(prec + 1)]
                while self.peek().text in [k for k, v in _BINARY.items() if v == info]:
                    self.take()
                    args.append(self.expr(prec + 1))
                left = _NARY[kind](*(_as_bool(x, t.col) for x in args))
            elif kind == "implies" or kind == "until":  # right-associative
                self._enter(t.col)
                right = self.expr(prec)
                self.nesting -= 1
                cls = Implies if kind == "implies" else Until
                left = cls(_as_bool(left, t.col), _as_bool(right, t.col))
            elif kind == "iff":
                left = Iff(_as_bool(left, t.col), _as_bool(self.expr(prec + 1), t.col))
            elif kind == "cmp":
                right = self.expr(prec + 1)
                nxt = self._binary(self.peek())
                if nxt is not None and nxt[1] == "cmp":
                    raise FormulaSyntaxError("comparisons do not chain; use & between them", self.peek().col)
                op = "=" if t.text == "==" else t.text
                left = Compare(op, _as_term(left, t.col), _as_term(right, t.col))
            else:  # add, left-associative
                left = Add(_as_term(left, t.col), _as_term(self.expr(prec + 1), t.col))
            if left.depth > MAX_DEPTH:
                raise FormulaSyntaxError(f"formula nested more than {MAX_DEPTH} levels deep", t.col)

    def unary(self) -> Formula:
        t = self.peek()
        if t.text in _UNARY and t.kind in ("op", "name"):
            self.take()
            self._enter(t.col)
            arg = self.expr(7)  # unary operators take a comparison: `! x = 3` is !(x = 3)
            self.nesting -= 1
            return _UNARY[t.text](_as_bool(arg, t.col))
        return self.postfix()

    def postfix(self) -> Formula:
        node = self.primary()
        while self.peek().text == "'":
            t = self.take()
            if isinstance(node, _Name):
                if node.primed:
                    raise FormulaSyntaxError(f"{node.name} is primed twice", t.col)
                node = _Name(node.name, True, node.col)
            elif isinstance(node, Num):
                raise FormulaSyntaxError("a number cannot be primed", t.col)
            else:
                node = Next(_as_bool(node, t.col))
        return node

    def primary(self) -> Formula:
        t = self.take()
        if t.kind == "num":
            value = int(t.text)
            if value > MAX_LITERAL:
                raise FormulaSyntaxError(f"integer literal {t.text} is larger than {MAX_LITERAL}", t.col)
            return Num(value)
        if t.kind == "name":
            if t.text == "TRUE":
                return TRUE
            if t.text == "FALSE":
                return FALSE
            if t.text in KEYWORDS:
                raise FormulaSyntaxError(f"unexpected keyword {t.text!r}", t.col)
            return _Name(t.text, False, t.col)
        if t.text == "(":
            self._enter(t.col)
            inner = self.expr(1)
            self.nesting -= 1
            close = self.take()
            if close.text != ")":
                raise FormulaSyntaxError(f"expected ')' but found {_describe(close)}", close.col)
            return inner
        raise FormulaSyntaxError(f"expected a variable, a number, TRUE, FALSE or '(' but found {_describe(t)}", t.col)


def _describe(t: _Tok) -> str:
    return "end of line" if t.kind == "end" else repr(t.text)


def parse_formula(text: str) -> Formula:
    """Parse infix ``text`` into a formula; raises :class:`FormulaSyntaxError` with a column.

    Names are typed by context: a name under a comparison or ``+`` is an integer
    variable, any other name is a Boolean variable, and ``x@i`` is bit ``i`` of
    integer ``x``. :mod:`ltl.spec` checks these against the declarations.
    """
    return _InfixParser(text).parse()


# ============================================================== prefix (slugsin)

_PREFIX_OPS = {"!": 1, "&": 2, "|": 2, "^": 2}


def _prefix_atom(tok: str, col: int) -> Formula:
    if tok == "1":
        return TRUE
    if tok == "0":
        return FALSE
    primed = tok.endswith("'")
    name = tok[:-1] if primed else tok
    if not _NAME_RE.fullmatch(name) or name in KEYWORDS:
        raise FormulaSyntaxError(f"unexpected token {tok!r}", col)
    return _as_bool(_Name(name, primed, col), col)


def parse_prefix(text: str) -> Formula:
    """Parse one slugsin prefix formula (``!``, ``&``, ``|``, ``^``, ``0``, ``1``, ``$``, ``?``).

    Iterative, so arbitrarily long operator chains cannot exhaust the stack;
    ``$ n f0 .. f(n-1)`` is the value of its last element, and ``? i`` inside it
    shares element ``i`` (the result is a DAG).
    """
    # Token positions are kept for error columns.
    toks = [(m.group(0), m.start() + 1) for m in re.finditer(r"\S+", text)]
    if not toks:
        raise FormulaSyntaxError("empty formula", 1)
    # frames: [kind, needed, items, col]; kind is an operator or "$"
    stack: list[list] = []
    result: Formula | None = None
    i = 0

    def build(op: str, items: list[Formula]) -> Formula:
        if op == "!":
            return Not(items[0])
        return {"&": And, "|": Or, "^": Xor}[op](*items)

    while i < len(toks):
        tok, col = toks[i]
        if result is not None:
            raise FormulaSyntaxError(f"stray characters after the formula: {tok!r}", col)
        value: Formula | None = None
        if tok in _PREFIX_OPS:
            stack.append([tok, _PREFIX_OPS[tok], [], col])
        elif tok == "$":
            i += 1
            if i >= len(toks) or not toks[i][0].isdigit() or int(toks[i][0]) < 1:
                raise FormulaSyntaxError("expected a positive number of memory elements after '$'", col)
            stack.append(["$", int(toks[i][0]), [], col])
        elif tok == "?":
            i += 1
            if i >= len(toks) or not toks[i][0].isdigit():
                raise FormulaSyntaxError("expected a number after the recall operator '?'", col)
            idx = int(toks[i][0])
            frame = next((fr for fr in reversed(stack) if fr[0] == "$"), None)
            if frame is None:
                raise FormulaSyntaxError("recall '?' outside a memory buffer '$'", col)
            if idx >= len(frame[2]):
                raise FormulaSyntaxError(f"recall of memory element {idx} that has not been stored yet", col)
            value = frame[2][idx]
        else:
            value = _prefix_atom(tok, col)
        while value is not None:
            if not stack:
                result = value
                break
            frame = stack[-1]
            frame[2].append(value)
            if len(frame[2]) < frame[1]:
                break
            stack.pop()
            value = frame[2][-1] if frame[0] == "$" else build(frame[0], frame[2])
            if value.depth > MAX_DEPTH:
                raise FormulaSyntaxError(f"formula nested more than {MAX_DEPTH} levels deep", frame[3])
        if len(stack) > 100_000:
            raise FormulaSyntaxError("formula too large", col)
        i += 1
    if result is None:
        raise FormulaSyntaxError("premature end of formula (an operator lacks operands)", len(text) + 1)
    return result


def to_prefix(f: Formula, bit_name: Callable[[Bit], str] | None = None) -> str:
    """slugsin prefix text for a Boolean-level formula; shared sub-formulas become ``$`` buffers.

    ``bit_name`` renders integer bits (slugs names bit 0 ``x@0.lo.hi``); integer
    comparisons and temporal operators other than primes cannot be printed in
    prefix and raise ``ValueError``.
    """
    uses: dict[int, int] = {}
    order: list[Formula] = []
    for node in iter_nodes(f):
        order.append(node)
        for c in node.children():
            uses[id(c)] = uses.get(id(c), 0) + 1
    shared = [n for n in order if uses.get(id(n), 0) > 1 and n.children() and n is not f]
    slot = {id(n): k for k, n in enumerate(shared)}

    def render(node: Formula, top: bool) -> list[str]:
        if not top and id(node) in slot:
            return ["?", str(slot[id(node)])]
        if isinstance(node, Const):
            return ["1" if node.value else "0"]
        if isinstance(node, Var):
            return [node.name + ("'" if node.primed else "")]
        if isinstance(node, Bit):
            name = bit_name(node) if bit_name else f"{node.name}@{node.index}"
            return [name + ("'" if node.primed else "")]
        if isinstance(node, Not):
            return ["!"] + render(node.arg, False)
        if isinstance(node, _NAry):
            out = render(node.args[0], False)
            for a in node.args[1:]:
                out = [node.symbol] + out + render(a, False)
            return out
        if isinstance(node, Implies):
            return ["|", "!"] + render(node.left, False) + render(node.right, False)
        if isinstance(node, Iff):
            return ["!", "^"] + render(node.left, False) + render(node.right, False)
        raise ValueError(f"cannot write {type(node).__name__} in slugsin prefix notation: {to_infix(node)}")

    body = render(f, True)
    if not shared:
        return " ".join(body)
    parts = ["$", str(len(shared) + 1)]
    for n in shared:
        parts += render(n, True)
    return " ".join(parts + body)


# ============================================================== evaluation

def evaluate(f: Formula, value: Callable[[Formula], bool | int]) -> bool:
    """Truth of a temporal-free ``f``; ``value(atom)`` gives each atom's value.

    Atoms are :class:`Var` / :class:`Bit` (Booleans) and :class:`IntVar` (ints).
    A reference evaluator for tests and error messages; the checker compiles its own.
    """
    memo: dict[int, bool | int] = {}
    for node in iter_nodes(f):
        k = [memo[id(c)] for c in node.children()]
        if isinstance(node, Const):
            r: bool | int = node.value
        elif isinstance(node, (Var, Bit, IntVar)):
            r = value(node)
        elif isinstance(node, Num):
            r = node.value
        elif isinstance(node, Add):
            r = k[0] + k[1]
        elif isinstance(node, Compare):
            a, b = k
            r = {"=": a == b, "!=": a != b, "<": a < b, "<=": a <= b, ">": a > b, ">=": a >= b}[node.op]
        elif isinstance(node, Not):
            r = not k[0]
        elif isinstance(node, And):
            r = all(k)
        elif isinstance(node, Or):
            r = any(k)
        elif isinstance(node, Xor):
            r = sum(bool(x) for x in k) % 2 == 1
        elif isinstance(node, Implies):
            r = (not k[0]) or bool(k[1])
        elif isinstance(node, Iff):
            r = bool(k[0]) == bool(k[1])
        else:
            raise ValueError(f"cannot evaluate temporal operator {type(node).__name__} on one state")
        memo[id(node)] = r
    return bool(memo[id(f)])
