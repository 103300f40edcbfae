"""Spelling repair of words the model never saw ("rigth", "yelow", "blcok", "teh") and chat shorthand.

A word is repaired only when it is not an English word (WordNet, under its own
form or spaCy's lemma) nor a function word, and a training word within one edit
(an insertion, deletion, substitution or adjacent transposition; three-letter
words only by transposition) is far more frequent than it (:data:`RATIO`). It is
then replaced by the most frequent such word. Chat shorthand ("u", "ur", "pls",
"n", "w") is written out (:data:`SHORTHAND`). The sentence is then parsed again
with the repaired words, because spaCy mis-tags and mis-attaches what it cannot
read ("on ur left" makes "left" a verb): the text and the character spans stay
those the speaker typed. Training repairs its own sentences the same way, so a
typo's evidence joins its word's. The training words and their counts live in
the model file (``meta["vocabulary"]``).

A sentence with no verb at all ("red on yellow pls", "then the yellow one in
front of it, same bin") is the command it abbreviates: spaCy's small model
parses such fragments as a lone adjective or noun phrase, with the destination
buried under an interjection, so nothing composes. It is parsed again as
"put ..." with the verb after its leading discourse words ("then", "no wait",
"oops"), the same way in training and in grounding, so the model learns what
the fragments mean (a placement, a correction, a cancellation, or nothing),
with the inserted word spanning the word it precedes.
"""
from __future__ import annotations

import functools
import string
from dataclasses import replace
from typing import Iterable, Sequence

from .lexicon import Lexicon
from .parse import Sentence, Token

#: A training word must occur this often to be a repair target.
MIN_COUNT = 2
#: ... and this many times as often as the word being repaired.
RATIO = 5
MIN_LEN = 3
#: Chat shorthand for function words, written out before parsing. Only standalone tokens are replaced.
SHORTHAND = {"u": "you", "ur": "your", "pls": "please", "plz": "please", "n": "and", "w": "with", "thx": "thanks",
             "b4": "before", "r": "are"}


@functools.lru_cache(maxsize=1)
def _function_words() -> frozenset[str]:
    try:
        from spacy.lang.en.stop_words import STOP_WORDS
        return frozenset(STOP_WORDS)
    except Exception:  # noqa: BLE001 - spaCy is a hard dependency of parsing anyway
        return frozenset()


def vocabulary(sentences: Iterable[Sentence]) -> dict[str, list]:
    """Training words: lowercased form -> [count, most frequent lemma]."""
    counts: dict[str, dict[str, int]] = {}
    for s in sentences:
        for t in s.tokens:
            w = t.lower
            if w.isalpha():
                by = counts.setdefault(w, {})
                by[t.lemma] = by.get(t.lemma, 0) + 1
    return {w: [sum(by.values()), max(sorted(by), key=lambda k: by[k])] for w, by in sorted(counts.items())}


def _edits1(w: str) -> set[str]:
    letters = string.ascii_lowercase
    splits = [(w[:i], w[i:]) for i in range(len(w) + 1)]
    out = {a + b[1:] for a, b in splits if b}
    out |= {a + b[1] + b[0] + b[2:] for a, b in splits if len(b) > 1}
    out |= {a + c + b[1:] for a, b in splits if b for c in letters}
    out |= {a + c + b for a, b in splits for c in letters}
    out.discard(w)
    return out


def _transpositions(w: str) -> set[str]:
    return {w[:i] + w[i + 1] + w[i] + w[i + 2:] for i in range(len(w) - 1)} - {w}


