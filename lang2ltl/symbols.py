"""The symbol inventory: every meaning a phrase can be grounded to.

One module that the corpus, the grounder and the compiler share. A symbol is a
kind with named arguments that refer to other symbols (the way an h2sl
constraint refers to its payload and reference), so ``place(object=r1,
region=on(b2))`` and ``place(object=b2, region=on(r1))`` are different symbols.

Text form (used in the corpus, in JSON and in messages)::

    r1                                   an object, by world id
    colour(red)  type(cube)              attributes
    leftmost  near(b1)  left_of(g1)      spatial relations
    in(left_bin)  on(r1)  on(table)      regions
    arm(left)                            arms
    all(colour=red, except=r2)           sets and quantifiers
    place(object=r1, region=in(left_bin), arm=left)
    sequence(first=pick(object=r1), then=place(object=r1, region=in(left_bin)))
    never(place(region=in(left_bin)))    whenever(...)  repeat(...)  until(..., state(...))
    then  before  finally  first         ordering markers
    cancel  correct(region=on(b2))       discourse

The table :data:`KINDS` is the inventory: each kind's group, its arguments and
the groups each argument accepts. :func:`parse_symbol` reads the text form;
``str(symbol)`` prints it back canonically. :class:`SymbolSpace` enumerates
the base symbols of a world, by group, with their sizes.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cached_property
from typing import Iterable, Iterator, Mapping

from .errors import BadInput
from .world import ARMS, COLOURS, TABLE, TYPES, World

# --------------------------------------------------------------------------- groups
OBJECT = "object"        # a world object, the table, or a missing description
ATTRIBUTE = "attribute"  # colour(c), type(t): partial descriptions (HDCG rule symbols)
RELATION = "relation"    # spatial relations, some with a reference object
REGION = "region"        # in(bin), on(cube|table)
ARM = "arm"              # arm(left), arm(right)
SET = "set"              # all(...), rest(...)
ACTION = "action"        # pick, place, stack, unstack, sort
TEMPORAL = "temporal"    # sequence, never, whenever, repeat, until, markers, sense, state
DISCOURSE = "discourse"  # cancel, correct

GROUPS = (OBJECT, ATTRIBUTE, RELATION, REGION, ARM, SET, ACTION, TEMPORAL, DISCOURSE)

#: Atom values an argument may take instead of a symbol.
ATOMS = {
    "colour": tuple(COLOURS),
    "type": TYPES,
    "arm": ARMS,
}


@dataclass(frozen=True)
class ArgSpec:
    """One argument of a kind: which groups (or atom vocabulary) it accepts."""

    name: str
    accepts: tuple[str, ...]  # groups, or ("atom",) for a value from ATOMS[name]
    required: bool = False


@dataclass(frozen=True)
class KindSpec:
    """One entry of the inventory."""

    name: str
    group: str
    args: tuple[ArgSpec, ...] = ()
    doc: str = ""

    def arg(self, name: str) -> ArgSpec | None:
        for a in self.args:
            if a.name == name:
                return a
        return None


_OBJ_OR_SET = (OBJECT, SET)
_INSTRUCTION = (ACTION, TEMPORAL)


def _k(name: str, group: str, doc: str, *args: ArgSpec) -> KindSpec:
    return KindSpec(name, group, tuple(args), doc)


def _ref(required: bool = True) -> ArgSpec:
    return ArgSpec("ref", (OBJECT,), required)


_KIND_LIST = [
    # objects
    _k("object", OBJECT, "a world object by id; printed as the bare id", ArgSpec("id", ("atom",), True)),
    _k(TABLE, OBJECT, "the table top, as in on(table)"),
    _k("missing", OBJECT, "a definite description that matches nothing in the world ('the purple cube')",
       ArgSpec("colour", ("atom",)), ArgSpec("type", ("atom",))),
    # attributes
    _k("colour", ATTRIBUTE, "objects of one colour", ArgSpec("colour", ("atom",), True)),
    _k("type", ATTRIBUTE, "objects of one type (cube or bin)", ArgSpec("type", ("atom",), True)),
    # relations (relative to the described set unless a ref is given)
    _k("left", RELATION, "on the robot's left half of the table"),
    _k("right", RELATION, "on the robot's right half of the table"),
    _k("front", RELATION, "on the far half of the table (larger x)"),
    _k("back", RELATION, "on the near half of the table (smaller x)"),
    _k("middle", RELATION, "the middle one along y of three or more"),
    _k("leftmost", RELATION, "the extreme one to the robot's left among those described"),
    _k("rightmost", RELATION, "the extreme one to the robot's right among those described"),
    _k("top", RELATION, "on top of a stack (nothing on it, something under it)"),
    _k("bottom", RELATION, "at the bottom of a stack (on the table, something on it)"),
    _k("near", RELATION, "close to ref", _ref()),
    _k("next_to", RELATION, "adjacent to ref", _ref()),
    _k("closest", RELATION, "the one closest to ref among those described", _ref()),
    _k("left_of", RELATION, "to the robot's left of ref", _ref()),
    _k("right_of", RELATION, "to the robot's right of ref", _ref()),
    _k("in_front_of", RELATION, "farther from the robot than ref", _ref()),
    _k("behind", RELATION, "closer to the robot than ref", _ref()),
    _k("under", RELATION, "directly under ref in a stack", _ref()),
    # regions
    _k("in", REGION, "inside a bin", ArgSpec("ref", (OBJECT,), True)),
    _k("on", REGION, "on a cube or on the table", ArgSpec("ref", (OBJECT,), True)),
    # arms
    _k("arm", ARM, "the robot's left or right arm (hand, gripper)", ArgSpec("arm", ("atom",), True)),
    # sets and quantifiers
    _k("all", SET, "every cube matching the filters (all, every, both, the red ones, anything)",
       ArgSpec("colour", ("atom",)), ArgSpec("type", ("atom",)),
       ArgSpec("rel", (RELATION, REGION)), ArgSpec("except", _OBJ_OR_SET)),
    _k("rest", SET, "the matching cubes that earlier instructions did not mention (the remaining ones)",
       ArgSpec("colour", ("atom",)), ArgSpec("type", ("atom",))),
    # actions
    _k("pick", ACTION, "pick up and hold", ArgSpec("object", _OBJ_OR_SET, True), ArgSpec("arm", ("atom",))),
    _k("place", ACTION, "put object in or on a region",
       ArgSpec("object", _OBJ_OR_SET, True), ArgSpec("region", (REGION,), True), ArgSpec("arm", ("atom",))),
    _k("stack", ACTION, "build one tower of the objects (on region's cube, if given)",
       ArgSpec("object", _OBJ_OR_SET, True), ArgSpec("region", (REGION,)), ArgSpec("arm", ("atom",))),
    _k("unstack", ACTION, "take object (and what is on it) down onto the table",
       ArgSpec("object", _OBJ_OR_SET, True), ArgSpec("arm", ("atom",))),
    _k("sort", ACTION, "put each colour of the objects into its own bin (sorting is by colour)",
       ArgSpec("object", _OBJ_OR_SET, True), ArgSpec("arm", ("atom",))),
    # temporal structure
    _k("sequence", TEMPORAL, "do first, then then", ArgSpec("first", _INSTRUCTION, True),
       ArgSpec("then", _INSTRUCTION, True)),
    _k("never", TEMPORAL, "a safety rule: never do the pattern (partial pick/place, or an arm)",
       ArgSpec("rule", (ACTION, ARM), True)),
    _k("whenever", TEMPORAL, "a reactive rule: do it for every matching cube, including cubes that arrive",
       ArgSpec("rule", (ACTION,), True)),
    _k("repeat", TEMPORAL, "keep doing it, for cubes present and arriving", ArgSpec("rule", (ACTION,), True)),
    _k("until", TEMPORAL, "rule holds until the state is reached", ArgSpec("rule", _INSTRUCTION, True),
       ArgSpec("state", (TEMPORAL,), True)),
    _k("sense", TEMPORAL, "a trigger: seeing a matching cube ('if you see a red cube')",
       ArgSpec("object", _OBJ_OR_SET, True)),
    _k("state", TEMPORAL, "a condition on the world ('the red cube is in the bin')",
       ArgSpec("object", _OBJ_OR_SET, True), ArgSpec("region", (REGION,), True)),
    _k("then", TEMPORAL, "marker: this sentence's goals come after the previous sentence's"),
    _k("before", TEMPORAL, "marker: this sentence's goals come before the previous sentence's ('but first')"),
    _k("first", TEMPORAL, "marker: this sentence's goals come first"),
    _k("finally", TEMPORAL, "marker: this sentence's goals come after all earlier ones"),
    # discourse
    _k("cancel", DISCOURSE, "withdraw the most recent instruction ('never mind')"),
    _k("correct", DISCOURSE, "replace the stated parts of the most recent instruction ('I meant the right bin')",
       ArgSpec("object", _OBJ_OR_SET), ArgSpec("region", (REGION,)), ArgSpec("arm", ("atom",))),
]

KINDS: dict[str, KindSpec] = {k.name: k for k in _KIND_LIST}

#: Instructions made of instructions: each holds one (or two, ``sequence``) inside.
COMPOSITE_KINDS = frozenset({"sequence", "never", "whenever", "repeat", "until"})
#: Kinds that may stand at a sentence root as instructions (what the compiler reads).
INSTRUCTION_KINDS = frozenset(k.name for k in _KIND_LIST if k.group == ACTION) | COMPOSITE_KINDS
MARKER_KINDS = frozenset({"then", "before", "first", "finally"})
DISCOURSE_KINDS = frozenset({"cancel", "correct"})
ROOT_KINDS = INSTRUCTION_KINDS | MARKER_KINDS | DISCOURSE_KINDS
RESERVED_NAMES = frozenset(KINDS) | {"any"}

#: Phenomena of the inventory, as the corpus counts them (name -> kinds that show it).
PHENOMENA: dict[str, tuple[str, ...]] = {
    "attribute": ("colour", "type"),
    "spatial_relation": ("left", "right", "front", "back", "middle", "leftmost", "rightmost", "top", "bottom",
                         "near", "next_to", "closest", "left_of", "right_of", "in_front_of", "behind", "under"),
    "region": ("in", "on"),
    "arm": ("arm",),
    "pick": ("pick",), "place": ("place",), "stack": ("stack",), "unstack": ("unstack",), "sort": ("sort",),
    "quantifier": ("all", "rest"),
    "sequence": ("sequence", "then", "before", "first", "finally"),
    "safety": ("never",),
    "reactive": ("whenever", "sense"),
    "repetition": ("repeat", "until"),
    "cancellation": ("cancel",),
    "correction": ("correct",),
    "missing_object": ("missing",),
}


class BadSymbol(BadInput):
    """A symbol's text that does not parse or does not fit the inventory."""


