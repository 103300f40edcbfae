"""Sentence segmentation learned from the corpus: where a monologue's sentences start.

People who type to a robot often leave punctuation out: "take the red one then put
it in the bin dont use ur left hand". spaCy's sentence boundaries follow
punctuation and its parser, and they miss most boundaries of such run-ons (a
quarter of the training monologues come out with too few sentences). The
grounder learns from the corpus's own sentences, one instruction unit each, and
MDCG's context (anaphora, "never mind", corrections) works between sentences,
so a run-on grounded as one sentence loses most of its meaning.

:class:`Segmenter` decides, at every gap between two whitespace-separated
tokens, whether a new sentence starts there. It is a logistic model over binary
features of the gap: the words and tags on both sides, punctuation before it,
how carefully the text is written, spaCy's own boundary, which dependency arcs
of spaCy's parse of the whole text cross it, and what the sentence it would end
already holds (words, a verb) and how much text follows. The weights are learned
from the corpus's segmentation by L2-regularised maximum likelihood (L-BFGS).
"""
from __future__ import annotations

import json
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np
import scipy.optimize
import scipy.sparse as sp

from .io import atomic_write_json

logger = logging.getLogger(__name__)

DEFAULT_SEGMENTER_PATH = Path(__file__).resolve().parent / "models" / "segmenter.json"
_END_PUNCT = {".", "!", "?", ";"}
_VERBS = {"VERB", "AUX"}
L2 = 1.0


def _bucket(n: int) -> str:
    return str(n) if n <= 3 else ("4-5" if n <= 5 else ("6-8" if n <= 8 else "9+"))


def gaps(doc) -> list[int]:
    """Token indices that may start a sentence: a word (not punctuation) after whitespace."""
    return [i for i in range(1, len(doc))
            if doc[i - 1].whitespace_ and not doc[i].is_punct and not doc[i].is_space]


@dataclass(frozen=True)
class _Layout:
    """What every gap of one doc reads, computed once per doc. Per token index i (the gap before
    token i): ``rightward[i]``/``leftward[i]`` are the labels of arcs from a word left of the gap to
    a head right of it, and from a word at or right of it to a head left of it; ``crossing[i]``
    counts the arcs over it; ``words[i]`` and ``verbs[i]`` count the words (not punctuation) and
    verbs before it."""

    rightward: list[set[str]]
    leftward: list[set[str]]
    crossing: list[int]
    words: list[int]
    verbs: list[int]


def _layout(doc) -> _Layout:
    n = len(doc)
    rightward: list[set[str]] = [set() for _ in range(n + 1)]
    leftward: list[set[str]] = [set() for _ in range(n + 1)]
    diff = [0] * (n + 2)
    words, verbs = [0], [0]
    for t in doc:
        words.append(words[-1] + (not t.is_punct))
        verbs.append(verbs[-1] + (t.pos_ in _VERBS))
        h = t.head.i
        if h == t.i or t.is_punct:
            continue
        lo, hi = min(h, t.i), max(h, t.i)
        diff[lo + 1] += 1
        diff[hi + 1] -= 1
        side = rightward if t.i < h else leftward
        for g in range(lo + 1, hi + 1):
            side[g].add(t.dep_)
    crossing, run = [], 0
    for i in range(n + 1):
        run += diff[i]
        crossing.append(run)
    return _Layout(rightward, leftward, crossing, words, verbs)


