"""Linguistic features of a phrase: the lambda side of each correspondence factor.

A factor scores a (phrase, candidate) pair as the sum of weights over the
cross product of the phrase's linguistic features (here) and the candidate's
symbol-side features (:mod:`lang2ltl.candidates`). Linguistic features are
word, lemma and POS of the phrase's own tokens (and whether one is a superlative
or comparative), its head, its type and dependency label, its children's types,
the words of small children (``then``, ``don't``, ``up``) and the marker word of
subordinate clauses, the verbs and clause markers deeper down, plus the WordNet
supersense of content words, which carries meaning to words never seen in
training. A ``bias`` feature makes every symbol-side feature a
feature on its own.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from .lexicon import Lexicon
from .parse import Phrase, Sentence

if TYPE_CHECKING:
    from .backoff import Backoff

_SMALL = ("ADVP", "NEG", "PRT", "INTJ")
_CONTENT_POS = {"NOUN", "PROPN", "VERB", "ADJ", "ADV", "NUM", "ADP", "PRON", "DET", "INTJ", "PART", "SCONJ", "CCONJ"}
STOP = frozenset({"the", "a", "an", "please", "um", "uh", "ok", "okay", "so", "just", "now", "robot", "could",
                  "would", "can", "will", "you", "i", "me", "we", "kindly", "and", ","})


@dataclass(frozen=True)
class PhraseView:
    """What features need from one phrase of a parsed sentence."""

    id: str
    type: str
    span: tuple[int, int]
    head_dep: str
    words: tuple[str, ...]        # lowercased own words, no punctuation
    lemmas: tuple[str, ...]
    ling: tuple[str, ...]         # linguistic feature strings
    #: learned lemmas standing for own words the model never learned (:mod:`lang2ltl.backoff`)
    backoff: tuple[str, ...] = ()

    @property
    def content_words(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(w for w in self.lemmas + self.words + self.backoff if w not in STOP))


#: Superlative and comparative tags: "nearest" lemmatizes to "near", but it means "closest".
_DEGREE = {"JJS": "deg=sup", "RBS": "deg=sup", "JJR": "deg=cmp", "RBR": "deg=cmp"}

#: Prepositions that introduce a destination or an arm ("in the bin", "onto r1", "with your left hand").
_ROLE_ADP = frozenset({"in", "into", "on", "onto", "to", "with", "inside", "atop"})


def count_features(sent: Sentence, p: Phrase) -> list[str]:
    """How much the phrase's subtree says, for the cardinality factor (``n:`` features, which get no
    weights in W): verbs, conjuncts, destination PPs and nouns under it, capped. "Put the yellow block
    in the right bin and the orange one in the left bin" has two destination PPs and a conjunct, so
    two instructions are likelier than its single verb suggests."""
    toks = [sent.tokens[i] for i in p.tokens]
    verbs = sum(1 for t in toks if t.pos == "VERB")
    conj = sum(1 for t in toks if t.dep == "conj")
    cc = sum(1 for t in toks if t.dep == "cc" or t.lemma in ("and", "n", "&"))
    role_pp = sum(1 for t in toks if t.pos == "ADP" and t.lemma in _ROLE_ADP)
    nouns = sum(1 for t in toks if t.pos in ("NOUN", "PROPN") or (t.pos == "PRON" and t.dep in ("dobj", "pobj")))
    out = [f"n:verbs={min(verbs, 3)}", f"n:conj={min(conj, 2)}", f"n:cc={min(cc, 2)}",
           f"n:role_pp={min(role_pp, 3)}", f"n:nouns={min(nouns, 4)}",
           f"n:verbs_pp={min(verbs, 2)}_{min(role_pp, 3)}", f"n:cc_pp={min(cc, 1)}_{min(role_pp, 3)}"]
    return out


def deep_features(sent: Sentence, p: Phrase) -> list[str]:
    """The verbs and clause markers deeper in the phrase than its children's own words (``dv=``, ``dm=``):
    "[any red [that shows up]] goes in the bin" and "[when [the last red cube] arrives]" (misparsed as a
    noun phrase) keep their trigger's verb and marker in reach of the root, where a reactive rule is
    decided, even when the clause itself grounds to nothing."""
    near = set(p.words)
    for c in sent.children(p):
        near.update(c.words)
    out = []
    for i in p.tokens:
        if i in near:
            continue
        t = sent.tokens[i]
        if t.pos == "VERB":
            out.append(f"dv={t.lemma}")
        elif t.dep == "mark" or t.tag == "WRB":
            out.append(f"dm={t.lemma}")
    return out


def phrase_views(sent: Sentence, lexicon: Lexicon | None, first_sentence: bool,
                 backoff: "Backoff | None" = None) -> dict[str, PhraseView]:
    """Views of every phrase of ``sent``, with their linguistic features. With ``backoff``, a word the
    model never learned also gives the lemma features of the learned word nearest to it."""
    out = {}
    toks = sent.tokens
    stand_in: dict[int, tuple[str, ...]] = {}

    def substitute(t) -> tuple[str, ...]:
        if backoff is None:
            return ()
        if t.i not in stand_in:
            stand_in[t.i] = backoff.lemmas_for(t.lemma, t.pos)
        return stand_in[t.i]

    for p in sent.phrases:
        own = [toks[i] for i in p.words if toks[i].pos != "PUNCT" and toks[i].text.strip()]
        head = toks[p.head]
        feats = ["bias", f"t={p.type}", f"dep={head.dep}", f"h={head.lemma}", f"hp={head.pos}"]
        subs = []
        feats += [f"h={k}" for k in substitute(head)]
        if p.parent is None:
            feats.append("root")
            if first_sentence:
                feats.append("sent0")
        for t in own:
            feats.append(f"w={t.lower}")
            feats.append(f"l={t.lemma}")
            stand_ins = substitute(t)
            feats += [f"l={k}" for k in stand_ins]
            subs += stand_ins
            feats.append(f"p={t.pos}")
            if t.tag in _DEGREE:
                feats.append(_DEGREE[t.tag])
            if lexicon is not None and t.pos in ("NOUN", "VERB", "ADJ", "ADV", "PROPN"):
                ss = lexicon.supersense(t.lemma, t.pos)
                if ss:
                    feats.append(f"ss={ss}")
        if head.tag in ("NNS", "NNPS"):
            feats.append("num=pl")
        if own and own[0].i == sent.tokens[0].i:
            feats.append("first_in_sentence")
        for c in sent.children(p):
            feats.append(f"ct={c.type}")
            ctoks = [toks[i] for i in c.tokens if toks[i].pos != "PUNCT"]
            # The words a child owns reach the parent too: "on [the right]" has "right" in its NP.
            feats += [f"cw={toks[i].lemma}" for i in c.words if toks[i].pos != "PUNCT"]
            feats += [f"cw={k}" for i in c.words if toks[i].pos != "PUNCT" for k in substitute(toks[i])]
            if c.type in _SMALL:
                feats += [f"cw={t.lemma}" for t in ctoks]
            if c.type in ("SBAR", "PP") and ctoks:
                feats.append(f"c1_{c.type}={ctoks[0].lemma}")
        feats += deep_features(sent, p)
        feats += count_features(sent, p)
        out[p.id] = PhraseView(p.id, p.type, p.span, head.dep, tuple(t.lower for t in own),
                               tuple(t.lemma for t in own), tuple(dict.fromkeys(feats)), tuple(subs))
    return out