# --------------------------------------------------------------------------- the value
ArgValue = "Symbol | str"


@dataclass(frozen=True)
class Symbol:
    """A kind with named arguments; arguments are symbols or atom strings (colour names, arms)."""

    kind: str
    args: tuple[tuple[str, "Symbol | str"], ...] = ()

    def __post_init__(self) -> None:
        args = self.args
        if type(args) is not tuple or len(args) > 1:
            ranks = _arg_ranks(self.kind)
            args = tuple(sorted(args, key=lambda a: ranks.get(a[0], 99)))
            object.__setattr__(self, "args", args)
        # The dataclass hash, computed once: symbols are immutable and hashed very often during search.
        object.__setattr__(self, "_hash", hash((self.kind, args)))

    def __hash__(self) -> int:
        return self._hash

    def __eq__(self, other: object) -> bool:
        # The dataclass equality, with a shortcut through identity and the cached hashes.
        if self is other:
            return True
        if other.__class__ is not self.__class__:
            return NotImplemented
        return self._hash == other._hash and self.kind == other.kind and self.args == other.args

    def __getstate__(self) -> dict:
        # String hashes differ between processes: never carry the cached hash along.
        return {"kind": self.kind, "args": self.args}

    def __setstate__(self, state: dict) -> None:
        object.__setattr__(self, "kind", state["kind"])
        object.__setattr__(self, "args", state["args"])
        object.__setattr__(self, "_hash", hash((state["kind"], state["args"])))

    # construction helpers ----------------------------------------------------
    @staticmethod
    def make(kind: str, **args: "Symbol | str | None") -> "Symbol":
        return Symbol(kind, tuple((k.rstrip("_"), v) for k, v in args.items() if v is not None))

    @staticmethod
    def obj(obj_id: str) -> "Symbol":
        return Symbol("object", (("id", obj_id),))

    # access --------------------------------------------------------------------
    @property
    def spec(self) -> KindSpec:
        return KINDS[self.kind]

    @property
    def group(self) -> str:
        return KINDS[self.kind].group

    def get(self, name: str, default=None):
        for k, v in self.args:
            if k == name:
                return v
        return default

    def __getitem__(self, name: str):
        v = self.get(name)
        if v is None:
            raise KeyError(name)
        return v

    @property
    def id(self) -> str | None:
        """The world id of an object symbol (``table`` for the table), else None."""
        if self.kind == "object":
            return self.get("id")
        if self.kind == TABLE:
            return TABLE
        return None

    def replace(self, **args: "Symbol | str | None") -> "Symbol":
        """A copy with some arguments replaced (None removes one)."""
        current = dict(self.args)
        for k, v in args.items():
            k = k.rstrip("_")
            if v is None:
                current.pop(k, None)
            else:
                current[k] = v
        return Symbol(self.kind, tuple(current.items()))

    def walk(self) -> Iterator["Symbol"]:
        """This symbol and every symbol nested in its arguments, depth first."""
        yield self
        for _, v in self.args:
            if isinstance(v, Symbol):
                yield from v.walk()

    def object_ids(self) -> set[str]:
        """World ids referred to anywhere inside."""
        return {s.get("id") for s in self.walk() if s.kind == "object"}

    # text ----------------------------------------------------------------------
    def __str__(self) -> str:
        if self.kind == "object":
            return str(self.get("id"))
        if not self.args:
            return self.kind
        spec = KINDS.get(self.kind)
        if spec and len(spec.args) == 1:
            return f"{self.kind}({self.args[0][1]})"
        return f"{self.kind}({', '.join(f'{k}={v}' for k, v in self.args)})"

    def __repr__(self) -> str:
        return f"Symbol({str(self)!r})"


