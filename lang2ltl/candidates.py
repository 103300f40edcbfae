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

from .discourse import Context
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


@dataclass
class Candidate:
    symbol: Symbol
    feats: set[str] = field(default_factory=set)
    sources: dict[str, Source] = field(default_factory=dict)


# --------------------------------------------------------------------------- world facts
class WorldFeatures:
    """Per-world cache: symbol space and static spatial features of every object."""

    def __init__(self, world: World):
        self.world = world
        self.space = SymbolSpace(world)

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
            n = self._set_sizes[sym] = len([c for c in self.present_cubes if _set_member(self.world, c, sym)])
        return n

    @cached_property
    def _set_sizes(self) -> dict[Symbol, int]:
        return {}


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


class PhraseLexicon:
    """For one phrase: which learned properties its words match, and how (cached per word)."""

    def __init__(self, words: Sequence[str], anchors: dict[str, frozenset[str]], lexicon: Lexicon | None,
                 cache: dict):
        self.words = [w for w in words if w.isalpha()]
        #: The words as one string (its hash is cached), never equal to a single word of the relation cache.
        self.key = "\x00" + "\x1f".join(self.words)
        self._memo: dict[str, list[str]] = {}
        self._base: dict[Symbol, frozenset[str]] = {}
        self._base_world: World | None = None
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

    def base_features(self, sym: Symbol, world: World) -> frozenset[str]:
        """A new candidate's own features: its kind and group and the learned-lexicon features of its
        properties (an object's type and colour from ``world``). Kept per symbol for this phrase (the
        candidates of every child combination share most symbols) and shared: callers must not modify it."""
        if world is not self._base_world:
            self._base, self._base_world = {}, world
        out = self._base.get(sym)
        if out is None:
            feats = {f"k={sym.kind}", f"g={sym.group}"}
            props = lexical_properties(sym)
            if sym.kind == "object" and sym.id in world:
                o = world.get(sym.id)
                props = props + [f"ot={o.type}"] + ([f"oc={o.color}"] if o.color else [])
            for prop in props:
                feats.update(self.features(prop))
            out = self._base[sym] = frozenset(feats)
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
        self.recent = {}
        for d, s in ctx.recent_entities():
            for sub in s.walk():
                if sub not in self.recent or d < self.recent[sub]:
                    self.recent[sub] = d
        #: Entities named in any phrase of the last sentences, by distance: "the same bin", "that one".
        self.named: dict[Symbol, int] = {}
        for d, s in ctx.recent_named():
            if s not in self.named or d < self.named[s]:
                self.named[s] = d
        last = ctx.instructions[-1].symbol if ctx.instructions else None
        self.last_object = _first_arg(last, "object") if last is not None else None
        self.last_region = _first_arg(last, "region") if last is not None else None
        self.last_kind = _innermost_action(last).kind if last is not None and _innermost_action(last) else None
        # Roles in the most recent sentence that carried instructions: what "it" and "that bin" pick up.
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

    # -------------------------------------------------------------- bookkeeping
    def add(self, sym: Symbol, feats: Iterable[str], sources: dict[str, Source] | None = None) -> Candidate:
        c = self.out.get(sym)
        if c is None:
            c = self.out[sym] = Candidate(sym, set(self.plex.base_features(sym, self.world)))
        c.feats.update(feats)
        if sources:
            c.sources.update(sources)
        return c

    def of_group(self, *groups: str, max_depth: int = 99) -> list[Source]:
        return [s for s in self.desc if s.symbol.group in groups and s.depth <= max_depth]

    # -------------------------------------------------------------- entity features
    def object_features(self, sym: Symbol) -> list[str]:
        oid = sym.id
        feats = list(self.wf.object_feats.get(oid, ()))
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
        elif any(s.group == SET and _set_member(self.world, oid, s) for s in self.ctx_objects
                 if self.world.get(oid).is_cube):
            feats.append("c:in_set1")
        if sym in self.ctx_held:
            feats.append("c:held1")
        if sym in self.ctx_regions:
            feats.append("c:tgt1")
        o_ = self.world.get(oid)
        if o_.is_cube and self.ptype == "NP":
            same_c = self.wf.cubes_of_colour(o_.color)
            for sib in self.siblings:  # "the green cube [on the left]" with the PP under the verb
                if sib.symbol.group in (RELATION, REGION) and not (
                        isinstance(sib.symbol.get("ref"), Symbol) and sib.symbol["ref"] == sym):
                    tag = "" if sib.symbol.group == RELATION else "_region"
                    okc = satisfies(self.world, oid, sib.symbol, same_c)
                    feats.append(f"a:sib_{'sat' if okc else 'uns'}{tag}:{sib.symbol.kind}")
        for loc in self.local:  # mentioned earlier in this sentence: "pick up the blue one and hold it"
            if sym in set(loc.symbol.walk()):
                feats.append("c:s0")
                if loc.symbol.kind == "sense":
                    feats.append("c:s0_trigger")
                break
        if d is None and "c:s0" not in feats:
            o = self.world.get(oid)
            if any(isinstance(s, Symbol) and s.kind == "object" and dd == 1 and s.id in self.world
                   and self.world.get(s.id).type == o.type and s.id != oid
                   and self.world.get(s.id).color == o.color for s, dd in self.recent.items()):
                feats.append("c:other1")
            elif any(isinstance(s, Symbol) and s.kind == "object" and dd == 1 and s.id in self.world
                     and self.world.get(s.id).type == o.type for s, dd in self.recent.items()):
                feats.append("c:other1_t")
        if self.world.get(oid).is_cube and not self.world.get(oid).arrives_at_ms:
            colour = self.world.get(oid).color
            same_c = self.wf.cubes_of_colour(colour)
        else:
            same_c = None
        for s in self.desc:
            if s.symbol == sym:
                feats.append(f"a:eq_d{min(s.depth, 2)}")
                feats.append(f"a:eq_{s.ptype}")
            elif s.symbol.group in (RELATION, REGION):
                ref = s.symbol.get("ref")
                if isinstance(ref, Symbol) and ref == sym:
                    feats.append(f"a:isref:{s.symbol.kind}")
                    continue
                if s.depth > 2:
                    continue
                o = self.world.get(oid)
                among_t = self.wf.present_of_type(o.type)
                ok = satisfies(self.world, oid, s.symbol, among_t)
                feats.append(f"a:{'sat' if ok else 'uns'}:{s.symbol.kind}")
                if same_c is not None and len(same_c) > 1:
                    okc = satisfies(self.world, oid, s.symbol, same_c)
                    feats.append(f"a:{'satc' if okc else 'unsc'}:{s.symbol.kind}")
            elif s.symbol.group == OBJECT and s.symbol.kind == "object" and s.depth <= 2:
                feats.append("a:other_obj_below")
        return feats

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
            if sym in set(loc.symbol.walk()):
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
        objs = [Symbol.obj(i) for i in self.world.ids] if not only_desc else \
            [s.symbol for s in self.of_group(OBJECT) if s.symbol.kind == "object"]
        for sym in objs:
            if self.adm is not None and not self.adm.allows_object(self.world, sym.id):
                continue
            self.add(sym, self.object_features(sym))
        if only_desc:
            return
        self.add(Symbol("table"), [])
        for m in wf.space.missing:
            if self.adm is not None and not self.adm.allows_colour(m.get("colour")):
                continue
            self.add(m, [f"oc={m.get('colour')}" if m.get("colour") else "oc=none", f"ot={m.get('type')}"])
        for a in wf.space.arms:
            self.add(a, [f"arm={a.get('arm')}"])
        bases = [Symbol.make("all", type="cube")] + [Symbol.make("all", colour=c) for c in self.world.colours]
        rels = [s for s in self.of_group(RELATION, REGION, max_depth=2)]
        excs = [s for s in self.desc if s.symbol.group in (OBJECT, SET) and s.depth <= 2
                and s.symbol.kind not in ("table", "missing")]
        sib_rels = [x for x in self.siblings if x.symbol.group in (RELATION, REGION)]
        sib_objs = [x for x in self.siblings if x.symbol.group in (OBJECT, SET) and x.symbol.kind != "table"]
        for base in bases:
            if self.adm is not None and not self.adm.allows_colour(base.get("colour")):
                continue
            self.add(base, self.set_features(base))
            for x in sib_rels:  # "everything [on the right]" with the PP under the verb
                sym = base.replace(rel=x.symbol)
                self.add(sym, self.set_features(sym) + ["set:rel_sibling", f"set:sib_first={x.first}"])
            for x in sib_objs:  # "everything [except the blue block]"
                if x.symbol != base:
                    sym = base.replace(except_=x.symbol)
                    self.add(sym, self.set_features(sym) + ["set:exc_sibling", f"set:sib_first={x.first}"])
            for r in rels:
                sym = base.replace(rel=r.symbol)
                self.add(sym, self.set_features(sym), {"rel": r})
            for e in excs:
                if e.symbol == base:
                    continue
                sym = base.replace(except_=e.symbol)
                self.add(sym, self.set_features(sym), {"except": e})
            rest = Symbol("rest", base.args)
            self.add(rest, ["k=rest"] + [f"oc={base.get('colour')}"] * bool(base.get("colour")))
        for sym, d in self.recent.items():  # earlier groups: "them"
            if sym.group == SET and sym not in self.out:
                self.add(sym, self.set_features(sym))
        for loc in self.local:  # groups said earlier in this sentence ("if you see a red cube, ... it")
            for sub in loc.symbol.walk():
                if sub.group == SET and sub not in self.out:
                    self.add(sub, self.set_features(sub))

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
                sym = Symbol(r, (("ref", s.symbol),))
                self.add(sym, [f"r:ref_d{min(s.depth, 2)}", f"r:ref_{self.world.get(s.symbol.id).type}"],
                         {"ref": s})

    def regions(self) -> None:
        self.add(region_sym("on", TABLE), ["r:table"])
        for s in self.of_group(OBJECT):
            sym = s.symbol
            if sym.kind == "table":
                self.add(region_sym("on", TABLE), [f"r:ref_d{min(s.depth, 2)}", "r:ref_table"], {"ref": s})
                continue
            if sym.kind != "object":
                continue
            o = self.world.get(sym.id)
            kind = "in" if o.is_bin else "on"
            self.add(region_sym(kind, o.id), [f"r:ref_d{min(s.depth, 2)}", f"r:ref_{o.type}"], {"ref": s})
        for s in self.of_group(ARM):
            self.add(s.symbol, [f"arm={s.symbol.get('arm')}", "a:arm_desc"], {"lift": s})

    def markers(self) -> None:
        kinds = {x.symbol.kind for x in self.desc}
        for m, sym in zip(_MARKERS, _MARKER_SYMBOLS):
            self.add(sym, ["marker:desc"] if m in kinds else ())

    def discourse(self) -> None:
        self.add(Symbol("cancel"), ["ctx:has_instr" if self.ctx.instructions else "ctx:no_instr"])
        if not self.ctx.instructions:
            return
        objs = [s for s in self.desc if s.symbol.group in (OBJECT, SET) and s.symbol.kind not in ("table",)]
        regs = self.of_group(REGION)
        for o in objs:  # "I meant the right bin": a destination named by its object alone
            if o.symbol.kind == "object" and self.world.get(o.symbol.id).is_bin:
                regs.append(Source(region_sym("in", o.symbol.id), o.phrase, o.depth, o.ptype, "implicit", o.span))
        arms = self.of_group(ARM)
        opts_o = [None] + objs[:3]
        opts_r = [None] + regs[:3]
        opts_a = [None] + arms[:2]
        for o, r, a in itertools.product(opts_o, opts_r, opts_a):
            if o is None and r is None and a is None:
                continue
            sym = Symbol.make("correct", object=o.symbol if o else None, region=r.symbol if r else None,
                              arm=a.symbol.get("arm") if a else None)
            feats = ["cor:obj" if o else ("cor:omit_obj" if len(opts_o) > 1 else "cor:no_obj"),
                     "cor:reg" if r else ("cor:omit_reg" if len(opts_r) > 1 else "cor:no_reg"),
                     "cor:arm" if a else ("cor:omit_arm" if len(opts_a) > 1 else "cor:no_arm")]
            if o is not None and o.symbol.kind == "object" and self.last_object is not None \
                    and o.symbol in set(self.last_object.walk()):
                feats.append("cor:same_obj")
            if r is not None and self.last_region is not None and r.symbol == self.last_region:
                feats.append("cor:same_reg")
            if o is not None and r is not None:
                feats += self._inner_feats(Symbol.make("place", object=o.symbol, region=r.symbol,
                                                       arm=a.symbol.get("arm") if a else None))
            self.add(sym, feats, {k: v for k, v in (("object", o), ("region", r), ("arm", a)) if v})

    # -------------------------------------------------------------- instructions
    def actions(self) -> list[Candidate]:
        objs = [s for s in self.desc if s.symbol.group in (OBJECT, SET)
                and s.symbol.kind not in ("table",) and (s.symbol.kind != "object"
                                                         or self.world.get(s.symbol.id).is_cube)]
        objs = objs[:6]
        if not objs and self.is_root and self.ptype != "VP":
            # A verbless command ("red in left bin"): the root's own words describe the object.
            own = [Symbol.obj(c.id) for c in self.wf.cube_objs]
            own += [Symbol.make("all", colour=c) for c in self.world.colours] + [Symbol.make("all", type="cube")]
            objs = [Source(o, "own", 0, self.ptype, "own", self.span) for o in own
                    if self.adm is None or o.kind != "object" or self.adm.allows_object(self.world, o.id)]
        if not objs and self.last_object is not None:
            objs = [Source(self.last_object, "ctx", 9, "CTX", "ctx", (-1, -1))]
        objs += self.reattached(objs)
        regs = self.of_group(REGION)[:4]
        regs += self.alternative_regions(regs)
        if not any(r.symbol.kind == "on" and r.symbol["ref"].kind == "table" for r in regs):
            regs.append(Source(region_sym("on", TABLE), "implicit", 9, "IMPLICIT", "implicit", (-1, -1)))
        arms = [s for s in self.of_group(ARM)][:2]
        made: list[Candidate] = []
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
                    sym = Symbol.make(kind, object=o.symbol, region=r.symbol if r else None,
                                      arm=a.symbol.get("arm") if a else None)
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

    def alternative_regions(self, regs: Sequence[Source]) -> list[Source]:
        """Regions on other cubes of the same colour as a region's cube, for relations said after it."""
        if not any(x.symbol.group == RELATION for x in self.desc):
            return []
        out = []
        for r in regs:
            ref = r.symbol.get("ref")
            if r.symbol.kind != "on" or not isinstance(ref, Symbol) or ref.kind != "object":
                continue
            me = self.world.get(ref.id)
            for c in self.wf.cube_objs:
                if c.id != me.id and c.color == me.color:
                    out.append(replace(r, symbol=region_sym("on", c.id), alt=True))
        return out

    def action_features(self, kind, o: Source, r: Source | None, a: Source | None, objs, regs, arms) -> list[str]:
        f = [f"act:o_{o.symbol.group}", f"act:o_d{min(o.depth, 2)}", f"act:o_{o.ptype}",
             f"act:{kind}:o_{o.symbol.group}", f"act:o_dep_{o.dep}"]
        if o.path:
            f.append(f"act:o_path={o.path}")
        if o.pronoun:
            f.append("act:o_pronoun")
        if self._pronoun_below and not o.pronoun:
            f.append("act:antecedent_for_pronoun")  # the object comes from elsewhere while "it" stands here
        if o.phrase == "own" and o.symbol.kind == "object":
            f += [f"own:{x}" for x in self.wf.object_feats[o.symbol.id] if x.startswith(("oc=", "ot="))]
            f += [f"own:{x}" for prop in (f"oc={self.world.get(o.symbol.id).color}",)
                  for x in self.plex.features(prop)]
        elif o.phrase == "own":
            f += [f"own:{x}" for prop in lexical_properties(o.symbol) for x in self.plex.features(prop)]
        if o.alt:
            f.append("act:o_alt")
        if o.symbol.kind == "object" and o.symbol.id in self.world and self.world.get(o.symbol.id).is_cube:
            f += self.agreement("o", o.symbol.id, o.span, r.span if r is not None and r.phrase != "implicit" else None)
        if r is not None and r.phrase != "implicit":
            ref = r.symbol.get("ref")
            if isinstance(ref, Symbol) and ref.kind == "object" and self.world.get(ref.id).is_cube:
                f += self.agreement("r", ref.id, r.span, None)
            if r.alt:
                f.append("act:r_alt")
        if o.symbol in self._relation_refs:
            f.append("act:o_is_relref")
        if o.symbol.kind == "object" and o.symbol.id in self.world:
            f += [f"act:o_{x}" for x in self.wf.object_feats[o.symbol.id] if x.startswith("sp:") and
                  x in ("sp:on_table", "sp:in_bin", "sp:on_cube", "sp:held", "sp:has_above", "sp:arriving")]
        if r is not None:
            ref = r.symbol.get("ref")
            f += [f"act:r_{r.symbol.kind}", f"act:r_d{min(r.depth, 2)}", f"act:{kind}:r_{r.symbol.kind}"]
            if r.phrase == "implicit":
                f.append("act:r_implicit_table")
                r = None
            else:
                if r.first:
                    f.append(f"act:r_first={r.first}")
                if r.path:
                    f.append(f"act:r_path={r.path}")
            if ref is not None and ref.kind == "object" and self.world.get(ref.id).is_bin:
                f.append(f"act:{kind}:r_bin")
        if r is not None:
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
        elif any(x.phrase != "implicit" for x in regs) and not any(
                x == "act:r_implicit_table" for x in f):
            f.append(f"act:{kind}:r_unused")
        used_rel = o.symbol.get("rel") if o.symbol.group == SET else None
        if o.symbol.group == SET:
            for x in self.desc:  # a relation said next to the verb but not used by this reading
                if x.depth == 1 and x.symbol.group == RELATION and x.symbol != used_rel:
                    f.append("act:set_rel_unused")
                    break
        if a is not None:
            f.append(f"act:arm_d{min(a.depth, 3)}")
            f.append(f"act:{kind}:arm")
        elif arms:
            f.append("act:arm_unused")
        if len(objs) > 1:
            f.append("act:several_objs")
        if o.phrase == "ctx":
            f.append("act:o_ctx")
        return f

    @cached_property
    def _pronoun_below(self) -> bool:
        """A pronoun child grounded to an object or set ("it", "them")."""
        return any(x.pronoun and x.depth == 1 and x.symbol.group in (OBJECT, SET) for x in self.desc)

    @cached_property
    def _relation_refs(self) -> set[Symbol]:
        """The reference objects of the relations below."""
        return {x.symbol["ref"] for x in self.desc
                if x.symbol.group == RELATION and isinstance(x.symbol.get("ref"), Symbol)}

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
        objs = [x for x in self.desc if x.symbol.group in (OBJECT, SET) and x.depth <= 2 and x.symbol.kind != "table"
                and (x.symbol.kind != "object" or self.world.get(x.symbol.id).is_cube)][:3]
        regs = self.of_group(REGION, max_depth=3)[:2]
        bare: list[Candidate] = []
        for sym in prev:
            inner = _innermost_action(sym)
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
                bare.append(self.add(action, feats + ["same:bare"] if sym is not inner else feats))
                if sym is not inner:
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
            for w in ("whenever", "repeat"):
                if self.adm is not None and not self.adm.allows_kind(w):
                    continue
                feats = [f"wrap:{w}", f"wrap:{how}", f"wrap:{w}:{sym.kind}"]
                if senses:
                    feats.append(f"wrap:{w}_sense")
                    if any(s.symbol.get("object") == sym.get("object") for s in senses):
                        feats.append("wrap:sense_same_obj")
                self.add(Symbol(w, (("rule", sym),)), base + feats)
            for st in states:
                self.add(Symbol("until", (("rule", sym), ("state", st.symbol))),
                         base + ["until:plain", f"until:{how}"])
        for pattern, feats in self.never_patterns():
            base = self._inner_feats(pattern)
            self.add(Symbol("never", (("rule", pattern),)), base + feats)
            for st in states:
                self.add(Symbol("until", (("rule", Symbol("never", (("rule", pattern),))), ("state", st.symbol))),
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
            self.add(Symbol("sequence", (("first", x), ("then", y))), base + feats)
        # triggers and states for subordinate clauses
        for s in self.desc:
            if s.symbol.group in (OBJECT, SET) and s.symbol.kind not in ("table",) and s.depth <= 2:
                if s.symbol.kind == "object" and not self.world.get(s.symbol.id).is_cube:
                    continue
                self.add(Symbol("sense", (("object", s.symbol),)), [f"sense:{s.symbol.group}", f"sense:d{s.depth}"])
                for r in self.of_group(REGION, max_depth=3):
                    self.add(Symbol("state", (("object", s.symbol), ("region", r.symbol))),
                             ["state:o_before_r" if s.span[1] <= r.span[0] else "state:o_after_r"])

    def _inner_feats(self, sym: Symbol) -> list[str]:
        """The composition evidence of an action candidate (its act:* features), if it was composed here."""
        c = self.out.get(sym)
        if c is None:
            return []
        return [f for f in c.feats if f.startswith("act:")]

    def never_patterns(self) -> list[tuple[Symbol, list[str]]]:
        """Safety patterns from the phrase's parts: never pick X, never put X (in R), never use an arm."""
        out: list[tuple[Symbol, list[str]]] = []
        objs = [s for s in self.desc if s.symbol.group in (OBJECT, SET) and s.symbol.kind not in ("table",)
                and (s.symbol.kind != "object" or self.world.get(s.symbol.id).is_cube)][:4]
        regs = self.of_group(REGION)[:3]
        for s in self.desc:  # "the right bin stays empty": the bin named alone
            if s.symbol.kind == "object" and self.world.get(s.symbol.id).is_bin:
                regs.append(Source(region_sym("in", s.symbol.id), s.phrase, s.depth, s.ptype, "implicit", s.span))
        for o in objs:
            out.append((Symbol.make("pick", object=o.symbol), ["nev:pick", f"nev:o_{o.symbol.group}"]))
            out.append((Symbol.make("place", object=o.symbol), ["nev:place_o", f"nev:o_{o.symbol.group}"]))
            for r in regs:
                if isinstance(r.symbol.get("ref"), Symbol) and r.symbol["ref"] == o.symbol:
                    continue
                out.append((Symbol.make("place", object=o.symbol, region=r.symbol),
                            ["nev:place_or", f"nev:r_{r.symbol.kind}", f"nev:o_{o.symbol.group}"]))
            out.append((Symbol.make("place", object=o.symbol, region=region_sym("on", TABLE)),
                        ["nev:place_table"]))
        for r in regs:
            out.append((Symbol.make("place", region=r.symbol), ["nev:place_r", f"nev:r_{r.symbol.kind}"]))
        arms = self.of_group(ARM)
        for a in arms:
            out.append((a.symbol, ["nev:arm"]))
            other = "right" if a.symbol.get("arm") == "left" else "left"
            out.append((arm_sym(other), ["nev:other_arm"]))  # "use only your left hand"
            for o in objs:  # "don't touch the blue ones with your left hand"
                out.append((Symbol.make("pick", object=o.symbol, arm=a.symbol.get("arm")), ["nev:pick_arm"]))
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


def _innermost_action(sym: Symbol | None) -> Symbol | None:
    if sym is None:
        return None
    if sym.kind == "sequence":
        return _innermost_action(sym.get("then"))
    if sym.kind in ("never", "whenever", "repeat", "until"):
        return _innermost_action(sym.get("rule"))
    return sym if sym.group == ACTION else None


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
