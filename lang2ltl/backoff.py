"""Back-off for words the model never learned: the nearest word it did learn, by the offline lexicon.

A word the training corpus never had ("grab", "basket", "pail") has no ``w=``/``l=``
weights, so only its supersense and the lexicon's loose relations to anchors reach
the factors. :class:`Backoff` finds the learned lemma closest to it in WordNet (a
shared sense, then a hypernym, a similar-to link, a Moby thesaurus entry, a
shared hypernym), of the same part of speech, the most frequent in training on
ties (and the most frequent closely related one, when that is another), and the phrase's features then
carry those lemmas too (``l=lift`` for
"hoist"). Its weights, learned from the words it was trained on, then speak for
the new word; whether a substitute is right is left to them and to the other
features, as ever. Words the model knows are never backed off.
"""
from __future__ import annotations

from collections.abc import Mapping

from .lexicon import Lexicon

#: Relations that let a learned lemma stand for a new word, closest first (see :meth:`Lexicon.relation`).
RELATIONS = ("syn", "kind_of", "similar", "thesaurus", "cousin")
#: A substitute must have been seen this often in training (rarer words have no weights worth borrowing).
MIN_COUNT = 2
#: Parts of speech that are backed off: content words. Adverbs are not: "too", "again" and "now" are close
#: in the thesaurus to "then" and "first", words of the temporal structure with strong weights of their own.
_WN_POS = {"NOUN": "n", "PROPN": "n", "VERB": "v", "ADJ": "a"}


class Backoff:
    """Maps a lemma the model has no weights for to the nearest lemma it has (cached per lemma and POS)."""

    def __init__(self, known: Mapping[str, int], lexicon: Lexicon):
        #: every learned lemma; only those seen MIN_COUNT times stand in for others (learned lemma -> count)
        self.learned = frozenset(known)
        self.known = {k: c for k, c in known.items() if c >= MIN_COUNT and k.isalpha()}
        self.lexicon = lexicon
        self._cache: dict[tuple[str, str], tuple[str, ...]] = {}
        self._by_pos: dict[str, list[tuple[int, str]]] = {}

    def _candidates(self, pos: str) -> list[tuple[int, str]]:
        """Learned lemmas with a sense of this part of speech, most frequent first."""
        out = self._by_pos.get(pos)
        if out is None:
            wn = self.lexicon.wordnet
            out = self._by_pos[pos] = sorted((-c, k) for k, c in self.known.items() if wn.synsets(k, pos))
        return out

    def lemmas_for(self, lemma: str, upos: str) -> tuple[str, ...]:
        """The learned lemmas standing for ``lemma`` (a ``upos`` word): the closest one and the most frequent
        one closely related (a sense, a hypernym, a similar-to link or a thesaurus entry), often the same.
        Empty if ``lemma`` is learned itself, is not in WordNet under that part of speech, or nothing learned
        is related to it."""
        key = (lemma, upos)
        out = self._cache.get(key)
        if out is not None:
            return out
        out = ()
        pos = _WN_POS.get(upos)
        wn = self.lexicon.wordnet
        if lemma not in self.learned and pos is not None and wn is not None and lemma.isalpha() \
                and wn.synsets(lemma, pos):
            closest = frequent = None
            for _neg_count, k in self._candidates(pos):   # most frequent first
                r = self.lexicon.relation(lemma, k)
                if r not in RELATIONS:
                    continue
                rank = RELATIONS.index(r)
                if frequent is None and rank < RELATIONS.index("cousin"):
                    frequent = k
                if closest is None or rank < closest[0]:
                    closest = (rank, k)
                if closest[0] == 0 and frequent is not None:
                    break   # nothing closer, nor more frequent, can follow
            out = tuple(dict.fromkeys(x for x in (closest[1] if closest else None, frequent) if x))
        self._cache[key] = out
        return out