_ARG_RANKS: dict[str, dict[str, int]] = {}


def _arg_ranks(kind: str) -> dict[str, int]:
    """``{name: _arg_order(kind, name)}`` for the kind's declared arguments (others rank 99), cached."""
    ranks = _ARG_RANKS.get(kind)
    if ranks is None:
        spec = KINDS.get(kind)
        ranks = {}
        if spec is not None:
            for i, a in enumerate(spec.args):
                ranks.setdefault(a.name, i)
        _ARG_RANKS[kind] = ranks
    return ranks


def _arg_order(kind: str, name: str) -> int:
    spec = KINDS.get(kind)
    if spec is None:
        return 99
    for i, a in enumerate(spec.args):
        if a.name == name:
            return i
    return 99


# --------------------------------------------------------------------------- parsing
_TOKEN = re.compile(r"\s*(?:([A-Za-z_][A-Za-z0-9_\-.:]*)|(\()|(\))|(,)|(=))")


def parse_symbol(text: str, world: World | None = None) -> Symbol:
    """Parse the text form; with a world, also check that object ids exist."""
    parser = _Parser(text)
    raw = parser.value()
    parser.expect_end()
    sym = _interpret(raw, text, None)
    if not isinstance(sym, Symbol):
        raise BadSymbol(f"'{text}': expected a symbol, found the atom '{sym}'")
    validate_symbol(sym, world, text)
    return sym


