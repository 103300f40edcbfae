"""Discourse: the MDCG context function G over a monologue's root groundings.

``Phi^C_i = G(Phi^C_{i-1}, Phi_{i-1,root})``. The context is a value: the active
instructions so far (with the sentence each came from) and the entities the
recent sentences mentioned, most recent last. G is not commutative and never
takes the union of contradictory groundings:

* a sentence with instructions appends them and makes its entities the most recent;
* ``cancel`` ("never mind") withdraws the instructions of the most recent
  sentence that carried any, and empties the entity context; what else the
  cancelling sentence says ("never mind, leave it alone") then applies;
* ``correct(object=..., region=..., arm=...)`` ("no wait, on the blue cube
  instead", "I meant the right bin") replaces those parts of the instruction it
  is about (one it changes, from the most recent sentence that has one, sharing
  the most cubes with it; a correction that changes nothing is recorded as
  unresolved) and keeps the rest (a corrected object or arm also reaches the
  other instructions of that sentence about the same cube: "take it and put it
  in the bin"); the corrected instruction becomes the context.

The grounder uses the context for anaphora features; the compiler uses the
final context's instructions. Both call :func:`advance`, so they agree.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Iterable, Sequence

from .symbols import (ACTION, ARM, DISCOURSE, DISCOURSE_KINDS, INSTRUCTION_KINDS, MARKER_KINDS, OBJECT, REGION, SET,
                      Symbol)


@dataclass(frozen=True)
class Instruction:
    """One active instruction, with where it came from."""

    symbol: Symbol
    sentence: int
    text: str = ""
    markers: frozenset[str] = frozenset()
    corrected_by: tuple[int, ...] = ()

    @property
    def sentences(self) -> tuple[int, ...]:
        """Every sentence that shaped this instruction (its own, then corrections)."""
        return (self.sentence,) + self.corrected_by

    @property
    def label(self) -> str:
        tag = "".join(f"[s{i}]" for i in self.sentences)
        return f"{tag} {self.text}".strip()


@dataclass(frozen=True)
class Context:
    """The MDCG context after some sentences."""

    instructions: tuple[Instruction, ...] = ()
    #: (sentence index, entity symbol) for objects, sets, regions and arms mentioned, most recent last.
    mentions: tuple[tuple[int, Symbol], ...] = ()
    cancelled: tuple[int, ...] = ()
    sentences_seen: int = 0
    #: Sentences whose correction or cancellation found nothing to act on.
    unresolved: tuple[int, ...] = ()
    #: (sentence index, entity) for entities any phrase of the last sentences grounded to ("the yellow
    #: cube [in the left bin] stays there. Put the other one in [the same bin]"), most recent last.
    named: tuple[tuple[int, Symbol], ...] = ()

    def recent_entities(self) -> list[tuple[int, Symbol]]:
        """Mentioned entities with their distance in sentences (1 = the previous sentence)."""
        return [(self.sentences_seen - i, s) for i, s in self.mentions]

    def recent_named(self) -> list[tuple[int, Symbol]]:
        """Entities named anywhere in recent sentences, with their distance in sentences."""
        return [(self.sentences_seen - i, s) for i, s in self.named]

    def last_goal_sentence(self) -> int | None:
        return self.instructions[-1].sentence if self.instructions else None


def entities(symbols: Iterable[Symbol]) -> list[Symbol]:
    """Objects, sets, regions and arms mentioned by root symbols, in a stable order."""
    out: dict[Symbol, None] = {}
    for s in symbols:
        for sub in s.walk():
            if sub.group in (OBJECT, SET) and sub.kind not in ("table", "missing"):
                out.setdefault(sub, None)
            elif sub.group == REGION:
                out.setdefault(sub, None)
                ref = sub.get("ref")
                if isinstance(ref, Symbol) and ref.kind == "object":
                    out.setdefault(ref, None)
            elif sub.group == ARM:
                out.setdefault(sub, None)
        for key, val in s.args:
            if key == "arm" and isinstance(val, str):
                out.setdefault(Symbol("arm", (("arm", val),)), None)
    return sorted(out, key=str)


#: How many sentences back entities named in phrases stay in the context.
NAMED_SPAN = 2


def advance(ctx: Context, index: int, root: Iterable[Symbol], text: str = "",
            named: Iterable[Symbol] = ()) -> Context:
    """G: the context after sentence ``index`` with root groundings ``root``; ``named`` are the
    groundings of the sentence's other phrases (the entities it named on the way)."""
    root = frozenset(root)
    kinds = {s.kind for s in root}
    seen = max(ctx.sentences_seen, index + 1)
    recent = tuple(x for x in ctx.named if x[0] > index - NAMED_SPAN)
    said = recent + tuple((index, e) for e in entities(list(named) + sorted(root, key=str)))
    if "cancel" in kinds:
        last = ctx.last_goal_sentence()
        if last is None:
            ctx = replace(ctx, mentions=(), sentences_seen=seen, unresolved=ctx.unresolved + (index,), named=())
        else:
            kept = tuple(i for i in ctx.instructions if i.sentence != last)
            ctx = Context(kept, (), ctx.cancelled + (last,), seen, ctx.unresolved, ())
        rest = frozenset(s for s in root if s.kind != "cancel")
        # "Never mind, leave it alone": what the cancelling sentence says next still counts.
        return advance(ctx, index, rest, text, named) if rest else ctx
    corrections = [s for s in root if s.kind == "correct"]
    if corrections:
        t = correction_target(ctx.instructions, corrections)
        if t is None:
            return replace(ctx, sentences_seen=seen, unresolved=ctx.unresolved + (index,), named=said)
        target = ctx.instructions[t]
        fixed = apply_corrections(target.symbol, corrections)
        # "Take the red one and put it in the bin. Oops, the front one": the pick of the same sentence
        # moves to the corrected cube too (and to the corrected arm), never to the corrected region.
        old_obj = _first_object(target.symbol)
        shared = [c.replace(region=None) for c in corrections if c.get("object") is not None or c.get("arm") is not None]
        out = []
        for k, ins in enumerate(ctx.instructions):
            if k == t:
                ins = replace(ins, symbol=fixed, corrected_by=ins.corrected_by + (index,))
            elif shared and ins.sentence == target.sentence and old_obj is not None \
                    and _first_object(ins.symbol) == old_obj:
                ins = replace(ins, symbol=apply_corrections(ins.symbol, shared),
                              corrected_by=ins.corrected_by + (index,))
            out.append(ins)
        mentions = tuple((index, e) for e in entities([fixed]))
        return Context(tuple(out), mentions, ctx.cancelled, seen, ctx.unresolved, said)
    instructions = sorted((s for s in root if s.kind in INSTRUCTION_KINDS), key=instruction_order)
    markers = frozenset(s.kind for s in root if s.kind in MARKER_KINDS)
    if not instructions:
        return replace(ctx, sentences_seen=seen, named=said)
    new = tuple(Instruction(s, index, text, markers) for s in instructions)
    mentions = tuple((index, e) for e in entities(instructions))
    return Context(ctx.instructions + new, mentions, ctx.cancelled, seen, ctx.unresolved, said)