def gap_features(doc, i: int, style: str, layout: _Layout | None = None, last: int = 0) -> list[str]:
    """Binary features of the gap before token ``i`` of ``doc`` (a spaCy ``Doc`` of the whole text).
    ``style``: how carefully the text is written (:func:`writing_style`), which changes what an
    unmarked gap means. ``layout``: :func:`_layout` of ``doc`` (computed when not given). ``last``:
    where the sentence that the gap would end starts (the previous boundary), so a boundary can
    depend on what that sentence already holds."""
    lay = layout if layout is not None else _layout(doc)
    t, prev = doc[i], doc[i - 1]
    nxt = doc[i + 1] if i + 1 < len(doc) else None
    w, pw = t.lower_, prev.lower_
    nw = nxt.lower_ if nxt is not None else "</s>"
    f = ["bias", f"mode={style}", f"w={w}", f"pw={pw}", f"nw={nw}", f"p={t.pos_}", f"pp={prev.pos_}",
         f"np={nxt.pos_ if nxt is not None else '</s>'}", f"pw|w={pw}|{w}", f"w|nw={w}|{nw}",
         f"pp|p={prev.pos_}|{t.pos_}", f"p|dep={t.pos_}|{t.dep_}", f"cross={_bucket(lay.crossing[i])}",
         f"{style}|w={w}", f"{style}|pp|p={prev.pos_}|{t.pos_}"]
    if prev.text in _END_PUNCT:
        f.append("prev_end")
    elif prev.text == ",":
        f += ["prev_comma", f"prev_comma|w={w}", f"{style}|prev_comma"]
    else:
        f.append(f"{style}|no_punct")
    if t.is_sent_start:
        f.append("spacy_start")
        f.append(f"{style}|spacy_start")
    if t.head.i >= i and t.left_edge.i == i:
        f.append("opens_subtree")
    for dep in lay.rightward[i]:
        f.append(f"xr={dep}")
    for dep in lay.leftward[i]:
        f.append(f"xl={dep}")
    since = lay.words[i] - lay.words[last]
    after = lay.words[-1] - lay.words[i]
    verb_since = lay.verbs[i] > lay.verbs[last]
    verb_ahead = lay.verbs[min(i + 6, len(doc))] > lay.verbs[i]
    f += [f"since={_bucket(since)}", f"after={_bucket(after)}",
          f"verbs={'y' if verb_since else 'n'}{'y' if verb_ahead else 'n'}",
          f"verbs|w={'y' if verb_since else 'n'}|{w}"]
    return f


def writing_style(doc) -> str:
    """``P`` when sentence-final punctuation occurs before the end of the text (sentences are
    marked), ``F`` when the text is written with care but has one such mark at most (a capital
    first letter or a final stop: likely one sentence), ``U`` otherwise (chat style)."""
    words = [t for t in doc if not t.is_punct and not t.is_space]
    if not words:
        return "U"
    last = words[-1].i
    if any(t.text in _END_PUNCT and t.i < last for t in doc):
        return "P"
    if words[0].text[:1].isupper() or any(t.text in _END_PUNCT for t in doc):
        return "F"
    return "U"


@dataclass(frozen=True)
class Segmenter:
    """Learned sentence boundaries. ``weights`` maps feature names to log-odds of a boundary."""

    weights: dict[str, float]
    meta: dict[str, Any] = field(default_factory=dict)

    def starts(self, doc) -> list[int]:
        """Token indices where a sentence starts (token 0 always does)."""
        style, layout = writing_style(doc), _layout(doc)
        out = [0]
        for i in gaps(doc):
            z = sum(self.weights.get(f, 0.0) for f in gap_features(doc, i, style, layout, out[-1]))
            if z > 0.0:
                out.append(i)
        return out

    def spans(self, doc) -> list[tuple[int, int]]:
        """Character spans ``[start, end)`` of the sentences of ``doc``, without edge whitespace;
        a piece with no word (only punctuation) joins the sentence before it."""
        starts = self.starts(doc) + [len(doc)]
        pieces = [[t for t in doc[a:b] if not t.is_space] for a, b in zip(starts, starts[1:])]
        spans: list[tuple[int, int]] = []
        for toks in pieces:
            if not toks:
                continue
            span = (toks[0].idx, toks[-1].idx + len(toks[-1].text))
            if spans and all(t.is_punct for t in toks):
                spans[-1] = (spans[-1][0], span[1])
            else:
                spans.append(span)
        return spans

    def to_json(self) -> dict[str, Any]:
        return {"kind": "lang2ltl.segmenter", "version": 1, "meta": self.meta,
                "weights": {k: round(v, 6) for k, v in sorted(self.weights.items())}}

    def save(self, path: str | Path) -> Path:
        return atomic_write_json(path, self.to_json(), indent=None)

    @classmethod
    def load(cls, path: str | Path) -> "Segmenter":
        data = json.loads(Path(path).read_text())
        if data.get("kind") != "lang2ltl.segmenter":
            raise ValueError(f"{path}: not a lang2ltl segmenter file")
        return cls({k: float(v) for k, v in data["weights"].items()}, data.get("meta", {}))