class _Parser:
    """Recursive descent over ``name`` | ``name(arg, key=value, ...)``."""

    def __init__(self, text: str):
        self.text = text
        self.tokens: list[tuple[str, str, int]] = []
        pos = 0
        while pos < len(text):
            m = _TOKEN.match(text, pos)
            if not m or m.end() == pos:
                if text[pos:].strip() == "":
                    break
                raise BadSymbol(f"'{text}': unexpected character '{text[pos:].strip()[0]}' at {pos}")
            kind = next(i for i in range(1, 6) if m.group(i) is not None)
            self.tokens.append((("name", "(", ")", ",", "=")[kind - 1], m.group(kind), m.start(kind)))
            pos = m.end()
        self.i = 0

    def peek(self) -> str | None:
        return self.tokens[self.i][0] if self.i < len(self.tokens) else None

    def take(self, kind: str) -> str:
        if self.peek() != kind:
            where = self.tokens[self.i][2] if self.i < len(self.tokens) else len(self.text)
            raise BadSymbol(f"'{self.text}': expected {kind!r} at {where}")
        tok = self.tokens[self.i][1]
        self.i += 1
        return tok

    def value(self):
        name = self.take("name")
        if self.peek() != "(":
            return (name, None)
        self.take("(")
        args: list[tuple[str | None, object]] = []
        if self.peek() != ")":
            while True:
                if self.peek() == "name" and self.i + 1 < len(self.tokens) and self.tokens[self.i + 1][0] == "=":
                    key = self.take("name")
                    self.take("=")
                    args.append((key, self.value()))
                else:
                    args.append((None, self.value()))
                if self.peek() == ",":
                    self.take(",")
                    continue
                break
        self.take(")")
        return (name, args)

    def expect_end(self) -> None:
        if self.i != len(self.tokens):
            raise BadSymbol(f"'{self.text}': unexpected text after the symbol")