def correction_target(instructions: Sequence[Instruction], corrections: Sequence[Symbol]) -> int | None:
    """Which instruction a correction is about: one it changes (a ``never`` rule keeps its kind of
    action: "leave the others alone" does not become "never put them on the blue one"), from the
    most recent sentence that has one, sharing the most cubes with the correction there ("Stack
    black on white and drop red in the bin. No, the other way round: white on black" corrects the
    stack), the later on ties. None when the correction changes nothing said so far."""
    said = _cubes_named(corrections)
    for sentence in sorted({i.sentence for i in instructions}, reverse=True):
        best, best_k = -1, None
        for k, ins in enumerate(instructions):
            if ins.sentence != sentence:
                continue
            fixed = apply_corrections(ins.symbol, corrections)
            if fixed == ins.symbol or (ins.symbol.kind == "never" and
                                       innermost_action(ins.symbol).kind != innermost_action(fixed).kind):
                continue
            overlap = len(said & _cubes_named([ins.symbol]))
            if overlap >= best:
                best, best_k = overlap, k
        if best_k is not None:
            return best_k
    return None


def _cubes_named(symbols: Sequence[Symbol]) -> set[Symbol]:
    """The objects actions and corrections move, and the cubes they put things on (bins are
    regions' references through ``in``, so they are not counted)."""
    out = set()
    for sym in symbols:
        for sub in sym.walk():
            obj = sub.get("object") if sub.group in (ACTION, DISCOURSE) else None
            if isinstance(obj, Symbol):
                out.add(obj)
            if sub.kind == "on" and isinstance(sub.get("ref"), Symbol):
                out.add(sub.get("ref"))
    return out


