"""Corpus validation: every entry's schema, world, symbols, spans and expected outcome.

The outcome check runs the labelled root groundings through the same
discourse function, compiler, synthesizer, checker and symbolic executor that
``lang2ltl plan`` uses, so an entry is valid only if its labels really mean
what its expectation says.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Iterable

from lang2ltl.errors import BadInput, Lang2LtlError
from lang2ltl.symbols import BadSymbol, parse_symbol
from lang2ltl.task import MissingObject
from lang2ltl.world import final_state_problems

from .format import Entry

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Problem:
    where: str
    message: str

    def __str__(self) -> str:
        return f"{self.where}: {self.message}"


def check_spans(entry: Entry) -> list[str]:
    out = []
    n = len(entry.text)
    last = 0
    for i, s in enumerate(entry.sentences):
        a, b = s.span
        if not (0 <= a < b <= n) or a < last:
            out.append(f"sentence {i} span [{a}, {b}) is out of order or outside the text")
            continue
        last = b
        if entry.text[a:b] != entry.text[a:b].strip():
            out.append(f"sentence {i} span has leading or trailing spaces")
        roots = [p for p in s.phrases if p.span == s.span]
        if len(roots) != 1:
            out.append(f"sentence {i} needs exactly one root phrase spanning it (has {len(roots)})")
        for p in s.phrases:
            if not (a <= p.span[0] < p.span[1] <= b):
                out.append(f"sentence {i}: phrase {p.span} '{entry.phrase_text(p)}' is outside the sentence")
        spans = sorted({p.span for p in s.phrases})
        for j, x in enumerate(spans):
            for y in spans[j + 1:]:
                if y[0] >= x[1]:
                    break
                if not ((x[0] <= y[0] and y[1] <= x[1]) or (y[0] <= x[0] and x[1] <= y[1])):
                    out.append(f"sentence {i}: phrases {x} and {y} overlap without nesting")
    return out


def check_relations(entry: Entry, world) -> list[str]:
    """Spatial labels must be true: an object described with a relation or region PP satisfies it."""
    from lang2ltl.spatial import satisfies
    from lang2ltl.symbols import OBJECT, REGION, RELATION
    out = []
    for i, s in enumerate(entry.sentences):
        for p in s.phrases:
            objs = [parse_symbol(t, world) for t in p.symbols]
            objs = [o for o in objs if o.kind == "object"]
            if len(objs) != 1 or p.type != "NP":
                continue
            o = world.get(objs[0].id)
            inner = [q for q in s.phrases if q is not p and p.span[0] <= q.span[0] and q.span[1] <= p.span[1]
                     and q.type == "PP"]
            # direct children only: PPs not inside another PP of this NP
            direct = [q for q in inner if not any(r is not q and r.span[0] <= q.span[0] and q.span[1] <= r.span[1]
                                                  and r.type in ("PP", "NP") and r is not p and
                                                  p.span[0] <= r.span[0] and r.span[1] <= p.span[1]
                                                  for r in s.phrases)]
            for q in direct:
                for t in q.symbols:
                    rel = parse_symbol(t, world)
                    if rel.group not in (RELATION, REGION):
                        continue
                    same_t = [x.id for x in world.objects if x.type == o.type and x.arrives_at_ms is None]
                    same_c = [x for x in same_t if world.get(x).color == o.color]
                    # The description may range over cubes of its colour or over all cubes: either reading.
                    if not (satisfies(world, o.id, rel, same_c) or satisfies(world, o.id, rel, same_t)):
                        among = same_c
                        out.append(f"sentence {i}: '{entry.phrase_text(p)}' is {o.id}, which is not {rel} "
                                   f"(among {', '.join(among)})")
    return out


def validate_entry(entry: Entry, outcome: bool = True) -> list[str]:
    """Problems with one entry (empty when it is valid)."""
    problems: list[str] = []
    try:
        world = entry.world()
        from sim.geometry import validate_geometry
        validate_geometry(world, entry.world_id)
    except Lang2LtlError as exc:
        return [f"world: {exc}"]
    problems += check_spans(entry)
    roots = []
    for i, s in enumerate(entry.sentences):
        for p in s.phrases:
            for t in p.symbols:
                try:
                    parse_symbol(t, world)
                except (BadSymbol, BadInput) as exc:
                    problems.append(f"sentence {i}: phrase '{entry.phrase_text(p)}': {exc}")
        try:
            roots.append(frozenset(parse_symbol(t, world) for t in s.root.symbols))
        except (BadSymbol, BadInput):
            roots.append(frozenset())
    if entry.expected.final_state is not None:
        problems += [f"expected final_state: {p}" for p in final_state_problems(world, entry.expected.final_state)]
        missing = [c.id for c in world.cubes if c.id not in entry.expected.final_state]
        if missing:
            problems.append(f"expected final_state leaves out {', '.join(missing)}")
    if not problems:
        problems += check_relations(entry, world)
    if problems or not outcome:
        return problems
    texts = [entry.sentence_text(i) for i in range(len(entry.sentences))]
    phrases = {}
    for s in entry.sentences:
        for p in sorted(s.phrases, key=lambda p: p.span[1] - p.span[0]):
            for t in p.symbols:
                phrases.setdefault(parse_symbol(t, world), entry.phrase_text(p))
    exp = entry.expected
    from lang2ltl.pipeline import evaluate  # synthesis is only loaded when outcomes are checked
    try:
        result = evaluate(world, roots, texts, phrases, find_core=exp.unrealizable is not None)
    except MissingObject as exc:
        if exp.missing_object is None:
            return [f"labels refer to a missing object: {exc}"]
        if exc.phrase != exp.missing_object:
            return [f"missing object phrase is '{exc.phrase}', expected '{exp.missing_object}'"]
        return []
    except Lang2LtlError as exc:
        return [f"labels do not compile: {exc}"]
    if exp.missing_object is not None:
        return [f"expected missing_object '{exp.missing_object}', but the labels compile"]
    if exp.unrealizable is not None:
        if result.realizable:
            return ["expected unrealizable, but the labelled spec is realizable"]
        if sorted(result.core) != sorted(exp.unrealizable):
            return [f"conflicting sentences are {result.core}, expected {list(exp.unrealizable)}"]
        return []
    if not result.realizable:
        return [f"labelled spec is unrealizable: {result.core_text}"]
    if result.check_ok is False:
        return [f"controller failed the independent check: {result.check_reason}"]
    got = dict(result.run.final_state)
    want = {k: v for k, v in exp.final_state.items() if k in got}
    if got != want:
        diff = ", ".join(f"{k}: expected {want.get(k)}, labels give {got.get(k)}"
                         for k in sorted(set(got) | set(want)) if got.get(k) != want.get(k))
        return [f"final state differs: {diff}"]
    if result.run.stopped != "goals":
        return [f"the symbolic run did not settle within its bound ({result.run.steps} steps)"]
    return []


def validate(entries: Iterable[Entry], outcome: bool = True, progress=None) -> list[Problem]:
    problems: list[Problem] = []
    ids: dict[str, str] = {}
    for e in entries:
        if e.id in ids:
            problems.append(Problem(e.where, f"duplicate id (first at {ids[e.id]})"))
            continue
        ids[e.id] = e.where
        for msg in validate_entry(e, outcome):
            problems.append(Problem(e.where, msg))
        if progress is not None:
            progress()
    return problems