def _interpret(raw, text: str, expect: ArgSpec | None) -> "Symbol | str":
    name, args = raw
    if args is None:
        if expect is not None and "atom" in expect.accepts and name in ATOMS.get(expect.name, ()):
            return name
        if name in KINDS and not KINDS[name].args:
            return Symbol(name)
        if name in KINDS and KINDS[name].args and all(not a.required for a in KINDS[name].args):
            return Symbol(name)
        if expect is not None and expect.accepts == ("atom",):
            raise BadSymbol(f"'{text}': '{name}' is not a valid {expect.name} "
                            f"(one of {', '.join(ATOMS.get(expect.name, ()))})")
        if name in KINDS:
            raise BadSymbol(f"'{text}': {name} needs arguments")
        return Symbol.obj(name)
    if name not in KINDS:
        raise BadSymbol(f"'{text}': unknown symbol kind '{name}'")
    spec = KINDS[name]
    out: list[tuple[str, Symbol | str]] = []
    for i, (key, val) in enumerate(args):
        if key is None:
            if i >= len(spec.args):
                raise BadSymbol(f"'{text}': {name} takes at most {len(spec.args)} arguments")
            key = spec.args[i].name
        a = spec.arg(key)
        if a is None:
            raise BadSymbol(f"'{text}': {name} has no argument '{key}' "
                            f"(it takes {', '.join(x.name for x in spec.args) or 'none'})")
        if any(k == key for k, _ in out):
            raise BadSymbol(f"'{text}': argument '{key}' given twice")
        value = _interpret(val, text, a)
        if isinstance(value, Symbol) and a.accepts == ("atom",) and value.kind == key and len(value.args) == 1:
            value = value.args[0][1]  # arm=arm(left) is written arm=left: one form per meaning
        out.append((key, value))
    return Symbol(name, tuple(out))


