"""Training examples as integer feature rows, and the bulk datasets the objective reads.

Training emits millions of (phrase, candidate) correspondences, each with a few dozen binary features
named by strings. They are stored here as ids into one :class:`Vocabulary` in flat arrays, not as lists
of strings: forked workers hand their examples back as a few arrays, merging them is a renumbering, and
indexing them into the sparse matrices of :class:`~lang2ltl.model.Dataset` is a handful of array
operations instead of a Python loop over every feature.
"""
from __future__ import annotations

import random
from array import array
from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np
import scipy.sparse as sp

from .model import Dataset


class Vocabulary:
    """Feature names to ids, in order of first sight."""

    def __init__(self) -> None:
        self.ids: dict[str, int] = {}
        self._names: list[str] = []

    def id(self, name: str) -> int:
        ids = self.ids
        return ids.setdefault(name, len(ids))

    @property
    def names(self) -> list[str]:
        """The names by id (the dict keeps them in order of first sight)."""
        if len(self._names) != len(self.ids):
            self._names = list(self.ids)
        return self._names

    def __len__(self) -> int:
        return len(self.ids)

    def mask(self, prefixes: tuple[str, ...]) -> np.ndarray:
        """Per id: whether its name starts with one of ``prefixes``."""
        return np.fromiter((n.startswith(prefixes) for n in self.names), dtype=bool, count=len(self))


class FeatureRows:
    """Rows of distinct feature ids: row ``i`` is ``ids[ptr[i]:ptr[i + 1]]``. Appended to while
    examples are built, then read as arrays (:meth:`arrays`)."""

    def __init__(self, ptr: np.ndarray | None = None, ids: np.ndarray | None = None) -> None:
        self._ptr = array("q", [0])
        self._ids = array("i")
        if ptr is not None:
            self._ptr = array("q")
            self._ptr.frombytes(np.ascontiguousarray(ptr, dtype=np.int64).tobytes())
        if ids is not None:
            self._ids.frombytes(np.ascontiguousarray(ids, dtype=np.int32).tobytes())

    def add(self, vocab: Vocabulary, names: Iterable[str]) -> None:
        ids = vocab.ids
        self._ids.extend({ids.setdefault(n, len(ids)) for n in names})
        self._ptr.append(len(self._ids))

    def add_rows(self, other: "FeatureRows") -> None:
        """``other``'s rows appended (ids of the same vocabulary)."""
        end = self._ptr[-1]
        self._ids.extend(other._ids)
        self._ptr.extend(end + p for p in other._ptr[1:])

    def __len__(self) -> int:
        return len(self._ptr) - 1

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(ptr, ids) as int64 and int32 arrays (views of the stored buffers)."""
        return np.frombuffer(self._ptr, dtype=np.int64), np.frombuffer(self._ids, dtype=np.int32)

    def row(self, i: int) -> np.ndarray:
        ptr, ids = self.arrays()
        return ids[ptr[i]:ptr[i + 1]]

    def names(self, vocab: Vocabulary, i: int) -> list[str]:
        """Row ``i``'s feature names, sorted (for tests and debugging)."""
        return sorted(vocab.names[j] for j in self.row(i))

    def without(self, drop: np.ndarray) -> "FeatureRows":
        """The rows without the ids ``drop`` (a boolean mask over the vocabulary) marks."""
        ptr, ids = self.arrays()
        keep = ~drop[ids] if len(drop) else np.ones(len(ids), dtype=bool)
        kept = np.concatenate([[0], np.cumsum(keep)])
        return FeatureRows(kept[ptr], ids[keep])

    def __getstate__(self):
        return self.arrays()

    def __setstate__(self, state) -> None:
        self.__init__(*state)