class Speller:
    def __init__(self, vocab: dict[str, list], lexicon: Lexicon | None, parser=None):
        self.vocab = vocab or {}
        self.lexicon = lexicon
        self._cache: dict[str, str | None] = {}
        self._parser = parser

    @property
    def parser(self):
        """What parses repaired sentences again (anything with ``reparse``; spaCy's by default)."""
        if self._parser is None:
            from .parse import Parser
            self._parser = Parser()  # the spaCy pipeline is loaded once per process
        return self._parser

    @parser.setter
    def parser(self, parser) -> None:
        self._parser = parser

    def known(self, word: str, lemma: str) -> bool:
        if word in _function_words() or lemma in _function_words():
            return True
        wn = self.lexicon.wordnet if self.lexicon is not None else None
        if wn is None:
            return True  # without a dictionary nothing can be called a typo
        return bool(wn.synsets(word) or (lemma and wn.synsets(lemma)))

    def repair(self, word: str) -> str | None:
        if word in self._cache:
            return self._cache[word]
        near = _edits1(word) if len(word) > MIN_LEN else _transpositions(word)
        own = self.vocab[word][0] if word in self.vocab else 0
        best = [(self.vocab[c][0], c) for c in near
                if c in self.vocab and self.vocab[c][0] >= max(MIN_COUNT, RATIO * own)]
        out = max(best)[1] if best else None
        self._cache[word] = out
        return out

    def repairs(self, sent: Sentence) -> dict[int, str]:
        """Token index -> the word to read instead: shorthand written out, misspelt words repaired."""
        out: dict[int, str] = {}
        for t in sent.tokens:
            w = t.lower
            new = SHORTHAND.get(w)
            if new is None and self.vocab and len(w) >= MIN_LEN and w.isalpha() and not self.known(w, t.lemma):
                new = self.repair(w)
            if new is not None and new != w:
                out[t.i] = new.capitalize() if t.text[:1].isupper() else new
        return out

    def fix(self, sent: Sentence) -> Sentence:
        """The sentence parsed again with its repairs (the same text and character spans), or itself;
        a verbless fragment is parsed once more with the verb it leaves out."""
        return self.fix_many([sent])[0]

    def fix_many(self, sents: Sequence[Sentence]) -> list[Sentence]:
        """:meth:`fix` of each sentence, each round of parsing again in one spaCy stream (faster)."""
        repairs = [self.repairs(s) for s in sents]
        out = self._reparse_many(list(zip(sents, repairs)))
        fragments: list[tuple[int, dict[int, str]]] = []
        for k, (sent, fixed) in enumerate(zip(sents, out)):
            slot = verb_slot(fixed)
            at = next((t for t in sent.tokens if t.start == slot.start), None) if slot is not None else None
            if at is not None:
                words = dict(repairs[k])
                words[at.i] = f"{FRAGMENT_VERB} {words.get(at.i, at.text)}"
                fragments.append((k, words))
        for (k, _), again in zip(fragments, self._reparse_many([(sents[k], w) for k, w in fragments])):
            out[k] = again
        return out

    def _reparse_many(self, jobs: list[tuple[Sentence, dict[int, str]]]) -> list[Sentence]:
        """The parser's ``reparse_many``, or its ``reparse`` one sentence at a time (a parser need only
        have ``reparse``)."""
        many = getattr(self.parser, "reparse_many", None)
        if many is not None:
            return many(jobs)
        return [self.parser.reparse(s, w) if w else s for s, w in jobs]


#: The verb a verbless fragment leaves out: the commonest command verb of the corpus.
FRAGMENT_VERB = "put"
_VERBAL = frozenset({"VERB", "AUX"})
#: Leading words that stay before the inserted verb, as they do before a command's verb ("then put ...").
_LEADING_POS = frozenset({"INTJ", "PUNCT", "CCONJ", "ADV", "SCONJ", "PART"})
#: What an object starts with, after a verb spaCy mis-tagged ("drop [the] black one", "scratch [that]").
_OBJECT_START = frozenset({"DET", "PRON", "NUM"})


def verb_slot(sent: Sentence) -> Token | None:
    """The token a verbless fragment's missing verb goes before, or None when the sentence has a verb
    (or nothing but leading words). A word spaCy did not tag as a verb but that takes an object like one
    ("unstack the red pile", "drop the black one", "scratch that": a noun or an unknown preposition right
    before a determiner or pronoun) is taken for the verb, so nothing is inserted."""
    words = [t for t in sorted(sent.tokens, key=lambda t: t.i) if t.text.strip()]
    if any(t.pos in _VERBAL for t in words):
        return None
    k = next((k for k, t in enumerate(words) if t.pos not in _LEADING_POS and t.lower not in ("no", "wait")), None)
    if k is None:
        return None
    slot = words[k]
    after = words[k + 1] if k + 1 < len(words) else None
    if after is not None and after.pos in _OBJECT_START and (
            slot.pos in ("NOUN", "PROPN", "X") or (slot.pos == "ADP" and slot.lower not in _function_words())):
        return None
    return slot