def validate_symbol(sym: Symbol, world: World | None = None, text: str | None = None,
                    pattern: bool = False) -> None:
    """Check argument groups and required arguments; with a world, that ids exist and fit.

    Inside ``never(...)`` the action is a *pattern*: its arguments are optional
    (``never(place(region=in(left_bin)))`` forbids putting anything there).
    """
    where = f"'{text or sym}'"
    spec = KINDS.get(sym.kind)
    if spec is None:
        raise BadSymbol(f"{where}: unknown symbol kind '{sym.kind}'")
    given = dict(sym.args)
    for a in spec.args:
        if a.required and a.name not in given and not pattern:
            raise BadSymbol(f"{where}: {sym.kind} needs '{a.name}'")
    for key, val in sym.args:
        a = spec.arg(key)
        if a is None:
            raise BadSymbol(f"{where}: {sym.kind} has no argument '{key}'")
        if isinstance(val, str):
            if "atom" not in a.accepts or (key != "id" and val not in ATOMS.get(key, ())):
                raise BadSymbol(f"{where}: '{val}' is not a valid {key} for {sym.kind}")
            continue
        if val.group not in a.accepts:
            raise BadSymbol(f"{where}: {sym.kind}.{key} takes {' or '.join(a.accepts)}, not {val.group} '{val}'")
        validate_symbol(val, world, text, pattern=sym.kind == "never" and key == "rule")
    if world is not None and sym.kind == "object":
        oid = sym.get("id")
        if oid not in world:
            from .world import UnknownObject
            raise UnknownObject(oid, known=world.ids, where=where)
    if world is not None:
        _check_refs(sym, world, where)


def _check_refs(sym: Symbol, world: World, where: str) -> None:
    ref = sym.get("ref")
    if not isinstance(ref, Symbol) or ref.kind == "missing":
        return  # a missing reference is reported by the task builder, naming its phrase
    if sym.kind == "in" and (ref.kind != "object" or not world.get(ref.id).is_bin):
        raise BadSymbol(f"{where}: in(...) needs a bin, not '{ref}'")
    if sym.kind == "on" and not (ref.kind == TABLE or (ref.kind == "object" and world.get(ref.id).is_cube)):
        raise BadSymbol(f"{where}: on(...) needs a cube or the table, not '{ref}'")


def parse_symbols(texts: Iterable[str], world: World | None = None) -> frozenset[Symbol]:
    return frozenset(parse_symbol(t, world) for t in texts)


# --------------------------------------------------------------------------- convenience
def obj(obj_id: str) -> Symbol:
    return Symbol.obj(obj_id)


def region(kind: str, ref_id: str) -> Symbol:
    ref = Symbol(TABLE) if ref_id == TABLE else Symbol.obj(ref_id)
    return Symbol(kind, (("ref", ref),))


def arm(side: str) -> Symbol:
    return Symbol("arm", (("arm", side),))


# --------------------------------------------------------------------------- symbol spaces
_REL_ATOMS = tuple(k.name for k in _KIND_LIST if k.group == RELATION and not k.args)
_REL_WITH_REF = tuple(k.name for k in _KIND_LIST if k.group == RELATION and k.args)