#: How instructions of one sentence are ordered: a root grounding is a set, so its order is canonical.
#: Taking towers apart comes first ("unstack it and put the blue one on the orange one"), then picks
#: before placements ("pick it up and put it in the bin"), and placements on the table before the
#: others; instructions over "the rest" come after the ones that name cubes, so "the rest" means
#: what the others left.
_KIND_ORDER = {"unstack": 0, "pick": 1, "place": 2, "stack": 3, "sort": 4, "sequence": 5, "whenever": 6,
               "repeat": 7, "until": 8, "never": 9}


def instruction_order(sym: Symbol) -> tuple:
    uses_rest = any(s.kind == "rest" for s in sym.walk())
    # "Take it off and put it on the other red one": setting a cube down on the table comes before
    # moving it anywhere else, the only order in which both goals mean something.
    to_table = sym.kind == "place" and str(sym.get("region")) == "on(table)"
    return (uses_rest, _KIND_ORDER.get(sym.kind, 10), not to_table, str(sym))


def innermost_action(sym: Symbol | None) -> Symbol | None:
    """The action an instruction comes down to: a sequence's last step, a wrapper's rule."""
    if sym is None:
        return None
    if sym.kind == "sequence":
        return innermost_action(sym.get("then"))
    if sym.kind in ("never", "whenever", "repeat", "until"):
        return innermost_action(sym.get("rule"))
    return sym if sym.group == ACTION else None


def _first_object(sym: Symbol) -> Symbol | None:
    """The object of an instruction's (last) action."""
    action = innermost_action(sym)
    obj = action.get("object") if action is not None else None
    return obj if isinstance(obj, Symbol) else None


def apply_corrections(target: Symbol, corrections: Iterable[Symbol]) -> Symbol:
    """``target`` with every correction applied, in a fixed order (a root grounding is a set)."""
    for c in sorted(corrections, key=str):
        target = apply_correction(target, c)
    return target


def apply_correction(target: Symbol, correction: Symbol) -> Symbol:
    """Replace the object, region or arm of ``target`` with the ones ``correction`` states."""
    if target.kind == "sequence":
        return target.replace(then=apply_correction(target["then"], correction))
    if target.kind in ("never", "whenever", "repeat", "until"):
        return target.replace(rule=apply_correction(target["rule"], correction))
    if target.group != ACTION:
        return target
    changes = {}
    spec = target.spec
    for key in ("object", "region", "arm"):
        val = correction.get(key)
        if val is not None and spec.arg(key) is not None:
            changes[key] = val
    if correction.get("region") is not None and target.kind == "pick":
        # "pick up the red cube" + "I meant put it in the bin": the correction adds a destination.
        return Symbol.make("place", object=changes.get("object", target.get("object")),
                           region=correction["region"], arm=changes.get("arm", target.get("arm")))
    return target.replace(**changes)


def run(roots: Sequence[Iterable[Symbol]], texts: Sequence[str] | None = None) -> list[Context]:
    """Contexts before each sentence, and after the last (``len(roots) + 1`` values)."""
    out = [Context()]
    for i, root in enumerate(roots):
        out.append(advance(out[-1], i, root, texts[i] if texts else ""))
    return out


def is_discourse_only(root: Iterable[Symbol]) -> bool:
    return bool(root) and all(s.kind in DISCOURSE_KINDS for s in root)
