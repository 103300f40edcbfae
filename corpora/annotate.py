"""The annotation helper: a bracket skeleton with proposed groundings, for an author to correct.

It brackets the parser's phrases and proposes symbols from plain string
matches against the world (a colour named in a noun phrase, a bin for
container nouns, a side word picking among candidates). Anything it cannot
propose is written ``?``, which the validator rejects, so every entry is
finished by its author. It never uses a trained model: the corpus rule is that
a model's output is never copied back as labels.
"""
from __future__ import annotations

from lang2ltl.parse import Parser, Phrase, Sentence
from lang2ltl.world import COLOURS, World

_CONTAINERS = {"bin", "basket", "crate", "box", "container", "bucket", "tray"}
_PRONOUNS = {"it", "them", "they", "that", "this", "those", "these", "one"}


def _np(world: World, sent: Sentence, p: Phrase) -> str:
    words = [sent.tokens[i] for i in p.tokens]
    lemmas = {t.lemma for t in words}
    head = sent.tokens[p.head]
    if head.lemma in _PRONOUNS and not (lemmas & set(COLOURS)):
        return "?"
    if head.lemma in ("hand", "arm", "gripper"):
        side = "left" if "left" in lemmas else "right" if "right" in lemmas else None
        return f"arm({side})" if side else "?"
    if head.lemma == "table":
        return "table"
    want_bin = head.lemma in _CONTAINERS and not (lemmas & {"cube", "block"})
    cands = [o for o in world.objects if o.is_bin == want_bin]
    colours = [c for c in COLOURS if c in lemmas]
    if colours:
        cands = [o for o in cands if o.color in colours]
    for side in ("left", "right"):
        if side in lemmas and len(cands) > 1:
            sided = [o for o in cands if world.facts.side(o.id) == side]
            cands = sided or cands
    plural = head.tag in ("NNS", "NNPS") or lemmas & {"all", "every", "both"}
    if plural and not want_bin:
        return f"all(colour={colours[0]})" if len(colours) == 1 else "all(type=cube)" if not colours else "?"
    return cands[0].id if len(cands) == 1 else "?"


def _pp(world: World, sent: Sentence, p: Phrase, child: str) -> str:
    prep = sent.tokens[p.head].lemma
    if child.startswith("arm("):
        return child
    if child == "table":
        return "on(table)"
    if child in world and world.get(child).is_bin and prep in ("in", "into", "inside"):
        return f"in({child})"
    if child in world and world.get(child).is_cube and prep in ("on", "onto", "atop"):
        return f"on({child})"
    return "?"


def propose(world: World, text: str) -> str:
    parse = Parser().parse(text)
    lines = []
    for sent in parse.sentences:
        proposals: dict[str, str] = {}
        for p in sent.bottom_up():
            if p.type == "NP":
                proposals[p.id] = _np(world, sent, p)
            elif p.type == "PP":
                kids = [proposals.get(c, "?") for c in p.children]
                proposals[p.id] = _pp(world, sent, p, kids[0]) if kids else "?"
            elif p.type in ("NEG", "INTJ", "PRT"):
                proposals[p.id] = "-"
            else:
                proposals[p.id] = "?"
        events = []
        for p in sent.phrases:
            if p.type == "PRT" or (p.type == "NP" and sent.tokens[p.head].lemma in ("you", "i")):
                continue
            span = sent.span if p.id == sent.root.id else p.span
            events.append((span[0], 1, -(span[1] - span[0]), f"[{p.type} {proposals[p.id]} "))
            events.append((span[1], 0, 0, "]"))
        events.sort()
        out, pos = [], sent.span[0]
        for at, _, _, tok in events:
            out.append(text[pos:at])
            out.append(tok)
            pos = at
        out.append(text[pos:sent.span[1]])
        lines.append("> " + "".join(out))
    return "\n".join(lines)