def labelled_gaps(nlp, texts_and_starts: Iterable[tuple[str, Sequence[int]]]
                  ) -> tuple[list[list[str]], list[int]]:
    """Features and labels of every gap: ``texts_and_starts`` gives each text with the character
    offsets where its sentences start (the corpus's segmentation)."""
    feats: list[list[str]] = []
    labels: list[int] = []
    items = list(texts_and_starts)
    for (text, starts), doc in zip(items, nlp.pipe(t for t, _ in items)):
        starts = set(starts)
        style, layout = writing_style(doc), _layout(doc)
        last = 0  # the gold previous boundary (teacher forcing)
        for i in gaps(doc):
            feats.append(gap_features(doc, i, style, layout, last))
            labels.append(1 if doc[i].idx in starts else 0)
            if labels[-1]:
                last = i
    return feats, labels


def fit(feats: Sequence[Sequence[str]], labels: Sequence[int], l2: float = L2,
        min_count: int = 2) -> dict[str, float]:
    """L2-regularised logistic regression (L-BFGS); features seen fewer than ``min_count`` times
    are left out so they cannot memorise single examples. The bias is not regularised."""
    counts: dict[str, int] = {}
    for fl in feats:
        for f in set(fl):
            counts[f] = counts.get(f, 0) + 1
    names = sorted(f for f, c in counts.items() if c >= min_count or f == "bias")
    index = {f: k for k, f in enumerate(names)}
    rows, cols = [], []
    for r, fl in enumerate(feats):
        for c in {index[f] for f in fl if f in index}:
            rows.append(r)
            cols.append(c)
    X = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(feats), len(names)))
    y = np.asarray(labels, dtype=float)
    reg = np.full(len(names), l2)
    reg[index["bias"]] = 0.0

    def objective(w: np.ndarray) -> tuple[float, np.ndarray]:
        z = X @ w
        # log(1 + e^z) - y z, stably
        loss = np.logaddexp(0.0, z) - y * z
        p = 0.5 * (1.0 + np.tanh(0.5 * z))
        grad = X.T @ (p - y) + reg * w
        return float(loss.sum() + 0.5 * np.dot(reg * w, w)), grad

    res = scipy.optimize.minimize(objective, np.zeros(len(names)), jac=True, method="L-BFGS-B",
                                  options={"maxiter": 500})
    return {f: float(res.x[k]) for f, k in index.items() if abs(res.x[k]) > 1e-6}


def train_segmenter(entries: Iterable, nlp, l2: float = L2) -> Segmenter:
    """A segmenter learned from corpus entries' own sentence boundaries."""
    entries = list(entries)
    items = [(e.text, [s.span[0] for s in e.sentences]) for e in entries]
    feats, labels = labelled_gaps(nlp, items)
    weights = fit(feats, labels, l2)
    meta = {"entries": len(entries), "gaps": len(labels), "boundaries": int(sum(labels)), "l2": l2,
            "features": len(weights)}
    logger.info("segmenter: %d gaps, %d boundaries, %d features", len(labels), sum(labels), len(weights))
    return Segmenter(weights, meta)


def boundary_scores(pred: Sequence[Sequence[tuple[int, int]]], gold: Sequence[Sequence[tuple[int, int]]]
                    ) -> dict[str, float]:
    """Precision, recall and F1 of sentence starts after the first, and the share of texts
    segmented exactly as the gold."""
    tp = fp = fn = exact = 0
    for p, g in zip(pred, gold):
        ps, gs = {s for s, _ in p[1:]}, {s for s, _ in g[1:]}
        tp += len(ps & gs)
        fp += len(ps - gs)
        fn += len(gs - ps)
        exact += [s for s, _ in p] == [s for s, _ in g]
    prec = tp / (tp + fp) if tp + fp else 1.0
    rec = tp / (tp + fn) if tp + fn else 1.0
    f1 = 2 * prec * rec / (prec + rec) if prec + rec else 0.0
    return {"precision": prec, "recall": rec, "f1": f1, "exact": exact / max(1, len(gold)),
            "texts": len(gold)}