@dataclass
class Examples:
    """The correspondences of one training round: one row of linguistic features per phrase (or
    simulated-unseen copy of a phrase), and per phrase its candidates' symbol features and labels, and
    its rule candidates' (HDCG's first pass). Ids are in ``vocab``."""

    vocab: Vocabulary = field(default_factory=Vocabulary)
    ling: FeatureRows = field(default_factory=FeatureRows)
    cands: FeatureRows = field(default_factory=FeatureRows)
    #: Per phrase row: its candidates' rows are ``cand_ptr[i]:cand_ptr[i + 1]``.
    cand_ptr: list[int] = field(default_factory=lambda: [0])
    labels: list[int] = field(default_factory=list)
    rule_cands: FeatureRows = field(default_factory=FeatureRows)
    rule_ptr: list[int] = field(default_factory=lambda: [0])
    rule_labels: list[int] = field(default_factory=list)
    #: Per phrase row: true symbols among its candidates (the cardinality factor's label) and true symbols
    #: the generator could not produce.
    counts: list[int] = field(default_factory=list)
    missed: list[int] = field(default_factory=list)
    #: (sentence index, phrase id) -> row of that phrase's own (not simulated-unseen) examples.
    row_of: dict[tuple[int, str], int] = field(default_factory=dict)
    #: Rows of an earlier round whose examples this round would repeat exactly.
    repeats: list[int] = field(default_factory=list)
    unreachable: int = 0
    positives: int = 0
    unaligned_spans: int = 0
    phrases: int = 0

    def __len__(self) -> int:
        return len(self.ling)

    def add_phrase(self, ling: Iterable[str], cands: Sequence[Iterable[str]], labels: Sequence[int],
                   count: int, missed: int) -> int:
        """A phrase row with its candidates; returns the row."""
        row = len(self.ling)
        self.ling.add(self.vocab, ling)
        for feats in cands:
            self.cands.add(self.vocab, feats)
        self.cand_ptr.append(len(self.cands))
        self.labels.extend(labels)
        self.counts.append(count)
        self.missed.append(missed)
        return row

    def rule_block(self, cands: Sequence[Iterable[str]]) -> FeatureRows:
        """Rule candidates as rows of this vocabulary, for :meth:`add_rules`: phrases of the same words have
        the same rule candidates (the first pass's dozens per phrase are most of all candidate rows), so
        callers keep the blocks by words and intern each only once."""
        block = FeatureRows()
        for feats in cands:
            block.add(self.vocab, feats)
        return block

    def add_rules(self, block: FeatureRows, labels: Sequence[int]) -> None:
        """The rule candidates of the last phrase row (a :meth:`rule_block` of these examples)."""
        self.rule_cands.add_rows(block)
        self.rule_ptr.append(len(self.rule_cands))
        self.rule_labels.extend(labels)

    def without(self, prefixes: tuple[str, ...]) -> "Examples":
        """The examples without the linguistic and candidate features whose names start with ``prefixes``
        (ablations; the rule candidates keep theirs)."""
        drop = self.vocab.mask(prefixes)
        out = Examples(**{k: getattr(self, k) for k in self.__dataclass_fields__})
        out.ling, out.cands = self.ling.without(drop), self.cands.without(drop)
        return out


def merge(parts: Sequence[Examples], vocab: Vocabulary | None = None) -> Examples:
    """The examples of consecutive chunks of sentences as one, in ``vocab`` (a new one by default, or an
    earlier round's, which then grows)."""
    vocab = vocab if vocab is not None else Vocabulary()
    out = Examples(vocab=vocab)
    remaps = [np.fromiter((vocab.id(n) for n in part.vocab.names), dtype=np.int64, count=len(part.vocab))
              for part in parts]
    base = cbase = rbase = 0
    for part in parts:
        out.cand_ptr += [p + cbase for p in part.cand_ptr[1:]]
        out.rule_ptr += [p + rbase for p in part.rule_ptr[1:]]
        for name in ("labels", "rule_labels", "counts", "missed", "repeats"):
            getattr(out, name).extend(getattr(part, name))
        out.row_of.update({key: r + base for key, r in part.row_of.items()})
        for name in ("unreachable", "positives", "unaligned_spans", "phrases"):
            setattr(out, name, getattr(out, name) + getattr(part, name))
        base, cbase, rbase = base + len(part.ling), cbase + len(part.cands), rbase + len(part.rule_cands)
    out.ling, out.cands, out.rule_cands = (_joined([getattr(part, rows) for part in parts], remaps)
                                           for rows in ("ling", "cands", "rule_cands"))
    return out


def _joined(rows: Sequence[FeatureRows], remaps: Sequence[np.ndarray]) -> FeatureRows:
    """The rows one after another, each part's ids renumbered through its remap (one copy of each array)."""
    ptrs, ids, end = [np.zeros(1, dtype=np.int64)], [], 0
    for part, remap in zip(rows, remaps):
        p, i = part.arrays()
        ptrs.append(p[1:] + end)
        ids.append(remap[i].astype(np.int32))
        end += int(p[-1])
    return FeatureRows(np.concatenate(ptrs), np.concatenate(ids) if ids else None)


