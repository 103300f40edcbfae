"""Candidate symbols for a phrase, each with its symbol-side features.

One correspondence variable per (phrase, candidate symbol). The candidates of
a phrase are its *base* symbols (objects, sets and missing descriptions for
noun phrases; relations and regions for prepositional phrases; markers and
``cancel`` for small phrases) plus symbols *composed* from what its
descendants were grounded to: ``in(X)`` from a child's bin, ``all(colour=red,
except=X)``, ``place(object=X, region=R, arm=A)``, ``never(...)``,
``sequence(first=..., then=...)``, ``correct(...)``. This is the distributed
correspondence graph: a parent's space is built from its children's
groundings, so it stays small.

The features here describe the candidate *in context*: its kind and
attributes, spatial facts of the world (ranks along x and y, top of a stack,
in a bin), agreement with the descendants' groundings (satisfies the child's
relation, is the child's object), the discourse context (mentioned one
sentence ago), the text positions of its arguments, and learned-lexicon
matches between the phrase's words and the words associated with the
candidate's properties. :mod:`lang2ltl.model` crosses them with the phrase's
linguistic features.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Iterable, Sequence

import numpy as np

from .discourse import Context, innermost_action
from .lexicon import Lexicon
from .spatial import satisfies
from .symbols import (ACTION, ARM, OBJECT, REGION, RELATION, SET, TEMPORAL, Symbol, SymbolSpace, arm as arm_sym,
                      region as region_sym)
from .world import COLOURS, TABLE, World, WorldObject

_REF_RELATIONS = ("near", "next_to", "closest", "left_of", "right_of", "in_front_of", "behind", "under")
_ATOM_RELATIONS = ("left", "right", "front", "back", "middle", "leftmost", "rightmost", "top", "bottom")
_MARKERS = ("then", "first", "before", "finally")
_ACTIONS = ("pick", "place", "stack", "unstack", "sort")
_WRAPPERS = ("never", "whenever", "repeat")
#: How many of a phrase's best composed actions get wrapped (never/whenever/sequence...).
TOP_ACTIONS = 4
_ATOM_SYMBOLS = tuple(Symbol(r) for r in _ATOM_RELATIONS)
_MARKER_SYMBOLS = tuple(Symbol(m) for m in _MARKERS)
_TABLE_SYMBOL = Symbol("table")
_CANCEL_SYMBOL = Symbol("cancel")
_new_candidate = object.__new__
_REL_ORDER = ("syn", "kind_of", "similar", "has_kind", "thesaurus", "typo", "cousin")


@dataclass(frozen=True)
class Source:
    """A symbol some descendant phrase was grounded to."""

    symbol: Symbol
    phrase: str
    depth: int
    ptype: str
    dep: str
    span: tuple[int, int]
    #: Phrase types from the source up to (not including) the phrase being grounded: "NP<SBAR".
    path: str = ""
    #: The source phrase is a pronoun ("it", "them", "that"), so its own grounding is a guess.
    pronoun: bool = False
    #: Another reading of the source phrase (a same-coloured cube, a set with a relation), not its grounding.
    alt: bool = False
    #: The first word of the source phrase (a preposition for PPs: "into", "next", "on").
    first: str = ""


@dataclass(slots=True)
class Candidate:
    """A candidate symbol of a phrase with its features (slots: generation makes a million of them on the
    corpus, and a slotted object is smaller and quicker to fill than one with a ``__dict__``)."""

    symbol: Symbol
    feats: set[str] = field(default_factory=set)
    sources: dict[str, Source] = field(default_factory=dict)


# --------------------------------------------------------------------------- world facts
class ComposedSymbols:
    """Composed symbols by their parts, for every world that shares it (one grounder's): they are values that
    do not depend on the world, and every corpus monologue has its own world, where the candidates rebuilt
    the same few thousand symbols each time. (The safety patterns stay per world: kept for every world, their
    lists and tuples made the full garbage collections walk a quarter of a million more objects.)"""

    def __init__(self) -> None:
        #: :meth:`WorldFeatures.action`, ``wrapped``, ``ref_relation``, ``region``, ``with_arg`` and ``symbol``
        #: by their arguments.
        self.symbols: dict[tuple, Symbol] = {}


class WorldFeatures:
    """Per-world cache: symbol space and static spatial features of every object. ``composed`` keeps the
    world-independent symbols it composes (its own when not given)."""

    def __init__(self, world: World, composed: ComposedSymbols | None = None):
        self.world = world
        self.space = SymbolSpace(world)
        composed = composed if composed is not None else ComposedSymbols()
        self._symbols = composed.symbols
        self._never: dict[tuple, list] = {}

    @cached_property
    def object_feats(self) -> dict[str, tuple[str, ...]]:
        w, f = self.world, self.world.facts
        out = {}
        present = [o for o in w.objects if o.arrives_at_ms is None]
        for o in w.objects:
            feats = [f"ot={o.type}"]
            if o.color:
                feats.append(f"oc={o.color}")
            if o.arrives_at_ms is not None:
                feats.append("sp:arriving")
                out[o.id] = tuple(feats)
                continue
            same_t = [x.id for x in present if x.type == o.type]
            same_c = [x.id for x in present if x.type == o.type and x.color == o.color]
            for tag, among in (("t", same_t), ("c", same_c)):
                if len(among) < 2:
                    feats.append(f"sp:only_{tag}")
                    continue
                for d in ("left", "right", "front", "back"):
                    if f.extreme(among, d) == o.id:
                        feats.append(f"sp:{d}most_{tag}")
                    elif f.rank(o.id, among, d) == 1 and len(among) >= 3:
                        feats.append(f"sp:{d}second_{tag}")
                if f.middle(among) == o.id:
                    feats.append(f"sp:middle_{tag}")
            if o.is_cube:
                feats.append(f"sp:side_{f.side(o.id)}")
                sup = o.support
                if sup == TABLE:
                    feats.append("sp:on_table")
                elif sup.startswith("held:"):
                    feats.append("sp:held")
                elif w.get(sup).is_bin:
                    feats.append("sp:in_bin")
                else:
                    feats.append("sp:on_cube")
                if not sup.startswith("held:"):
                    if f.above(o.id):
                        feats.append("sp:has_above")
                    st = f.stack(o.id)
                    if len(st) > 1:
                        feats.append("sp:top" if st[-1] == o.id else "sp:bottom" if st[0] == o.id else "sp:mid_stack")
            else:
                feats.append(f"sp:bin_{f.side(o.id)}")
            out[o.id] = tuple(feats)
        return out

    @cached_property
    def present_cubes(self) -> list[str]:
        return [c.id for c in self.world.present_cubes]

    @cached_property
    def cube_objs(self) -> tuple[WorldObject, ...]:
        """``world.present_cubes``, once."""
        return tuple(self.world.present_cubes)

    def cubes_of_colour(self, colour: str | None) -> tuple[str, ...]:
        """Ids of the present cubes of one colour, in world order."""
        out = self._by_colour.get(colour)
        if out is None:
            out = self._by_colour[colour] = tuple(c.id for c in self.cube_objs if c.color == colour)
        return out

    def present_of_type(self, type_: str) -> tuple[str, ...]:
        """Ids of the objects of one type that are there from the start, in world order."""
        out = self._by_type.get(type_)
        if out is None:
            out = self._by_type[type_] = tuple(x.id for x in self.world.objects
                                               if x.type == type_ and x.arrives_at_ms is None)
        return out

    @cached_property
    def _by_colour(self) -> dict[str | None, tuple[str, ...]]:
        return {}

    @cached_property
    def _by_type(self) -> dict[str, tuple[str, ...]]:
        return {}

    def set_size(self, sym: Symbol) -> int:
        n = self._set_sizes.get(sym)
        if n is None:
            n = self._set_sizes[sym] = len([c for c in self.present_cubes if self.set_member(c, sym)])
        return n

    @cached_property
    def arriving_ids(self) -> tuple[str, ...]:
        """The cubes that are not on the scene yet: an action on one can only wait for it ("whenever")."""
        return tuple(o.id for o in self.world.arriving_cubes)

    def arrival(self, sym: Symbol) -> str | None:
        """How an instruction involves a cube that arrives later: ``"obj"`` when it names one (as its object,
        or as a region's reference), ``"set"`` when one of its sets would take one in, else None. Kept per
        symbol."""
        if not self.arriving_ids:
            return None
        memo = self.__dict__.setdefault("_arrival", {})
        if sym in memo:
            return memo[sym]
        out = None
        for sub in sym.walk():
            if sub.kind == "object" and sub.id in self.arriving_ids:
                out = "obj"
                break
            if sub.group == SET and out is None and any(self.set_member(c, sub) for c in self.arriving_ids):
                out = "set"
        memo[sym] = out
        return out

    def already_there(self, obj: Symbol, region: Symbol) -> bool:
        """Whether the object (every present cube of a set) already rests in or on ``region`` at the start:
        putting it there would change nothing ("the purple ones stay on the table" is no such command).
        Kept per arguments."""
        memo = self.__dict__.setdefault("_already", {})
        key = (obj, region)
        out = memo.get(key)
        if out is None:
            out = memo[key] = self._already_there(obj, region)
        return out

    def _already_there(self, obj: Symbol, region: Symbol) -> bool:
        ref = region.get("ref")
        if not isinstance(ref, Symbol) or ref.kind not in ("object", TABLE) or region.kind not in ("in", "on"):
            return False
        target = TABLE if ref.kind == TABLE else ref.id
        if obj.kind == "object":
            ids = [obj.id] if obj.id in self.world and self.world.get(obj.id).is_cube else []
        elif obj.group == SET:
            ids = [c for c in self.present_cubes if self.set_member(c, obj)]
        else:
            ids = []
        if not ids:
            return False
        for c in ids:
            o = self.world.get(c)
            if o.held_by or o.arrives_at_ms is not None:
                return False
            if region.kind == "in" and self.world.facts.bin_of(c) != target:
                return False
            if region.kind == "on" and o.on != target:
                return False
        return True

    def set_member(self, cube: str, sym: Symbol) -> bool:
        """:func:`_set_member` in this world, kept per arguments."""
        key = (cube, sym)
        out = self._members.get(key)
        if out is None:
            out = self._members[key] = self._set_member(cube, sym)
        return out

    def _set_member(self, cube: str, sym: Symbol) -> bool:
        o = self.world.get(cube)
        colour = sym.get("colour")
        if colour is not None and o.color != colour:
            return False
        rel = sym.get("rel")
        if isinstance(rel, Symbol):
            among = self._all_present if colour is None else self.cubes_of_colour(colour)
            if not self.satisfies(cube, rel, among):
                return False
        exc = sym.get("except")
        if isinstance(exc, Symbol):
            if exc.kind == "object" and exc.id == cube:
                return False
            if exc.group == SET and self.set_member(cube, exc):
                return False
        return True

    @cached_property
    def _all_present(self) -> tuple[str, ...]:
        return tuple(self.present_cubes)

    @cached_property
    def _members(self) -> dict[tuple[str, Symbol], bool]:
        return {}

    @cached_property
    def _set_sizes(self) -> dict[Symbol, int]:
        return {}

    # What generation asks of the world for every phrase and child combination, computed once per world.
    @cached_property
    def object_symbols(self) -> tuple[Symbol, ...]:
        """``Symbol.obj(i)`` for every world id, in world order."""
        return tuple(Symbol.obj(i) for i in self.world.ids)

    @cached_property
    def missing_entries(self) -> tuple[tuple[Symbol, str | None, tuple[str, ...]], ...]:
        """Per missing description: the symbol, its colour and the features :meth:`Generator.entities` gives it."""
        return tuple((m, m.get("colour"), (f"oc={m.get('colour')}" if m.get("colour") else "oc=none",
                                           f"ot={m.get('type')}")) for m in self.space.missing)

    @cached_property
    def arm_entries(self) -> tuple[tuple[Symbol, tuple[str, ...]], ...]:
        return tuple((a, (f"arm={a.get('arm')}",)) for a in self.space.arms)

    @cached_property
    def set_bases(self) -> tuple[tuple[Symbol, str | None, Symbol, tuple[str, ...]], ...]:
        """The unrestricted sets (every cube, every cube of a colour): each with its colour, its ``rest`` symbol
        and that symbol's features."""
        bases = [Symbol.make("all", type="cube")] + [Symbol.make("all", colour=c) for c in self.world.colours]
        return tuple((b, b.get("colour"), Symbol("rest", b.args),
                      tuple(["k=rest"] + [f"oc={b.get('colour')}"] * bool(b.get("colour")))) for b in bases)

    @cached_property
    def act_object_feats(self) -> dict[str, tuple[str, ...]]:
        """Per object id: the ``act:o_sp:*`` features of an action on it (:meth:`Generator.action_features`)."""
        keep = ("sp:on_table", "sp:in_bin", "sp:on_cube", "sp:held", "sp:has_above", "sp:arriving")
        return {oid: tuple(f"act:o_{x}" for x in feats if x.startswith("sp:") and x in keep)
                for oid, feats in self.object_feats.items()}

    def satisfies(self, oid: str, rel: Symbol, among: tuple[str, ...]) -> bool:
        """:func:`satisfies` (a function of the world and its arguments), kept per arguments."""
        key = (oid, rel, among)
        out = self._satisfies.get(key)
        if out is None:
            out = self._satisfies[key] = satisfies(self.world, oid, rel, among)
        return out

    @cached_property
    def _satisfies(self) -> dict[tuple, bool]:
        return {}

    def context_info(self, ctx: Context) -> "_ContextInfo":
        """What :class:`Generator` reads of a context (one context at a time is kept: a sentence's phrases
        share it). Contexts are immutable."""
        hit = self._context
        if hit is not None and hit[0] is ctx:
            return hit[1]
        info = _ContextInfo(ctx)
        self._context = (ctx, info)
        return info

    _context: tuple[Context, "_ContextInfo"] | None = None

    def never_patterns(self, objs: tuple[Symbol, ...], regs: tuple[Symbol, ...], arms: tuple[Symbol, ...]) -> list:
        """:meth:`Generator.never_patterns` with each pattern's ``never`` symbol, a function of the symbols of
        the phrase's objects, regions and arms, kept per those symbols (shared: callers must not modify it)."""
        key = (objs, regs, arms)
        out = self._never.get(key)
        if out is None:
            if len(self._never) > 4096:
                self._never.clear()
            out = self._never[key] = [(p, f, self.wrapped("never", p)) for p, f in _never_patterns(objs, regs, arms, self)]
        return out

    # Composed symbols, made once (per world or per :class:`ComposedSymbols`): the candidates of every child
    # combination rebuild the same ones (a symbol is immutable; one object per value also makes the later lookups
    # cheaper).
    def action(self, kind: str, obj: Symbol | None, reg: Symbol | None, arm: str | None) -> Symbol:
        """``Symbol.make(kind, object=obj, region=reg, arm=arm)``."""
        key = (kind, obj, reg, arm)
        out = self._symbols.get(key)
        if out is None:
            out = self._intern(key, Symbol.make(kind, object=obj, region=reg, arm=arm))
        return out

    def wrapped(self, kind: str, rule: Symbol) -> Symbol:
        """``Symbol(kind, (("rule", rule),))``."""
        key = (kind, rule)
        out = self._symbols.get(key)
        if out is None:
            out = self._intern(key, Symbol(kind, (("rule", rule),)))
        return out

    def ref_relation(self, kind: str, ref: Symbol) -> Symbol:
        """``Symbol(kind, (("ref", ref),))``."""
        key = (kind, "ref", ref)
        out = self._symbols.get(key)
        if out is None:
            out = self._intern(key, Symbol(kind, (("ref", ref),)))
        return out

    def region(self, kind: str, ref_id: str) -> Symbol:
        """``region_sym(kind, ref_id)``."""
        key = (kind, "region", ref_id)
        out = self._symbols.get(key)
        if out is None:
            out = self._intern(key, region_sym(kind, ref_id))
        return out

    def with_arg(self, sym: Symbol, name: str, value: Symbol) -> Symbol:
        """``sym.replace(**{name: value})``."""
        key = ("with", sym, name, value)
        out = self._symbols.get(key)
        if out is None:
            out = self._intern(key, sym.replace(**{name: value}))
        return out

    def symbol(self, kind: str, args: tuple[tuple[str, Symbol], ...]) -> Symbol:
        """``Symbol(kind, args)``."""
        key = ("symbol", kind, args)
        out = self._symbols.get(key)
        if out is None:
            out = self._intern(key, Symbol(kind, args))
        return out

    def _intern(self, key: tuple, sym: Symbol) -> Symbol:
        if len(self._symbols) > 200_000:
            self._symbols.clear()
        self._symbols[key] = sym
        return sym


class _ContextInfo:
    """The roles of a context that :class:`Generator` uses, computed once per context (shared by the
    generators of its phrases: nobody may modify them)."""

    def __init__(self, ctx: Context):
        self.recent: dict[Symbol, int] = {}
        for d, s in ctx.recent_entities():
            for sub in s.walk():
                if sub not in self.recent or d < self.recent[sub]:
                    self.recent[sub] = d
        self.named: dict[Symbol, int] = {}
        for d, s in ctx.recent_named():
            if s not in self.named or d < self.named[s]:
                self.named[s] = d
        last = ctx.instructions[-1].symbol if ctx.instructions else None
        self.last_object = _first_arg(last, "object") if last is not None else None
        self.last_region = _first_arg(last, "region") if last is not None else None
        self.last_kind = innermost_action(last).kind if last is not None and innermost_action(last) else None
        last_sentence = ctx.last_goal_sentence()
        self.ctx_objects: set[Symbol] = set()
        self.ctx_regions: set[Symbol] = set()
        self.ctx_held: set[Symbol] = set()
        for ins in ctx.instructions:
            if ins.sentence != last_sentence:
                continue
            for act in _actions_in(ins.symbol):
                obj, reg = act.get("object"), act.get("region")
                if isinstance(obj, Symbol):
                    self.ctx_objects.add(obj)
                    if act.kind == "pick":
                        self.ctx_held.add(obj)
                if isinstance(reg, Symbol):
                    self.ctx_regions.add(reg)
                    if isinstance(reg.get("ref"), Symbol):
                        self.ctx_regions.add(reg["ref"])
        #: Per arm ("left", "right"): how many sentences ago it acted (or was named), the nearest time.
        self.arms_used = {s.get("arm"): d for s, d in self.recent.items() if s.kind == "arm"}
        self._objects: dict[Symbol, tuple] = {}
        self._other: dict[Symbol, tuple[str, ...]] = {}

    def object_part(self, wf: WorldFeatures, sym: Symbol, oid: str) -> tuple:
        """``(features, d, o)``: the first features of :meth:`Generator.object_features` (the world's facts and
        the context's roles), the object's distance in the context (or None) and the world object."""
        out = self._objects.get(sym)
        if out is not None:
            return out
        world = wf.world
        feats = list(wf.object_feats.get(oid, ()))
        d = self.recent.get(sym)
        if d is not None:
            feats.append(f"c:d{min(d, 3)}")
        dn = self.named.get(sym)
        if dn is not None:
            feats.append(f"c:n{min(dn, 2)}")
            if d is None:
                feats.append("c:n_only")  # named in a phrase, not in an instruction
        if sym in self.ctx_objects:
            feats.append("c:obj1")
            if len(self.ctx_objects) == 1:
                feats.append("c:only_obj1")
        elif any(s.group == SET and wf.set_member(oid, s) for s in self.ctx_objects
                 if world.get(oid).is_cube):
            feats.append("c:in_set1")
        if sym in self.ctx_held:
            feats.append("c:held1")
        if sym in self.ctx_regions:
            feats.append("c:tgt1")
        out = self._objects[sym] = (tuple(feats), d, world.get(oid))
        return out

    def arm_part(self, arm: Symbol) -> tuple[str, ...]:
        """An arm's context roles: ``c:arm_d*`` (it did something that many sentences ago) and
        ``c:arm_other`` (only the other arm did), so "your other hand" can mean the arm not used."""
        mine = self.arms_used.get(arm.get("arm"))
        if mine is not None:
            return (f"c:arm_d{min(mine, 2)}",)
        return ("c:arm_other",) if self.arms_used else ()

    def other(self, world: World, sym: Symbol, o: WorldObject) -> tuple[str, ...]:
        """``c:other1`` (another object of the same type and colour was mentioned one sentence ago) or
        ``c:other1_t`` (of the same type), for an object not in the context."""
        out = self._other.get(sym)
        if out is None:
            oid = o.id
            if any(isinstance(s, Symbol) and s.kind == "object" and dd == 1 and s.id in world
                   and world.get(s.id).type == o.type and s.id != oid
                   and world.get(s.id).color == o.color for s, dd in self.recent.items()):
                out = ("c:other1",)
            elif any(isinstance(s, Symbol) and s.kind == "object" and dd == 1 and s.id in world
                     and world.get(s.id).type == o.type for s, dd in self.recent.items()):
                out = ("c:other1_t",)
            else:
                out = ()
            self._other[sym] = out
        return out


def _set_member(world: World, cube: str, sym: Symbol) -> bool:
    o = world.get(cube)
    colour = sym.get("colour")
    if colour is not None and o.color != colour:
        return False
    rel = sym.get("rel")
    if isinstance(rel, Symbol):
        among = [c.id for c in world.present_cubes if colour is None or c.color == colour]
        if not satisfies(world, cube, rel, among):
            return False
    exc = sym.get("except")
    if isinstance(exc, Symbol):
        if exc.kind == "object" and exc.id == cube:
            return False
        if exc.group == SET and _set_member(world, cube, exc):
            return False
    return True


# --------------------------------------------------------------------------- lexical matching
def lexical_properties(sym: Symbol) -> list[str]:
    """The properties of a symbol that words can express (matched against learned anchors)."""
    k = sym.kind
    props = [f"k={k}"]
    if k == "object":
        return props  # an object's colour and type are added where the world is known
    if k in ("all", "rest", "missing"):
        if sym.get("colour"):
            props.append(f"oc={sym.get('colour')}")
        if sym.get("type"):
            props.append(f"ot={sym.get('type')}")
    if k == "arm":
        props.append(f"arm={sym.get('arm')}")
    if sym.group == ACTION and sym.get("arm"):
        props.append(f"arm={sym.get('arm')}")
    if k in _WRAPPERS + ("until",):
        inner = sym.get("rule")
        if isinstance(inner, Symbol):
            props.append(f"k={inner.kind}")
    return props


_LEX_SETS = frozenset(("all", "rest", "missing"))
_LEX_WRAPPED = frozenset(_WRAPPERS + ("until",))


def _base_key(sym: Symbol, world: World) -> tuple:
    """What :meth:`PhraseLexicon.base_features` of ``sym`` depends on: the kind (hence the group) and the
    values that :func:`lexical_properties` and an object's world facts read. Symbols with the same key have
    the same base features."""
    k = sym.kind
    if k == "object":
        oid = sym.id
        if oid in world:
            o = world.get(oid)
            return (k, True, o.type, o.color or None)
        return (k, False)
    if k in _LEX_SETS:
        return (k, sym.get("colour") or None, sym.get("type") or None)
    if k == "arm":
        return (k, sym.get("arm"))
    if k in _LEX_WRAPPED:
        inner = sym.get("rule")
        return (k, inner.kind if isinstance(inner, Symbol) else None)
    if sym.group == ACTION:
        return (k, sym.get("arm") or None)
    return (k,)


class BaseFeatureCache:
    """:meth:`PhraseLexicon.base_features` by the phrase's words and :func:`_base_key`, for the phrase lexicons
    of every sentence (they depend only on the words, the key, the anchors and the lexicon, which the lexicons
    sharing one cache must share): without it each sentence's phrases recompute them. Equal feature sets are
    stored once, so the long-lived cache adds few objects for the garbage collector to walk."""

    def __init__(self, limit: int = 4096):
        self.limit = limit
        self._by_words: dict[str, tuple[dict[tuple, frozenset[str]], dict[Symbol, frozenset[str]]]] = {}
        self._values: dict[frozenset[str], frozenset[str]] = {}

    def for_words(self, key: str) -> tuple[dict[tuple, frozenset[str]], dict[Symbol, frozenset[str]]]:
        """The base features of the words ``key`` (:attr:`PhraseLexicon.key`) by :func:`_base_key`, and by symbol
        for the symbols other than objects (whose base features do not depend on the world)."""
        out = self._by_words.get(key)
        if out is None:
            if len(self._by_words) >= self.limit:
                self._by_words.clear()
                self._values.clear()
            out = self._by_words[key] = ({}, {})
        return out

    def intern(self, feats: frozenset[str]) -> frozenset[str]:
        """The stored set equal to ``feats`` (``feats`` itself the first time)."""
        return self._values.setdefault(feats, feats)


class PhraseLexicon:
    """For one phrase: which learned properties its words match, and how (cached per word)."""

    def __init__(self, words: Sequence[str], anchors: dict[str, frozenset[str]], lexicon: Lexicon | None,
                 cache: dict, base_cache: BaseFeatureCache | None = None):
        self.words = [w for w in words if w.isalpha()]
        #: The words as one string (its hash is cached), never equal to a single word of the relation cache.
        self.key = "\x00" + "\x1f".join(self.words)
        self._memo: dict[str, list[str]] = {}
        self._base: dict[Symbol, frozenset[str]] = {}
        self._base_world: World | None = None
        self._base_cache = base_cache
        #: Base features by :func:`_base_key` (which includes an object's type and colour: no world needed) and,
        #: for symbols other than objects, by symbol: shared with the other lexicons of the same words through
        #: ``base_cache``.
        self._by_key: dict[tuple, frozenset[str]]
        self._by_symbol: dict[Symbol, frozenset[str]]
        self._by_key, self._by_symbol = ({}, {}) if base_cache is None else base_cache.for_words(self.key)
        self.anchors = anchors
        self.lexicon = lexicon
        self.cache = cache

    def features(self, prop: str) -> list[str]:
        """Learned-lexicon features of ``prop`` for this phrase's words. The result is cached (keyed by the
        words and the property, like the per-word relations) and shared: callers must not modify it."""
        out = self._memo.get(prop)
        if out is None:
            key = (self.key, prop)
            out = self.cache.get(key)
            if out is None:
                out = self.cache[key] = self._features(prop)
            self._memo[prop] = out
        return out

    def names(self, prop: str) -> bool:
        """Whether a word of the phrase is one of ``prop``'s learned anchors: the exact match that
        :meth:`features` reports as ``lx:exact``, without the lexicon's looser relations."""
        anchors = self.anchors.get(prop)
        return bool(anchors) and any(w in anchors for w in self.words)

    def base_features(self, sym: Symbol, world: World) -> frozenset[str]:
        """A new candidate's own features: its kind and group and the learned-lexicon features of its
        properties (an object's type and colour from ``world``). Kept per symbol for this phrase (the
        candidates of every child combination share most symbols), per :func:`_base_key` (what they depend
        on: composed symbols of the same kind share them) and, but for objects, per symbol for every phrase of
        the same words (through the :class:`BaseFeatureCache`). Shared: callers must not modify it."""
        if world is not self._base_world:
            self._base, self._base_world = {}, world
        out = self._base.get(sym)
        if out is None:
            world_free = sym.kind != "object"  # only an object's base features depend on the world
            out = self._by_symbol.get(sym) if world_free else None
            if out is not None:
                self._base[sym] = out
                return out
            key = _base_key(sym, world)
            out = self._by_key.get(key)
            if out is None:
                feats = {f"k={sym.kind}", f"g={sym.group}"}
                props = lexical_properties(sym)
                if sym.kind == "object" and sym.id in world:
                    o = world.get(sym.id)
                    props = props + [f"ot={o.type}"] + ([f"oc={o.color}"] if o.color else [])
                for prop in props:
                    feats.update(self.features(prop))
                out = frozenset(feats)
                if self._base_cache is not None:
                    out = self._base_cache.intern(out)
                self._by_key[key] = out
            if world_free:
                if len(self._by_symbol) > 4096:
                    self._by_symbol.clear()
                self._by_symbol[sym] = out
            self._base[sym] = out
        return out

    def _features(self, prop: str) -> list[str]:
        anchors = self.anchors.get(prop)
        if not anchors or not self.words:
            return []
        family = prop.split("=")[0]
        out = []
        best = None
        for w in self.words:
            if w in anchors:
                out.append(f"lx:exact:{family}")
                continue
            if self.lexicon is None:
                continue
            key = (w, prop)
            rel = self.cache.get(key, 0)
            if rel == 0:
                rel = None
                for a in anchors:
                    r = self.lexicon.relation(w, a)
                    if r is not None and (rel is None or _REL_ORDER.index(r) < _REL_ORDER.index(rel)):
                        rel = r
                self.cache[key] = rel
            if rel is not None and (best is None or _REL_ORDER.index(rel) < _REL_ORDER.index(best)):
                best = rel
        if best is not None:
            out += [f"lx:{best}:{family}", f"lx:{best}"]
        return out


# --------------------------------------------------------------------------- generation
class Generator:
    """Builds the candidates of one phrase."""

    def __init__(self, wf: WorldFeatures, ctx: Context, plex: PhraseLexicon, ptype: str, span: tuple[int, int],
                 desc: Sequence[Source], admissible: "Admissible | None" = None, is_root: bool = False,
                 rank=None, keep: frozenset[Symbol] = frozenset(), local: Sequence[Source] = (),
                 siblings: Sequence[Source] = ()):
        self.is_root = is_root
        #: Groundings of the phrases right after this one under the same parent (possible modifiers).
        self.siblings = list(siblings)
        #: Groundings of phrases earlier in the same sentence (not this phrase's descendants).
        self.local = list(local)
        #: Scores candidates (the model's logits) to choose which actions to wrap and sequence;
        #: in training, ``keep`` adds the actions that occur inside the true groundings.
        self.rank = rank
        self.keep = keep
        self.wf = wf
        self.world = wf.world
        self.ctx = ctx
        self.plex = plex
        self.ptype = ptype
        self.span = span
        self.desc = list(desc)
        self.adm = admissible
        self.out: dict[Symbol, Candidate] = {}
        # The context's roles, computed once per context (shared: never modified here).
        info = self._ctx_info = wf.context_info(ctx)
        self.recent: dict[Symbol, int] = info.recent
        #: Entities named in any phrase of the last sentences, by distance: "the same bin", "that one".
        self.named: dict[Symbol, int] = info.named
        self.last_object = info.last_object
        self.last_region = info.last_region
        self.last_kind = info.last_kind
        # Roles in the most recent sentence that carried instructions: what "it" and "that bin" pick up.
        self.ctx_objects: set[Symbol] = info.ctx_objects
        self.ctx_regions: set[Symbol] = info.ctx_regions
        self.ctx_held: set[Symbol] = info.ctx_held

    # -------------------------------------------------------------- bookkeeping
    def add(self, sym: Symbol, feats: Iterable[str], sources: dict[str, Source] | None = None) -> Candidate:
        out = self.out
        c = out.get(sym)
        if c is None:
            plex = self.plex
            base = plex._base.get(sym) if plex._base_world is self.world else None
            if base is None:
                base = plex.base_features(sym, self.world)
            c = out[sym] = _new_candidate(Candidate)
            c.symbol = sym
            c.feats = f = set(base)
            f.update(feats)
            c.sources = dict(sources) if sources else {}
            return c
        c.feats.update(feats)
        if sources:
            c.sources.update(sources)
        return c

    def of_group(self, *groups: str, max_depth: int = 99) -> list[Source]:
        """The descendants' sources of these groups (a new list; the filtering is kept for this generator)."""
        memo = self.__dict__.setdefault("_group_memo", {})
        key = (groups, max_depth)
        out = memo.get(key)
        if out is None:
            out = memo[key] = [s for s in self.desc if s.symbol.group in groups and s.depth <= max_depth]
        return list(out)

    # -------------------------------------------------------------- entity features
    def object_features(self, sym: Symbol) -> list[str]:
        oid = sym.id
        wf = self.wf
        # The world's facts and the context's roles do not depend on the phrase: kept per context.
        first, d, o_ = self._ctx_info.object_part(wf, sym, oid)
        feats = list(first)
        is_cube = o_.type == "cube"
        if is_cube and self.ptype == "NP" and self.siblings:
            same_c = wf.cubes_of_colour(o_.color)
            for sib in self.siblings:  # "the green cube [on the left]" with the PP under the verb
                ssym = sib.symbol
                group = ssym.group
                if group in (RELATION, REGION) and not (
                        isinstance(ssym.get("ref"), Symbol) and ssym["ref"] == sym):
                    tag = "" if group == RELATION else "_region"
                    okc = wf.satisfies(oid, ssym, same_c)
                    feats.append(f"a:sib_{'sat' if okc else 'uns'}{tag}:{ssym.kind}")
        s0 = False
        for loc in self.local:  # mentioned earlier in this sentence: "pick up the blue one and hold it"
            if sym in self._walked(loc.symbol):
                feats.append("c:s0")
                s0 = True
                if loc.symbol.kind == "sense":
                    feats.append("c:s0_trigger")
                break
        if d is None and not s0:
            feats += self._ctx_info.other(self.world, sym, o_)
        if is_cube and not o_.arrives_at_ms:
            same_c = wf.cubes_of_colour(o_.color)
        else:
            same_c = None
        for s in self.desc:
            ssym = s.symbol
            if ssym == sym:
                feats.append(f"a:eq_d{min(s.depth, 2)}")
                feats.append(f"a:eq_{s.ptype}")
                continue
            group = ssym.group
            if group in (RELATION, REGION):
                ref = ssym.get("ref")
                if isinstance(ref, Symbol) and ref == sym:
                    feats.append(f"a:isref:{ssym.kind}")
                    continue
                if s.depth > 2:
                    continue
                ok = wf.satisfies(oid, ssym, wf.present_of_type(o_.type))
                feats.append(f"a:{'sat' if ok else 'uns'}:{ssym.kind}")
                if same_c is not None and len(same_c) > 1:
                    okc = wf.satisfies(oid, ssym, same_c)
                    feats.append(f"a:{'satc' if okc else 'unsc'}:{ssym.kind}")
            elif group == OBJECT and ssym.kind == "object" and s.depth <= 2:
                feats.append("a:other_obj_below")
        return feats

    def _walked(self, sym: Symbol) -> set[Symbol]:
        """``set(sym.walk())``, kept per symbol for this generator."""
        memo = self.__dict__.setdefault("_walk_memo", {})
        out = memo.get(sym)
        if out is None:
            out = memo[sym] = set(sym.walk())
        return out

    def set_features(self, sym: Symbol) -> list[str]:
        feats = []
        n = self.wf.set_size(sym)
        feats.append(f"set:n{min(n, 3)}")
        if sym.get("colour"):
            feats.append(f"oc={sym.get('colour')}")
            feats.append("set:colour")
        if sym.get("type"):
            feats.append(f"ot={sym.get('type')}")
        rel = sym.get("rel")
        if isinstance(rel, Symbol):
            feats.append(f"set:rel={rel.kind}")
            feats.append("set:rel_from_desc" if any(s.symbol == rel for s in self.desc) else "set:rel_free")
        exc = sym.get("except")
        if isinstance(exc, Symbol):
            feats.append("set:except")
            feats.append("set:exc_from_desc" if any(s.symbol == exc for s in self.desc) else "set:exc_free")
        d = self.recent.get(sym)
        if d is not None:
            feats.append(f"c:set_d{min(d, 3)}")
        for loc in self.local:
            if sym in self._walked(loc.symbol):
                feats.append("c:s0_set")
                if loc.symbol.kind == "sense":
                    feats.append("c:s0_trigger")
                break
        if any(s.symbol == sym for s in self.desc):
            feats.append("a:eq_set")
        for s in self.desc:
            if s.symbol.kind == "object" and s.depth <= 2 and not isinstance(exc, Symbol):
                feats.append("set:desc_obj_unused")
                break
        return feats

    # -------------------------------------------------------------- per phrase type
    def generate(self) -> list[Candidate]:
        """All candidates. Phrase types only gate what is cheap to leave out: spaCy's
        labels are often wrong on terse or misspelt commands, so the space is generous
        and the learned weights (phrase type x symbol group) do the choosing."""
        t = self.ptype
        self.lift()
        self.markers()
        if t in ("NP", "ADJP"):
            self.entities()
            self.relations(atoms_only=True)  # spaCy often makes "[the right] into ..." a noun phrase
        if t in ("PP", "ADJP", "ADVP"):
            self.relations()
            self.regions()
            if t != "ADJP":
                self.entities(only_desc=True)
        if t in ("PRT", "INTJ", "NEG"):
            self.relations(atoms_only=True)
        has_obj = any(x.symbol.group in (OBJECT, SET) for x in self.desc)
        has_reg = any(x.symbol.group == REGION for x in self.desc)
        if t in ("VP", "S", "SBAR") or self.is_root or (has_obj and has_reg):
            self.instructions()
        if t in ("VP", "S", "INTJ", "NP", "ADJP", "SBAR") or self.is_root:
            self.discourse()
        return list(self.out.values())

    def lift(self) -> None:
        """Every child grounding is a candidate of the parent (it may mean the same thing)."""
        for s in self.desc:
            if s.depth == 1 or (s.depth == 2 and s.symbol.group in (ACTION, TEMPORAL)):
                feats = [f"lift:{s.ptype}", f"lift:d{s.depth}", f"lift:{s.symbol.group}"]
                if s.symbol.kind == "object":
                    feats += self.object_features(s.symbol)
                elif s.symbol.group == SET:
                    feats += self.set_features(s.symbol)
                self.add(s.symbol, feats, {"lift": s})

    def entities(self, only_desc: bool = False) -> None:
        wf = self.wf
        adm = self.adm
        add = self.add
        objs = wf.object_symbols if not only_desc else \
            [s.symbol for s in self.of_group(OBJECT) if s.symbol.kind == "object"]
        for sym in objs:
            if adm is not None and not adm.allows_object(self.world, sym.id):
                continue
            add(sym, self.object_features(sym))
        if only_desc:
            return
        add(_TABLE_SYMBOL, ())
        for m, colour, feats in wf.missing_entries:
            if adm is not None and not adm.allows_colour(colour):
                continue
            add(m, feats)
        for a, feats in wf.arm_entries:
            add(a, feats + self._ctx_info.arm_part(a))
        rels = [s for s in self.of_group(RELATION, REGION, max_depth=2)]
        excs = [s for s in self.desc if s.symbol.group in (OBJECT, SET) and s.depth <= 2
                and s.symbol.kind not in ("table", "missing")]
        sib_rels = [x for x in self.siblings if x.symbol.group in (RELATION, REGION)]
        sib_objs = [x for x in self.siblings if x.symbol.group in (OBJECT, SET) and x.symbol.kind != "table"]
        for base, colour, rest, rest_feats in wf.set_bases:
            if adm is not None and not adm.allows_colour(colour):
                continue
            add(base, self.set_features(base))
            for x in sib_rels:  # "everything [on the right]" with the PP under the verb
                sym = wf.with_arg(base, "rel", x.symbol)
                add(sym, self.set_features(sym) + ["set:rel_sibling", f"set:sib_first={x.first}"])
            for x in sib_objs:  # "everything [except the blue block]"
                if x.symbol != base:
                    sym = wf.with_arg(base, "except_", x.symbol)
                    add(sym, self.set_features(sym) + ["set:exc_sibling", f"set:sib_first={x.first}"])
            for r in rels:
                sym = wf.with_arg(base, "rel", r.symbol)
                add(sym, self.set_features(sym), {"rel": r})
            for e in excs:
                if e.symbol == base:
                    continue
                sym = wf.with_arg(base, "except_", e.symbol)
                add(sym, self.set_features(sym), {"except": e})
            add(rest, rest_feats)
        for sym, d in self.recent.items():  # earlier groups: "them"
            if sym.group == SET and sym not in self.out:
                add(sym, self.set_features(sym))
        for loc in self.local:  # groups said earlier in this sentence ("if you see a red cube, ... it")
            for sub in loc.symbol.walk():
                if sub.group == SET and sub not in self.out:
                    add(sub, self.set_features(sub))

    def relations(self, atoms_only: bool = False) -> None:
        for r in _ATOM_SYMBOLS:
            self.add(r, ())
        if atoms_only:
            return
        for s in self.of_group(OBJECT):
            if s.symbol.kind not in ("object", "table"):
                continue
            for r in _REF_RELATIONS:
                if s.symbol.kind == "table":
                    continue
                if self.adm is not None and not self.adm.allows_kind(r):
                    continue
                sym = self.wf.ref_relation(r, s.symbol)
                self.add(sym, [f"r:ref_d{min(s.depth, 2)}", f"r:ref_{self.world.get(s.symbol.id).type}"],
                         {"ref": s})

    def regions(self) -> None:
        wf = self.wf
        self.add(wf.region("on", TABLE), ["r:table"])
        for s in self.of_group(OBJECT):
            sym = s.symbol
            if sym.kind == "table":
                self.add(wf.region("on", TABLE), [f"r:ref_d{min(s.depth, 2)}", "r:ref_table"], {"ref": s})
                continue
            if sym.kind != "object":
                continue
            o = self.world.get(sym.id)
            kind = "in" if o.is_bin else "on"
            self.add(wf.region(kind, o.id), [f"r:ref_d{min(s.depth, 2)}", f"r:ref_{o.type}"], {"ref": s})
        for s in self.of_group(ARM):
            self.add(s.symbol, [f"arm={s.symbol.get('arm')}", "a:arm_desc"], {"lift": s})

    def markers(self) -> None:
        kinds = {x.symbol.kind for x in self.desc}
        for m, sym in zip(_MARKERS, _MARKER_SYMBOLS):
            self.add(sym, ["marker:desc"] if m in kinds else ())

    def discourse(self) -> None:
        self.add(_CANCEL_SYMBOL, ["ctx:has_instr" if self.ctx.instructions else "ctx:no_instr"])
        if not self.ctx.instructions:
            return
        objs = [s for s in self.desc if s.symbol.group in (OBJECT, SET) and s.symbol.kind not in ("table",)]
        regs = self.of_group(REGION)
        for o in objs:  # "I meant the right bin": a destination named by its object alone
            if o.symbol.kind == "object" and self.world.get(o.symbol.id).is_bin:
                regs.append(Source(self.wf.region("in", o.symbol.id), o.phrase, o.depth, o.ptype, "implicit", o.span))
        arms = self.of_group(ARM)
        opts_o = [None] + objs[:3]
        opts_r = [None] + regs[:3]
        opts_a = [None] + arms[:2]
        for o, r, a in itertools.product(opts_o, opts_r, opts_a):
            if o is None and r is None and a is None:
                continue
            sym = self.wf.action("correct", o.symbol if o else None, r.symbol if r else None,
                                 a.symbol.get("arm") if a else None)
            feats = ["cor:obj" if o else ("cor:omit_obj" if len(opts_o) > 1 else "cor:no_obj"),
                     "cor:reg" if r else ("cor:omit_reg" if len(opts_r) > 1 else "cor:no_reg"),
                     "cor:arm" if a else ("cor:omit_arm" if len(opts_a) > 1 else "cor:no_arm")]
            if o is not None and o.symbol.kind == "object" and self.last_object is not None \
                    and o.symbol in set(self.last_object.walk()):
                feats.append("cor:same_obj")
            if r is not None and self.last_region is not None and r.symbol == self.last_region:
                feats.append("cor:same_reg")
            if o is not None and r is not None:
                feats += self._inner_feats(self.wf.action("place", o.symbol, r.symbol,
                                                          a.symbol.get("arm") if a else None))
            self.add(sym, feats, {k: v for k, v in (("object", o), ("region", r), ("arm", a)) if v})

    # -------------------------------------------------------------- instructions
    def actions(self) -> list[Candidate]:
        objs = self._movable[:6] or self._own_objects[:]
        if not objs and self.last_object is not None:
            objs = [Source(self.last_object, "ctx", 9, "CTX", "ctx", (-1, -1))]
        objs += self.reattached(objs)
        regs = self.of_group(REGION)[:4]
        regs += self.alternative_regions(regs, objs)
        regs += self.bare_bins(regs)
        if not any(r.symbol.kind == "on" and r.symbol["ref"].kind == "table" for r in regs):
            regs.append(Source(self.wf.region("on", TABLE), "implicit", 9, "IMPLICIT", "implicit", (-1, -1)))
        arms = [s for s in self.of_group(ARM)][:2]
        made: list[Candidate] = []
        wf = self.wf
        #: Instructions composed from what the phrases were grounded to, not from another reading: an
        #: alternative reading of the same instruction adds no evidence ("put the green one on the left in the
        #: left bin, and the green one on the right in the right bin" re-reads the first green cube as the
        #: second, disagreeing with "on the left", while the second conjunct names it directly).
        direct: set[Symbol] = set()
        for kind in _ACTIONS:
            if self.adm is not None and not self.adm.allows_kind(kind):
                continue
            for o in objs:
                arm_opts = [None] + arms
                reg_opts: list[Source | None] = [None]
                if kind == "place":
                    reg_opts = list(regs)
                elif kind == "stack":
                    reg_opts = [None] + [r for r in regs if r.symbol.kind == "on"]
                for r, a in itertools.product(reg_opts, arm_opts):
                    if kind == "place" and r is None:
                        continue
                    if r is not None and isinstance(r.symbol.get("ref"), Symbol) and r.symbol["ref"] == o.symbol:
                        continue
                    sym = wf.action(kind, o.symbol, r.symbol if r else None, a.symbol.get("arm") if a else None)
                    if o.alt or (r is not None and r.alt):
                        if sym in direct:
                            continue
                    else:
                        direct.add(sym)
                    made.append(self.add(sym, self.action_features(kind, o, r, a, objs, regs, arms),
                                         {k: v for k, v in (("object", o), ("region", r), ("arm", a)) if v}))
        return made

    def reattached(self, objs: Sequence[Source]) -> list[Source]:
        """Other readings of the objects, for relations spaCy attached to the verb.

        "put the red block on the right in the right bin" often parses with "on the
        right" under the verb, so the noun phrase alone cannot tell the red blocks
        apart. The verb therefore also offers the other cubes of the same colour and
        type as the object it was given, and a set re-read with the relation
        (``all(type=cube, rel=right)``). Every object's agreement with the relations
        next to the verb is a feature (:meth:`action_features`), so the weights choose.
        """
        rels = [r for r in self.desc if r.symbol.group in (RELATION, REGION) and r.depth <= 2]
        relations = [r for r in rels if r.symbol.group == RELATION]
        out = []
        for o in objs:
            if o.depth > 1:
                continue
            if o.symbol.group == SET and o.symbol.kind == "all" and o.symbol.get("rel") is None:
                for r in rels:
                    out.append(replace(o, symbol=o.symbol.replace(rel=r.symbol), alt=True))
            elif o.symbol.kind == "object" and relations:
                me = self.world.get(o.symbol.id)
                for c in self.wf.cube_objs:
                    if c.id != me.id and c.color == me.color:
                        out.append(replace(o, symbol=Symbol.obj(c.id), alt=True))
        return out

    def agreement(self, role: str, cube: str, span: tuple[int, int], before: tuple[int, int] | None) -> list[str]:
        """Whether ``cube`` satisfies the relations said after its phrase (and before ``before``, the next
        argument's phrase): "the red block [in front] on the red block [at the back]". Kept per arguments
        (the sources do not change during generation) and shared: callers must not modify it."""
        memo = self.__dict__.setdefault("_agreement_memo", {})
        key = (role, cube, span, before)
        out = memo.get(key)
        if out is None:
            out = memo[key] = self._agreement(role, cube, span, before)
        return out

    def _agreement(self, role: str, cube: str, span: tuple[int, int], before: tuple[int, int] | None) -> list[str]:
        me = self.world.get(cube)
        same_c = self.wf.cubes_of_colour(me.color)
        out = []
        for x in self.desc:
            if x.depth > 2 or x.symbol.group not in (RELATION, REGION) or x.span[0] < span[1] - 1:
                continue
            if before is not None and x.span[0] >= before[0]:
                continue
            if x.symbol.group == REGION and x.span == span:
                continue
            ok = satisfies(self.world, cube, x.symbol, same_c)
            tag = "" if x.symbol.group == RELATION else "_region"
            out.append(f"act:{role}_{'sat' if ok else 'uns'}{tag}:{x.symbol.kind}")
        return out

    def bare_bins(self, regs: Sequence[Source]) -> list[Source]:
        """A bin named with no preposition ("blue ones on the left, left bin", "whatever is red, left bin"):
        terse commands drop the "in", so the bin's noun phrase is also offered as the destination ``in(bin)``
        (``act:r_bare``) when no region under the phrase is that already."""
        if not self.is_root:
            return []
        have = {r.symbol for r in regs}
        out = []
        for s in self.desc:
            if s.symbol.kind != "object" or s.ptype != "NP" or s.depth > 2 or "PP" in s.path \
                    or not self.world.get(s.symbol.id).is_bin:
                continue
            reg = self.wf.region("in", s.symbol.id)
            if reg not in have:
                have.add(reg)
                out.append(replace(s, symbol=reg, phrase="bare"))
        return out

    def alternative_regions(self, regs: Sequence[Source], objs: Sequence[Source] = ()) -> list[Source]:
        """Regions on other cubes of the same colour as a region's cube: for relations said after it, and
        for a region on the very cube to be moved ("put the front red cube on the other red one", with both
        noun phrases read as the front one), which can only mean another cube."""
        relations = any(x.symbol.group == RELATION for x in self.desc)
        moved = {o.symbol for o in objs if o.symbol.kind == "object"}
        if not relations and not moved:
            return []
        out = []
        for r in regs:
            ref = r.symbol.get("ref")
            if r.symbol.kind != "on" or not isinstance(ref, Symbol) or ref.kind != "object":
                continue
            if not relations and ref not in moved:
                continue
            me = self.world.get(ref.id)
            for c in self.wf.cube_objs:
                if c.id != me.id and c.color == me.color:
                    out.append(replace(r, symbol=self.wf.region("on", c.id), alt=True))
        return out

    def action_features(self, kind, o: Source, r: Source | None, a: Source | None, objs, regs, arms) -> list[str]:
        """The composition evidence of ``kind(object=o, region=r, arm=a)``. What does not depend on the kind and
        the arm is kept per (o, r) for this generator (``actions`` asks for every kind and arm)."""
        memo = self.__dict__.setdefault("_action_memo", {})
        key = (id(o), id(r), id(objs), id(regs))
        hit = memo.get(key)
        if hit is None or hit[0] is not o or hit[1] is not r or hit[2] is not objs or hit[3] is not regs:
            hit = memo[key] = (o, r, objs, regs) + self._action_or(o, r, objs, regs)
        f = list(hit[4])
        f.append(f"act:{kind}:o_{hit[5]}")
        r_kind = hit[6]
        if r_kind is not None:
            f.append(f"act:{kind}:r_{r_kind}")
            if hit[7]:
                f.append(f"act:{kind}:r_bin")
        elif hit[7]:
            f.append(f"act:{kind}:r_unused")
        if a is not None:
            f.append(f"act:arm_d{min(a.depth, 3)}")
            f.append(f"act:{kind}:arm")
        elif arms:
            f.append("act:arm_unused")
        return f

    def _action_or(self, o: Source, r: Source | None, objs, regs) -> tuple:
        """For :meth:`action_features`: the features of (o, r) that do not depend on the kind and the arm, the
        object's group, the region's kind (None without a region) and whether the kind-specific ``r_bin``
        (with a region) or ``r_unused`` (without) feature holds."""
        world = self.world
        osym = o.symbol
        f = list(self._action_o(o, objs))
        if osym.kind == "object" and osym.id in world and world.get(osym.id).is_cube:
            f += self.agreement("o", osym.id, o.span, r.span if r is not None and r.phrase != "implicit" else None)
        if r is not None and r.phrase != "implicit":
            ref = r.symbol.get("ref")
            if isinstance(ref, Symbol) and ref.kind == "object" and world.get(ref.id).is_cube:
                f += self.agreement("r", ref.id, r.span, None)
            if r.alt:
                f.append("act:r_alt")
            if r.phrase == "bare":
                f.append("act:r_bare")
        if r is None:
            return tuple(f), osym.group, None, any(x.phrase != "implicit" for x in regs)
        ref = r.symbol.get("ref")
        f += [f"act:r_{r.symbol.kind}", f"act:r_d{min(r.depth, 2)}"]
        if self.wf.already_there(osym, r.symbol):
            f.append("act:r_holds")  # the object is there already
        r_bin = ref is not None and ref.kind == "object" and world.get(ref.id).is_bin
        if r.phrase == "implicit":
            f.append("act:r_implicit_table")
            return tuple(f), osym.group, r.symbol.kind, r_bin
        if r.first:
            f.append(f"act:r_first={r.first}")
        if r.path:
            f.append(f"act:r_path={r.path}")
        if o.span[0] <= r.span[0] and r.span[1] <= o.span[1] and o.phrase not in ("own", "ctx"):
            f.append("act:r_inside_o")  # "the cube in the left bin": a description, not a destination
        if o.span[1] <= r.span[0]:
            f.append("act:o_before_r")
            between = [x for x in objs if x is not o and o.span[1] <= x.span[0] and x.span[1] <= r.span[0]
                       and x.symbol.kind != "table"]
            if not between:
                f.append("act:o_adjacent_r")
        else:
            f.append("act:o_after_r")
        closer = [x for x in objs if x is not o and x.span[1] <= r.span[0] and x.span[0] > o.span[1]]
        if closer:
            f.append("act:other_obj_closer_to_r")
        return tuple(f), osym.group, r.symbol.kind, r_bin

    def _action_o(self, o: Source, objs) -> tuple[str, ...]:
        """For :meth:`action_features`: the object's features, whatever the kind, region and arm (kept per
        object for this generator)."""
        memo = self.__dict__.setdefault("_action_o_memo", {})
        key = (id(o), id(objs))
        hit = memo.get(key)
        if hit is not None and hit[0] is o and hit[1] is objs:
            return hit[2]
        osym = o.symbol
        f = [f"act:o_{osym.group}", f"act:o_d{min(o.depth, 2)}", f"act:o_{o.ptype}", f"act:o_dep_{o.dep}"]
        if o.path:
            f.append(f"act:o_path={o.path}")
        if o.pronoun:
            f.append("act:o_pronoun")
        if self._pronoun_below and not o.pronoun:
            f.append("act:antecedent_for_pronoun")  # the object comes from elsewhere while "it" stands here
        if o.phrase == "own" and osym.kind == "object":
            f += [f"own:{x}" for x in self.wf.object_feats[osym.id] if x.startswith(("oc=", "ot="))]
            f += [f"own:{x}" for prop in (f"oc={self.world.get(osym.id).color}",)
                  for x in self.plex.features(prop)]
        elif o.phrase == "own":
            f += [f"own:{x}" for prop in lexical_properties(osym) for x in self.plex.features(prop)]
        if o.alt:
            f.append("act:o_alt")
        if osym in self._relation_refs:
            f.append("act:o_is_relref")
        if osym.kind == "object" and osym.id in self.world:
            f += self.wf.act_object_feats[osym.id]
        if osym.group == SET:
            used_rel = osym.get("rel")
            for x in self.desc:  # a relation said next to the verb but not used by this reading
                if x.depth == 1 and x.symbol.group == RELATION and x.symbol != used_rel:
                    f.append("act:set_rel_unused")
                    break
        if len(objs) > 1:
            f.append("act:several_objs")
        if o.phrase == "ctx":
            f.append("act:o_ctx")
        out = tuple(f)
        memo[key] = (o, objs, out)
        return out

    @cached_property
    def _pronoun_below(self) -> bool:
        """A pronoun child grounded to an object or set ("it", "them")."""
        return any(x.pronoun and x.depth == 1 and x.symbol.group in (OBJECT, SET) for x in self.desc)

    @cached_property
    def _relation_refs(self) -> set[Symbol]:
        """The reference objects of the relations below."""
        return {x.symbol["ref"] for x in self.desc
                if x.symbol.group == RELATION and isinstance(x.symbol.get("ref"), Symbol)}

    @cached_property
    def _own_objects(self) -> list[Source]:
        """Objects a root's own words describe, when no phrase under it names one: a verbless command
        ("red in left bin") offers every cube and set; a verb whose subject spaCy left among its own words
        ("that other blue one stays put") offers the cubes and sets of the colours those words name
        exactly (by the learned lexicon), or every cube and set for a type word alone ("the cubes")."""
        if not self.is_root or self._movable:
            return []
        colours = list(self.world.colours)
        if self.ptype == "VP":
            named = [c for c in colours if self.plex.names(f"oc={c}")]
            if not named and not self.plex.names("ot=cube"):
                return []
            colours = named or colours
        own = [Symbol.obj(c.id) for c in self.wf.cube_objs if c.color in colours]
        own += [Symbol.make("all", colour=c) for c in colours] + [Symbol.make("all", type="cube")]
        return [Source(o, "own", 0, self.ptype, "own", self.span) for o in own
                if self.adm is None or o.kind != "object" or self.adm.allows_object(self.world, o.id)]

    @cached_property
    def _movable(self) -> list[Source]:
        """The sources that are things an arm can move: cubes and sets of cubes (not the table or a bin)."""
        world = self.world
        return [s for s in self.desc if s.symbol.group in (OBJECT, SET) and s.symbol.kind != "table"
                and (s.symbol.kind != "object" or world.get(s.symbol.id).is_cube)]

    def same_as_before(self) -> list[Candidate]:
        """"Do the same for the blue ones", "same for blue cubes, but the right bin", "keep doing that for
        the others": the previous sentence's instructions with this sentence's objects and regions in
        their places, wrapped as they were. Returns the bare actions (to be ranked and wrapped anew)."""
        if not self.is_root:
            return []
        last = self.ctx.last_goal_sentence()
        prev = [ins.symbol for ins in self.ctx.instructions if ins.sentence == last][-2:]
        if not prev:
            return []
        objs = [x for x in self._movable if x.depth <= 2][:3]
        regs = self.of_group(REGION, max_depth=3)[:2]
        bare: list[Candidate] = []
        for sym in prev:
            inner = innermost_action(sym)
            if inner is None or inner.group != ACTION or sym.kind == "sequence":
                continue
            for o, r in [(o, None) for o in objs] + [(None, r) for r in regs] + list(itertools.product(objs, regs)):
                if r is not None and inner.kind not in ("place", "stack"):
                    continue
                obj = o.symbol if o is not None else inner.get("object")
                reg = r.symbol if r is not None else inner.get("region")
                if isinstance(reg, Symbol) and isinstance(reg.get("ref"), Symbol) and reg["ref"] == obj:
                    continue
                action = Symbol.make(inner.kind, object=obj, region=reg, arm=inner.get("arm"))
                if action == inner:
                    continue
                feats = ["same:prev", f"same:{inner.kind}", "same:obj" if o is not None else "same:keep_obj",
                         "same:reg" if r is not None else "same:keep_reg"]
                # a "never let go of it" pattern (no destination) makes the same rule for another cube only
                pattern = inner.kind == "place" and reg is None
                if not pattern:
                    bare.append(self.add(action, feats + ["same:bare"] if sym is not inner else feats))
                if sym is not inner and (not pattern or sym.kind == "never"):
                    self.add(_rewrapped(sym, action), feats + [f"same:wrap={sym.kind}"])
        return bare

    def instructions(self) -> None:
        made = self.actions()
        made += [c for c in self.same_as_before() if c not in made]
        lifted = [s for s in self.desc if s.symbol.kind in ("pick", "place", "stack", "unstack", "sort",
                                                             "sequence", "never", "whenever", "repeat", "until")]
        states = [s for s in self.desc if s.symbol.kind == "state"]
        senses = [s for s in self.desc if s.symbol.kind == "sense"]
        # The best own actions (per kind) are wrapped and sequenced; the model scores all of them.
        if self.rank is not None and made:
            scores = self.rank(made)
            ranked = [c for _, _, c in sorted(zip(-np.asarray(scores), range(len(made)), made))]
        else:
            ranked = sorted(made, key=lambda c: (-_support(c), str(c.symbol)))
        by_kind: dict[str, list[Candidate]] = {}
        for c in ranked:
            by_kind.setdefault(c.symbol.kind, []).append(c)
        own = [c for cs in by_kind.values() for c in cs[:3]][:2 * TOP_ACTIONS]
        own += [c for c in made if c.symbol in self.keep and c not in own]
        inner = [(c.symbol, "own") for c in own] + [(s.symbol, "lift") for s in lifted if s.symbol.group == ACTION]
        # A wrapper's candidate carries its inner action's evidence too, so "never pick up the blue cube"
        # and "pick up the blue cube" differ only by what the wrapper adds (the NEG, the trigger).
        for sym, how in inner:
            base = self._inner_feats(sym)
            arrival = self.wf.arrival(sym)
            mentioned = set(sym.walk()) if senses else ()
            for w in ("whenever", "repeat"):
                if self.adm is not None and not self.adm.allows_kind(w):
                    continue
                feats = [f"wrap:{w}", f"wrap:{how}", f"wrap:{w}:{sym.kind}"]
                if senses:
                    feats.append(f"wrap:{w}_sense")
                    if any(s.symbol.get("object") == sym.get("object") for s in senses):
                        feats.append("wrap:sense_same_obj")
                    elif any(s.symbol.get("object") in mentioned for s in senses):
                        feats.append("wrap:sense_in_action")  # "once the yellow one is in, put the green on it"
                if arrival is not None:
                    feats.append(f"wrap:{w}_arriving_{arrival}")
                self.add(self.wf.wrapped(w, sym), base + feats)
            for st in states:
                self.add(self.wf.symbol("until", (("rule", sym), ("state", st.symbol))),
                         base + ["until:plain", f"until:{how}"])
        for pattern, feats, never in self._never_patterns():
            base = self._inner_feats(pattern)
            self.add(never, base + feats)
            for st in states:
                self.add(self.wf.symbol("until", (("rule", never), ("state", st.symbol))),
                         base + ["until:never"] + feats)
        # sequences between own actions and lifted instructions (conjoined VPs, before/after clauses)
        firsts = [(c.symbol, "own", None) for c in own] + [(s.symbol, "lift", s) for s in lifted]
        for (x, hx, sx), (y, hy, sy) in itertools.permutations(firsts, 2):
            if x == y or (hx == "own" and hy == "own"):
                continue
            feats = [f"seq:{hx}_{hy}"]
            if sx is not None and sy is not None:
                feats.append("seq:text_order" if sx.span[0] < sy.span[0] else "seq:text_reversed")
            elif sy is not None:
                feats.append(f"seq:then_{sy.ptype}")
            elif sx is not None:
                feats.append(f"seq:first_{sx.ptype}")
            if _first_arg(x, "object") is not None and _first_arg(x, "object") == _first_arg(y, "object"):
                feats.append("seq:same_obj")
            base = sorted(set(self._inner_feats(x)) | set(self._inner_feats(y)))
            self.add(self.wf.symbol("sequence", (("first", x), ("then", y))), base + feats)
        self._split_sequences(ranked)
        self._towers()
        # triggers and states for subordinate clauses
        for s in self.desc:
            if s.symbol.group in (OBJECT, SET) and s.symbol.kind not in ("table",) and s.depth <= 2:
                if s.symbol.kind == "object" and not self.world.get(s.symbol.id).is_cube:
                    continue
                self.add(self.wf.symbol("sense", (("object", s.symbol),)),
                         [f"sense:{s.symbol.group}", f"sense:d{s.depth}"])
                for r in self.of_group(REGION, max_depth=3):
                    self.add(self.wf.symbol("state", (("object", s.symbol), ("region", r.symbol))),
                             ["state:o_before_r" if s.span[1] <= r.span[0] else "state:o_after_r"])

    def _split_sequences(self, ranked: Sequence[Candidate]) -> None:
        """"Put the front blue cube in the blue bin, then the one behind it": an ordering word inside the
        phrase, with no verb after it, splits the phrase's own actions into a first (its object said before
        the word) and a then (its object named after it, not by a pronoun). Both come from the same verb, so
        the best few of each side are paired (``seq:split``) rather than every pair of own actions."""
        marks = [s for s in self.desc if s.symbol.kind == "then" and s.depth <= 3]
        if not marks or not ranked:
            return
        at = marks[0].span[0]
        # by where each object's phrase starts: a noun phrase spans its modifiers, and spaCy sometimes puts the
        # "then" and all that follows inside the first object's phrase, or at the start of the second's
        before = {s.symbol for s in self._movable if s.span[0] < at}
        after = {s.symbol for s in self._movable if s.span[0] >= at and not s.pronoun} - before
        if not before or not after:
            return

        def side(objs: set[Symbol]) -> list[Candidate]:
            return [c for c in ranked if c.symbol.kind in ("place", "pick", "stack")
                    and c.symbol.get("object") in objs][:3]
        for x in side(before):
            for y in side(after):
                feats = ["seq:split"] + sorted(set(self._inner_feats(x.symbol)) | set(self._inner_feats(y.symbol)))
                if x.symbol.get("region") is not None and x.symbol.get("region") == y.symbol.get("region"):
                    feats.append("seq:split_same_reg")
                self.add(self.wf.symbol("sequence", (("first", x.symbol), ("then", y.symbol))), feats)

    def _towers(self) -> None:
        """"Build a tower: blue at the bottom, then green, then red on top": cubes named one after another,
        with where each goes in the pile ("at the bottom", read as on the table, "on top"), are one
        sequence of placements, each cube on the one before, the bottom one on the table. The cube said to
        be at the bottom goes first and the one said to be on top last; the others keep the order said."""
        cubes: list[Source] = []
        for s in sorted(self._movable, key=lambda x: x.span[0]):
            if s.symbol.kind == "object" and not s.pronoun and s.depth <= 6 and \
                    all(c.symbol != s.symbol for c in cubes):
                cubes.append(s)
        if not 2 <= len(cubes) <= 4:
            return
        cues: list[str | None] = []
        for k, c in enumerate(cubes):
            end = cubes[k + 1].span[0] if k + 1 < len(cubes) else self.span[1] + 1
            said = [x.symbol for x in self.desc if c.span[0] < x.span[0] < end]
            if any(x.kind == "bottom" or (x.kind == "on" and x["ref"].kind == TABLE) for x in said):
                cues.append("bottom")
            elif any(x.kind == "top" or (x.kind == "on" and k > 0 and x["ref"] == cubes[k - 1].symbol)
                     for x in said):
                cues.append("top")
            else:
                cues.append(None)
        if cues.count("bottom") > 1 or cues.count("top") > 1 or not any(cues):
            return
        order = ([c for c, q in zip(cubes, cues) if q == "bottom"] + [c for c, q in zip(cubes, cues) if q is None]
                 + [c for c, q in zip(cubes, cues) if q == "top"])
        wf = self.wf
        steps = [wf.action("place", order[0].symbol, wf.region("on", TABLE), None)]
        steps += [wf.action("place", c.symbol, wf.region("on", below.symbol.id), None)
                  for below, c in zip(order, order[1:])]
        chain = steps[-1]
        for step in reversed(steps[:-1]):
            chain = wf.symbol("sequence", (("first", step), ("then", chain)))
        feats = [f"tower:n{min(len(order), 3)}", *(f"tower:{q}" for q in sorted(set(filter(None, cues))))]
        feats.append("tower:said_order" if order == cubes else "tower:reordered")
        self.add(chain, feats)

    def _inner_feats(self, sym: Symbol) -> list[str]:
        """The composition evidence of an action candidate (its act:* features), if it was composed here."""
        c = self.out.get(sym)
        if c is None:
            return []
        # Kept while the candidate's features are unchanged (they only ever grow: same size, same set).
        memo = self.__dict__.setdefault("_inner_memo", {})
        feats = c.feats
        hit = memo.get(sym)
        if hit is not None and hit[0] is feats and hit[1] == len(feats):
            return list(hit[2])
        out = [f for f in feats if f.startswith("act:")]
        memo[sym] = (feats, len(feats), tuple(out))
        return out

    def never_patterns(self) -> list[tuple[Symbol, list[str]]]:
        """Safety patterns from the phrase's parts: never pick X, never put X (in R), never use an arm."""
        return [(p, list(f)) for p, f, _ in self._never_patterns()]

    def _never_patterns(self) -> list[tuple[Symbol, list[str], Symbol]]:
        """The safety patterns with their ``never`` symbols, from :meth:`WorldFeatures.never_patterns` (shared:
        callers must not modify them)."""
        world = self.world
        objs = tuple(s.symbol for s in (self._movable or self._own_objects)[:4])
        regs = [s.symbol for s in self.of_group(REGION)[:3]]
        for s in self.desc:  # "the right bin stays empty": the bin named alone
            if s.symbol.kind == "object" and world.get(s.symbol.id).is_bin:
                regs.append(self.wf.region("in", s.symbol.id))
        arms = tuple(a.symbol for a in self.of_group(ARM))
        return self.wf.never_patterns(objs, tuple(regs), arms)


def _never_patterns(objs: Sequence[Symbol], regs: Sequence[Symbol], arms: Sequence[Symbol],
                    wf: WorldFeatures) -> list[tuple[Symbol, list[str]]]:
    """:meth:`Generator.never_patterns` from the symbols of the phrase's objects, regions and arms (the actions
    made by ``wf.action``: ``Symbol.make(kind, object=o, region=r, arm=a)``, kept)."""
    out: list[tuple[Symbol, list[str]]] = []
    action = wf.action
    for o in objs:
        out.append((action("pick", o, None, None), ["nev:pick", f"nev:o_{o.group}"]))
        out.append((action("place", o, None, None), ["nev:place_o", f"nev:o_{o.group}"]))
        for r in regs:
            if isinstance(r.get("ref"), Symbol) and r["ref"] == o:
                continue
            out.append((action("place", o, r, None), ["nev:place_or", f"nev:r_{r.kind}", f"nev:o_{o.group}"]))
        out.append((action("place", o, wf.region("on", TABLE), None), ["nev:place_table"]))
    for r in regs:
        out.append((action("place", None, r, None), ["nev:place_r", f"nev:r_{r.kind}"]))
    for a in arms:
        out.append((a, ["nev:arm"]))
        other = "right" if a.get("arm") == "left" else "left"
        out.append((arm_sym(other), ["nev:other_arm"]))  # "use only your left hand"
        for o in objs:  # "don't touch the blue ones with your left hand"
            out.append((action("pick", o, None, a.get("arm")), ["nev:pick_arm"]))
    return out


def _support(c: Candidate) -> int:
    good = ("act:o_adjacent_r", "act:o_before_r", "act:o_d1", "act:r_d1", "act:arm_d1", "lx:exact:k")
    bad = ("act:arm_unused", "act:other_obj_closer_to_r", "act:o_ctx")
    return sum(1 for f in c.feats if f in good) - sum(1 for f in c.feats if f in bad) - \
        sum(1 for f in c.feats if f.endswith(":r_unused"))


def _actions_in(sym: Symbol) -> list[Symbol]:
    """The action symbols inside an instruction (both steps of a sequence, the rule of a wrapper)."""
    if sym.group == ACTION:
        return [sym]
    out = []
    for _, v in sym.args:
        if isinstance(v, Symbol) and (v.group == ACTION or v.kind in ("sequence", "never", "whenever", "repeat",
                                                                      "until")):
            out += _actions_in(v)
    return out


def _first_arg(sym: Symbol | None, name: str) -> Symbol | None:
    if sym is None:
        return None
    if sym.kind == "sequence":
        return _first_arg(sym.get("then"), name)
    if sym.kind in ("never", "whenever", "repeat", "until"):
        return _first_arg(sym.get("rule"), name)
    v = sym.get(name)
    return v if isinstance(v, Symbol) else None


def _rewrapped(sym: Symbol, action: Symbol) -> Symbol:
    """``sym`` (an action, or wrappers around one) with its innermost action replaced by ``action``."""
    if sym.group == ACTION:
        return action
    rule = sym.get("rule")
    if isinstance(rule, Symbol):
        return sym.replace(rule=_rewrapped(rule, action))
    return sym


# --------------------------------------------------------------------------- HDCG pruning
@dataclass(frozen=True)
class Admissible:
    """What the first (rule-symbol) pass admits for a phrase: colours, types, kinds.

    ``None`` for a family means no restriction (the first pass was not confident).
    """

    colours: frozenset[str] | None = None
    types: frozenset[str] | None = None
    kinds: frozenset[str] | None = None
    #: The first pass's probability that the subtree holds an instruction (its most likely instruction kind).
    instruction: float | None = None

    def allows_colour(self, colour: str | None) -> bool:
        return self.colours is None or colour is None or colour in self.colours

    def allows_kind(self, kind: str) -> bool:
        return self.kinds is None or kind in self.kinds

    def allows_object(self, world: World, oid: str) -> bool:
        o = world.get(oid)
        if self.types is not None and o.type not in self.types:
            return False
        return self.colours is None or o.color is None or o.color in self.colours


#: Rule symbols of the first HDCG pass: properties that words express directly.
RULE_FAMILIES = {
    "colour": tuple(f"oc={c}" for c in COLOURS),
    "type": ("ot=cube", "ot=bin"),
    "kind": tuple(f"k={k}" for k in _ACTIONS + _WRAPPERS + ("until", "sequence", "correct", "cancel")
                  + _REF_RELATIONS),
}
#: Kinds that make a sentence root say something to do: the first pass's belief in them tells the
#: root's cardinality factor how likely "nothing to do" is.
INSTRUCTION_KINDS = frozenset(f"k={k}" for k in _ACTIONS + _WRAPPERS + ("until", "sequence", "correct", "cancel"))


def rule_symbols(sym: Symbol, world: World) -> set[str]:
    """The rule symbols a (gold) grounding uses: its colours, types and kinds, nested ones included."""
    out = set()
    for sub in sym.walk():
        out.add(f"k={sub.kind}")
        if sub.kind == "object" and sub.id in world:
            o = world.get(sub.id)
            out.add(f"ot={o.type}")
            if o.color:
                out.add(f"oc={o.color}")
        for key in ("colour", "type"):
            v = sub.get(key)
            if isinstance(v, str):
                out.add(f"{'oc' if key == 'colour' else 'ot'}={v}")
    return out