class SymbolSpace:
    """The base symbols of one world, by group, and the size of the compositional space.

    Base symbols are those a phrase can ground to without composing its
    children's groundings: objects, attributes, relations, regions, arms, simple
    sets, markers and discourse symbols. Actions and temporal structures are
    composed from children, so their space is reported as a size, never listed.
    Enumeration is linear in the number of objects (relations with a reference
    are per object); ``sizes`` lets later work measure pruning.
    """

    def __init__(self, world: World):
        self.world = world

    @cached_property
    def objects(self) -> tuple[Symbol, ...]:
        return tuple(Symbol.obj(o.id) for o in self.world.objects)

    @cached_property
    def cubes(self) -> tuple[Symbol, ...]:
        return tuple(Symbol.obj(o.id) for o in self.world.cubes)

    @cached_property
    def bins(self) -> tuple[Symbol, ...]:
        return tuple(Symbol.obj(o.id) for o in self.world.bins)

    @cached_property
    def missing(self) -> tuple[Symbol, ...]:
        """Descriptions of cubes and bins the world lacks, by colour."""
        present_cube = set(self.world.colours)
        present_bin = {b.color for b in self.world.bins if b.color}
        out = [Symbol.make("missing", colour=c, type="cube") for c in COLOURS if c not in present_cube]
        out += [Symbol.make("missing", colour=c, type="bin") for c in COLOURS if c not in present_bin]
        if not self.world.bins:
            out.append(Symbol.make("missing", type="bin"))
        return tuple(out)

    @cached_property
    def attributes(self) -> tuple[Symbol, ...]:
        cols = list(self.world.colours) + [b.color for b in self.world.bins if b.color]
        seen = dict.fromkeys(cols)
        return tuple([Symbol.make("colour", colour=c) for c in seen] + [Symbol.make("type", type=t) for t in TYPES])

    @cached_property
    def relations(self) -> tuple[Symbol, ...]:
        out = [Symbol(r) for r in _REL_ATOMS]
        for o in self.objects:
            out += [Symbol(r, (("ref", o),)) for r in _REL_WITH_REF]
        return tuple(out)

    @cached_property
    def regions(self) -> tuple[Symbol, ...]:
        out = [region("in", b.id) for b in self.world.bins]
        out += [region("on", c.id) for c in self.world.cubes]
        out.append(region("on", TABLE))
        return tuple(out)

    @cached_property
    def arms(self) -> tuple[Symbol, ...]:
        return tuple(arm(a) for a in ARMS)

    @cached_property
    def sets(self) -> tuple[Symbol, ...]:
        out = [Symbol.make("all", type="cube")]
        out += [Symbol.make("all", colour=c) for c in self.world.colours]
        out += [Symbol.make("rest", type="cube")]
        out += [Symbol.make("rest", colour=c) for c in self.world.colours]
        return tuple(out)

    @cached_property
    def markers(self) -> tuple[Symbol, ...]:
        return tuple(Symbol(m) for m in sorted(MARKER_KINDS))

    @cached_property
    def discourse(self) -> tuple[Symbol, ...]:
        return (Symbol("cancel"),)

    def base(self) -> dict[str, tuple[Symbol, ...]]:
        """Base symbols by group name."""
        return {
            OBJECT: self.objects + (Symbol(TABLE),) + self.missing,
            ATTRIBUTE: self.attributes,
            RELATION: self.relations,
            REGION: self.regions,
            ARM: self.arms,
            SET: self.sets,
            TEMPORAL: self.markers,
            DISCOURSE: self.discourse,
        }

    def sizes(self) -> dict[str, int]:
        """Counts per group, including the (never listed) compositional action space."""
        out = {g: len(v) for g, v in self.base().items()}
        targets = len(self.objects) + len(self.sets)
        arms = len(ARMS) + 1
        out[ACTION] = (targets * arms                      # pick, unstack, sort
                       + targets * len(self.regions) * arms  # place
                       + targets * (1 + len(self.regions)) * arms)  # stack
        out["total"] = sum(out.values())
        return out


def symbols_to_json(symbols: Iterable[Symbol]) -> list[str]:
    return sorted(str(s) for s in symbols)


def symbols_from_json(texts: Iterable[str], world: World | None = None) -> frozenset[Symbol]:
    if isinstance(texts, str) or not all(isinstance(t, str) for t in texts):
        raise BadSymbol("groundings are a list of symbol strings")
    return parse_symbols(texts, world)


def group_of(kind: str) -> str:
    return KINDS[kind].group


def describe_kinds() -> Mapping[str, str]:
    """Kind name -> one-line description, for the README's language table."""
    return {k.name: k.doc for k in _KIND_LIST}