def linguistic_index(ex: Examples, min_count: int) -> dict[str, int]:
    """The linguistic features in at least ``min_count`` phrase rows (a repeated row counting once more
    for every repeat), sorted by name, after ``bias`` (always column 0)."""
    ptr, ids = ex.ling.arrays()
    counts = np.bincount(ids, minlength=len(ex.vocab)).astype(np.int64)
    if ex.repeats:
        times = np.bincount(np.asarray(ex.repeats, dtype=np.int64), minlength=len(ex.ling))
        counts += np.bincount(ids, weights=np.repeat(times, np.diff(ptr)), minlength=len(ex.vocab)).astype(np.int64)
    index = {"bias": 0}
    for n in sorted(ex.vocab.names[i] for i in np.flatnonzero(counts >= max(min_count, 1))):
        if n not in index:
            index[n] = len(index)
    return index


def symbol_index(vocab: Vocabulary, rows: FeatureRows, known: Iterable[str] = ()) -> dict[str, int]:
    """Every feature the rows use (and ``known``), sorted, ``bias`` left out."""
    _, ids = rows.arrays()
    feats = set(known) | {vocab.names[i] for i in np.unique(ids)}
    feats.discard("bias")
    return {f: i for i, f in enumerate(sorted(feats))}


def columns(vocab: Vocabulary, index: dict[str, int]) -> np.ndarray:
    """Per vocabulary id: its column in ``index``, or -1."""
    out = np.full(len(vocab), -1, dtype=np.int64)
    for n, j in index.items():
        i = vocab.ids.get(n)
        if i is not None:
            out[i] = j
    return out


def _matrix(rows: FeatureRows, cols: np.ndarray, n_cols: int, select: np.ndarray | None = None) -> sp.csr_matrix:
    """Rows (those ``select`` lists, by default all) x columns, 0/1, indices sorted within each row."""
    ptr, ids = rows.arrays()
    if select is not None:
        lens = np.diff(ptr)[select]
        starts = ptr[:-1][select]
        ptr = np.concatenate([[0], np.cumsum(lens)])
        ids = ids[np.repeat(starts - ptr[:-1], lens) + np.arange(ptr[-1])]
    c = cols[ids]
    keep = c >= 0
    indptr = np.concatenate([[0], np.cumsum(keep)])[ptr]
    M = sp.csr_matrix((np.ones(int(keep.sum())), c[keep].astype(np.int32), indptr), shape=(len(ptr) - 1, n_cols))
    M.sort_indices()   # a row's ids are distinct, so are its columns: sorting is all that is left
    return M


def to_dataset(ex: Examples, ling: dict[str, int], sym: dict[str, int], negative_rate: float = 1.0,
               rng: random.Random | None = None, rules: bool = False) -> Dataset:
    """The examples (their rule candidates, with ``rules``) in bulk form. Negatives are kept with
    probability ``negative_rate``, drawn from ``rng`` in candidate order, and then weigh 1/rate."""
    cand_rows, ptr, labels = ((ex.rule_cands, ex.rule_ptr, ex.rule_labels) if rules
                              else (ex.cands, ex.cand_ptr, ex.labels))
    y = np.asarray(labels, dtype=float)
    phrase = np.repeat(np.arange(len(ptr) - 1), np.diff(np.asarray(ptr, dtype=np.int64)))
    weight = np.ones(len(y))
    select = None
    if negative_rate < 1.0:
        rng = rng if rng is not None else random.Random(0)
        neg = np.flatnonzero(y == 0)
        draws = np.fromiter((rng.random() for _ in range(len(neg))), dtype=float, count=len(neg))
        keep = np.ones(len(y), dtype=bool)
        keep[neg[draws > negative_rate]] = False
        weight[neg] = 1.0 / negative_rate
        select = np.flatnonzero(keep)
        y, phrase, weight = y[select], phrase[select], weight[select]
    L = _matrix(ex.ling, columns(ex.vocab, ling), len(ling))
    Q = _matrix(cand_rows, columns(ex.vocab, sym), len(sym), select)
    return Dataset(L, Q, phrase.astype(np.int64), y, weight)
