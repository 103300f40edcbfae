"""Inference: beam search over correspondence variables, bottom-up over each phrase tree.

Four variants (README, "Grounding"):

* ``dcg``: flat DCG, the baseline. The monologue is one tree under an implicit
  root: no sentence-by-sentence context, and every phrase's space holds the
  whole monologue's objects.
* ``hdcg``: a first pass over rule symbols (colours, types, kinds a phrase
  admits) prunes the second pass's candidates.
* ``mdcg``: sentence by sentence, with context ``Phi^C_i = G(Phi^C_{i-1},
  Phi_{i-1,root})`` (:mod:`lang2ltl.discourse`), so "it" and "the same bin"
  resolve and "never mind" cancels.
* ``hmdcg``: both (the default).

For each phrase the search combines the k best hypotheses of its children (in
order of their joint log-probability), generates the phrase's candidates from
each combination, scores them, and enumerates the k best assignments of the
phrase's binary correspondence variables exactly: flipping variable i from its
most likely value costs ``|z_i|`` in log-probability, so the k cheapest flip
sets are found with a heap over sorted costs. Hypotheses are ranked by total
log-probability; the beam width bounds them per phrase.
"""
from __future__ import annotations

import contextlib
import functools
import gc
import heapq
import itertools
import math
import time
from array import array
from dataclasses import dataclass, field, replace
from typing import Iterable, Iterator, Sequence

import numpy as np

from .backoff import MIN_COUNT, Backoff
from .candidates import (INSTRUCTION_KINDS, RULE_FAMILIES, Admissible, BaseFeatureCache, Candidate, ComposedSymbols,
                         Generator, PhraseLexicon, Source, WorldFeatures)
from .discourse import Context, advance
from .features import PhraseView, phrase_views
from .groundings import Groundings, PhraseGrounding, SentenceGroundings
from .lexicon import Lexicon, load_lexicon
from .model import Model, grouped_row_sums, log_sigmoid
from .parse import Parse, Parser, Sentence
from .symbols import COMPOSITE_KINDS, MARKER_KINDS, Symbol
from .symbols import INSTRUCTION_KINDS as GOAL_KINDS
from .world import World

MODES = ("dcg", "hdcg", "mdcg", "hmdcg")
DEFAULT_BEAM = 3
#: First-pass confidence needed before a family restricts the second pass, and the admit threshold.
RULE_CONFIDENT = 0.6
RULE_ADMIT = 0.05


@dataclass(frozen=True)
class Hyp:
    """A hypothesis for a subtree: groundings of every phrase in it and their log-probability."""

    logp: float
    ground: tuple[tuple[str, frozenset[Symbol]], ...]
    probs: tuple[tuple[str, tuple[tuple[Symbol, float], ...]], ...] = ()

    def groundings(self) -> dict[str, frozenset[Symbol]]:
        return dict(self.ground)


@dataclass
class SentenceResult:
    sentence: Sentence
    root: frozenset[Symbol]
    phrases: dict[str, frozenset[Symbol]]
    probs: dict[str, dict[Symbol, float]]
    logp: float
    factor_evaluations: int
    ground_ms: float


def with_instruction_belief(log_count: np.ndarray, p_instruction: float) -> np.ndarray:
    """The root's cardinality factor times the first pass's belief that the sentence says something
    to do: a product of two experts on "nothing to do", renormalized. The count factor sees only
    words ("would you be so kind as to ..." has the head of "that's all"); the first pass has
    weighed every word of the sentence for which instruction kinds it uses."""
    p = min(max(p_instruction, 1e-3), 1 - 1e-3)
    out = np.array(log_count, dtype=float)
    out[0] += math.log(1 - p)
    out[1:] += math.log(p)
    m = out.max()
    return out - (m + math.log(np.exp(out - m).sum()))


def kbest_assignments(logits: np.ndarray, k: int, log_count: np.ndarray | None = None
                      ) -> list[tuple[float, frozenset[int]]]:
    """The k most probable assignments of a phrase's binary variables, exactly.

    Without a count factor the variables are independent: the score of a set S
    of true variables is ``C + sum_{i in S} z_i`` with ``C = sum_i log sigmoid(-z_i)``.
    The cardinality factor adds ``log pi(|S|)`` (buckets 0, 1, 2, 3+). For each
    size the best sets are the highest-logit ones; a best-first search over
    rank tuples enumerates each size's sets in order, and a heap merges sizes.
    Returns (log-probability, indices set to 1), best first.
    """
    zl = np.asarray(logits, dtype=float).tolist()  # Python floats: the same doubles, without numpy scalar overhead
    return _kbest(zl, k, None if log_count is None else [float(x) for x in log_count])


#: How many of a root's best assignments :func:`root_kbest` looks through for well-formed ones.
ROOT_LOOKAHEAD = 64


def root_kbest(zl: list[float], k: int, lc: list[float] | None, cands: Sequence[Candidate]
               ) -> list[tuple[float, frozenset[int]]]:
    """:func:`_kbest` of a sentence's root, without the assignments that are not well-formed goals:
    - temporal markers alone: "then" orders a sentence's goals after the last one's, and with no goal it
      says nothing the spec could use;
    - an instruction together with one that contains it ("place r2" and "first place r2, then place b3"):
      the same goal said twice.
    No sentence of the corpus means either. The best ``k + ROOT_LOOKAHEAD`` assignments are looked
    through, so the result is exact unless more ill-formed ones than that come first; then the best
    ill-formed ones are repaired (the contained instruction, the lone markers dropped) and scored."""
    markers = frozenset(i for i, c in enumerate(cands) if c.symbol.kind in MARKER_KINDS)
    inside = _nested_pairs(cands)
    if not markers and not inside:
        return _kbest(zl, k, lc)
    # usually a few more than k suffice: only then is the whole look-ahead enumerated
    for want in (k + 2 ** min(len(markers), 3) + (3 if inside else 0), k + ROOT_LOOKAHEAD):
        found = _kbest(zl, want, lc)
        kept = [(lp, chosen) for lp, chosen in found if _well_formed(chosen, markers, inside)]
        if len(kept) >= k or len(found) < want:
            return kept[:k]
    have = {chosen for _, chosen in kept}
    for _, chosen in found:
        fixed = frozenset(chosen - {i for i, j in inside if i in chosen and j in chosen})
        if fixed and fixed <= markers:
            fixed = frozenset()
        if fixed not in have:
            have.add(fixed)
            kept.append((_assignment_logp(zl, lc, fixed), fixed))
    return sorted(kept, key=lambda x: -x[0])[:k]


def _well_formed(chosen: frozenset[int], markers: frozenset[int], inside: Sequence[tuple[int, int]]) -> bool:
    if chosen and chosen <= markers:
        return False
    return not any(i in chosen and j in chosen for i, j in inside)


def _assignment_logp(zl: list[float], lc: list[float] | None, chosen: frozenset[int]) -> float:
    """The log-probability :func:`_kbest` gives the assignment ``chosen``."""
    prior = 0.0 if lc is None else lc[min(len(chosen), len(lc) - 1)]
    return _all_false_logp(zl) + sum(zl[i] for i in sorted(chosen, key=zl.__getitem__, reverse=True)) + prior


def _nested_pairs(cands: Sequence[Candidate]) -> list[tuple[int, int]]:
    """(i, j) for every candidate i whose symbol occurs strictly inside candidate j's (instructions only)."""
    at = {c.symbol: i for i, c in enumerate(cands) if c.symbol.kind in GOAL_KINDS}
    if len(at) < 2:
        return []
    out = []
    for j, c in enumerate(cands):
        if c.symbol.kind not in COMPOSITE_KINDS:   # only these hold an instruction inside
            continue
        walk = c.symbol.walk()
        next(walk)
        out += [(at[sub], j) for sub in walk if sub in at]
    return out


def _all_false_logp(zl: list[float]) -> float:
    """The log-probability of every variable false: the sum of log_sigmoid(-x), inlined (the same
    expressions, in the same order)."""
    log1p, exp = math.log1p, math.exp
    return float(sum([-log1p(exp(x)) if x < 0 else -x - log1p(exp(-x)) for x in zl]))


def _kbest(zl: list[float], k: int, lc: list[float] | None) -> list[tuple[float, frozenset[int]]]:
    """:func:`kbest_assignments` of the logits ``zl`` and count log-probabilities ``lc`` as Python floats."""
    n = len(zl)
    const = _all_false_logp(zl)
    # np.argsort(-z, kind="stable") and np.cumsum(z[order]) in Python: descending with ties in index order
    # (a reversed sort is stable), and the same sequential additions.
    order = sorted(range(n), key=zl.__getitem__, reverse=True)
    zs = [zl[i] for i in order]
    prefix = [0.0, *itertools.accumulate(zs)]
    if lc is None:
        priors = [0.0] * (n + 1)
    elif n < len(lc):
        priors = lc[:n + 1]
    else:  # lc[min(m, len(lc) - 1)] for every size m
        priors = lc + [lc[-1]] * (n + 1 - len(lc))

    # Each size's best set is (0, ..., m-1); it stands in the heap as () until popped. () orders before
    # every other rank tuple of its size, as (0, ..., m-1) does, so the heap pops in the same order.
    heap: list[tuple[float, int, tuple[int, ...]]] = [(-(const + pm + qm), m, ())
                                                      for m, pm, qm in zip(range(n + 1), prefix, priors)]
    heapq.heapify(heap)
    out: list[tuple[float, frozenset[int]]] = []
    seen: set[tuple[int, ...]] = set()
    while heap and len(out) < k:
        neg, m, ranks = heapq.heappop(heap)
        if len(ranks) != m:
            ranks = tuple(range(m))
        if ranks in seen:
            continue
        seen.add(ranks)
        out.append((-neg, frozenset(order[r] for r in ranks)))
        for j in range(m):  # move one chosen rank one step down, keeping the tuple sorted
            nxt = ranks[j] + 1
            if nxt < n and (j == m - 1 or nxt < ranks[j + 1]):
                child = ranks[:j] + (nxt,) + ranks[j + 1:]
                if child not in seen:
                    score = -neg - zs[ranks[j]] + zs[nxt]
                    heapq.heappush(heap, (-score, m, child))
    return out


def learned_lemmas(model: Model) -> dict[str, int]:
    """Lemmas the model has weights for (``l=`` features), with their training counts (a lemma the vocabulary
    lists under no word, as spaCy lemmatizes by context, counts as just often enough to stand in)."""
    counts: dict[str, int] = {}
    for _w, (c, lemma) in model.meta.get("vocabulary", {}).items():
        counts[lemma] = counts.get(lemma, 0) + int(c)
    return {f[2:]: counts.get(f[2:], MIN_COUNT) for f in model.ling if f.startswith("l=")}


class Grounder:
    """Grounds parsed sentences with a trained :class:`Model`."""

    def __init__(self, model: Model, beam: int = DEFAULT_BEAM, mode: str = "hmdcg", lexicon: Lexicon | None = None):
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}")
        self.model = model
        self.beam = max(1, int(beam))
        self.mode = mode
        self.lexicon = lexicon if lexicon is not None else load_lexicon()
        self._lex_cache: dict = {}
        self._base_cache = BaseFeatureCache()
        self._composed = ComposedSymbols()
        self._world_cache: dict[int, WorldFeatures] = {}
        self._phrase_cache: dict[tuple[str, ...], tuple] = {}
        self._adm_cache: dict[tuple, Admissible] = {}
        self._rank: tuple[dict[str, int], np.ndarray] | None = None
        self._rule_fixed: dict[str, list[list[int]]] = {}
        self._rule_id_cache: dict[tuple[str, str], list[list[int]]] = {}
        self._rule_row: tuple[np.ndarray, list[float]] | None = None
        self.factor_evaluations = 0
        _sum_mode()  # checked once per process, before any sentence is timed

    @property
    def speller(self):
        sp = getattr(self, "_speller", None)
        if sp is None:
            from .spelling import Speller
            sp = self._speller = Speller(self.model.meta.get("vocabulary", {}), self.lexicon)
        return sp

    @functools.cached_property
    def backoff(self) -> Backoff | None:
        """Stand-ins for words the model never learned (None without a lexicon)."""
        if self.lexicon is not None and self.lexicon.wordnet is not None:
            return Backoff(learned_lemmas(self.model), self.lexicon)
        return None

    @property
    def hierarchical(self) -> bool:
        return self.mode in ("hdcg", "hmdcg")

    @property
    def contextual(self) -> bool:
        return self.mode in ("mdcg", "hmdcg")

    def world_features(self, world: World) -> WorldFeatures:
        key = id(world)
        if key not in self._world_cache:
            self._world_cache = {key: WorldFeatures(world, self._composed)}
        return self._world_cache[key]

    # -------------------------------------------------------------- one sentence
    def ground_sentence(self, sent: Sentence, world: World, ctx: Context, first: bool = False,
                        extra_sources: Sequence[Source] = ()) -> SentenceResult:
        """Ground one sentence. When a pronoun follows other noun phrases of the same sentence
        ("pick up the blue one and hold it"), a second pass gives every phrase the first pass's
        groundings of the phrases before it, so "it" can find its antecedent in the sentence."""
        t0 = time.perf_counter()
        evals0 = self.factor_evaluations
        with _fewer_young_collections():
            sent, best, reparse_ms = self._ground_sentence(sent, world, ctx, first, extra_sources)
        phrases = best.groundings()
        probs = {pid: dict(pp) for pid, pp in best.probs}
        return SentenceResult(sent, phrases[sent.root.id], phrases, probs, best.logp,
                              self.factor_evaluations - evals0, (time.perf_counter() - t0) * 1000 - reparse_ms)

    def ground_below_root(self, sent: Sentence, world: World, ctx: Context, first: bool = False
                          ) -> dict[str, frozenset[Symbol]]:
        """The groundings of the phrases under the root, the root itself left unsearched: each of the root's
        children keeps its own best hypothesis (the root would have picked the best combination with its
        own candidates). Training's second round needs no more: its examples read only the predicted
        groundings of a phrase's descendants and of earlier phrases, never a root's, and the root's search
        is the costliest of a sentence's."""
        with _fewer_young_collections():
            _, best, _ = self._ground_sentence(sent, world, ctx, first, (), search_root=False)
        out = best.groundings()
        out.pop(sent.root.id, None)
        return out

    def _ground_sentence(self, sent: Sentence, world: World, ctx: Context, first: bool,
                         extra_sources: Sequence[Source], search_root: bool = True) -> tuple[Sentence, Hyp, float]:
        """:meth:`ground_sentence`'s search: the repaired sentence, its root's best hypothesis and the repair's
        parse time (ms). Without ``search_root``, the root's hypothesis only merges its children's best."""
        # "rigth", "ur", "pls" are read as "right", "your", "please", and the sentence is parsed again with
        # them (same text and spans): the result's phrases are those of the repaired parse. That second
        # parse is parsing: it is added to the sentence's parse_ms and left out of ground_ms.
        said_parse_ms = sent.parse_ms
        sent = self.speller.fix(sent)
        reparse_ms = sent.parse_ms - said_parse_ms
        views = phrase_views(sent, self.lexicon, first, self.backoff)
        two_pass = needs_local(sent)
        # What both passes share: each phrase's scores, lexicon and first-pass admissible set, and, when
        # there is a second pass, the candidates and logits of every phrase it regenerates from exactly
        # the same inputs (children's groundings, earlier and later sources).
        shared = _Shared(views, {} if two_pass else None)
        first_pass = self._search(sent, world, ctx, first, extra_sources, None, shared, search_root)
        if two_pass:
            best = first_pass[sent.root.id][0].groundings()
            local = local_sources(sent, views, best)
            hyps = self._search(sent, world, ctx, first, extra_sources, local, shared, search_root)
        else:
            hyps = first_pass
        return sent, hyps[sent.root.id][0], reparse_ms

    def _search(self, sent: Sentence, world: World, ctx: Context, first: bool, extra_sources: Sequence[Source],
                local: dict[str, list[Source]] | None, shared: "_Shared | None" = None,
                search_root: bool = True) -> dict[str, list[Hyp]]:
        """One bottom-up pass. ``shared`` carries what does not depend on the pass (per phrase: its scores,
        lexicon, admissible set, where its descendants' groundings come from) and, if it has a ``generated``
        dict, the candidates and logits already computed for the same inputs (within one sentence, whose
        world, context and extra sources are fixed). Without ``search_root``, the root grounds to nothing and
        its one hypothesis is its children's best combination."""
        if shared is None:
            shared = _Shared(phrase_views(sent, self.lexicon, first, self.backoff), {})
        wf = self.world_features(world)
        views = shared.views
        ctx_used = ctx if self.contextual else Context()
        extra = list(extra_sources)
        generated = shared.generated
        beam = self.beam
        hyps: dict[str, list[Hyp]] = {}
        rank_of = self._sym_rank()[0]
        for p in sent.bottom_up():
            pid = p.id
            if not search_root and p.parent is None:
                hyps[pid] = [_merged_hyp(_child_combos([hyps[c] for c in p.children], 1)[0], pid)]
                continue
            info = shared.phrases.get(pid)
            if info is None:
                info = shared.phrases[pid] = self._phrase_info(sent, views, p, shared)
            view, ranked, lc, plex, adm, plan, later, memo = info
            combos = _child_combos([hyps[c] for c in p.children], beam)
            sib = shared.sibling_sources(sent, views, later, hyps)
            loc = (local or {}).get(pid, ())
            static_key = (tuple(loc), tuple(sib)) if generated is not None else None
            is_root = p.parent is None
            # Logits are kept by feature set only where candidates will repeat.
            keep = memo if generated is not None or len(combos) > 1 else None
            scored: list[tuple[float, int, frozenset[Symbol], tuple]] = []
            merges = []
            # Only the root's best hypothesis is read, a phrase's ``beam`` best otherwise; a combination's
            # hypotheses score at most its own log-probability (the phrase's is at most 0) and lose ties to
            # earlier combinations', so once that falls to the needed best so far, no later combination
            # (they come best first) can change the result.
            need = 1 if is_root else beam
            for ci, (combo_logp, combo) in enumerate(combos):
                if len(scored) >= need and combo_logp <= sorted(x[0] for x in scored)[-need]:
                    break
                merged = {}
                for h in combo:
                    merged.update(h.ground)
                merges.append(merged)
                desc = shared.descendant_sources(plan, merged)
                if extra:
                    desc += extra
                hit = None
                if generated is not None:
                    key = (pid, tuple(desc), static_key)
                    hit = generated.get(key)
                if hit is None:
                    rank = lambda cs, row=ranked, memo=keep: np.array(_ranked_logits_memo(row, rank_of, cs, memo))  # noqa: E731
                    cands = Generator(wf, ctx_used, plex, view.type, view.span, desc, adm, is_root,
                                      rank, local=loc, siblings=sib).generate()
                    zl = _ranked_logits_memo(ranked, rank_of, cands, keep)
                    best = []
                    for lp, chosen in (root_kbest(zl, beam, lc, cands) if is_root else _kbest(zl, beam, lc)):
                        syms = frozenset(cands[i].symbol for i in chosen)
                        probs = tuple((cands[i].symbol, float(1 / (1 + math.exp(-zl[i])))) for i in sorted(chosen))
                        best.append((lp, syms, probs))
                    hit = (len(cands), best)
                    if generated is not None:
                        generated[key] = hit
                n_cands, best = hit
                self.factor_evaluations += n_cands
                for lp, syms, probs in best:
                    scored.append((combo_logp + lp, ci, syms, probs))
            # Only the beam's best become hypotheses (a stable sort by log-probability, as all of them would be).
            scored.sort(key=_neg_logp)
            out = []
            grounds: dict[int, tuple] = {}
            for logp, ci, syms, probs in scored[:beam]:
                g = grounds.get(ci)
                if g is None:
                    combo = combos[ci][1]
                    g = grounds[ci] = (tuple(sorted(merges[ci].items())), sum((h.probs for h in combo), ()))
                out.append(Hyp(logp, g[0] + ((pid, syms),), g[1] + ((pid, probs),)))
            hyps[pid] = out
        return hyps

    def _phrase_info(self, sent: Sentence, views: dict[str, PhraseView], p, shared: "_Shared") -> tuple:
        """What a phrase's search needs that does not depend on its children's hypotheses."""
        view = views[p.id]
        ling_ids, _, log_count, row = self._phrase_entry(view.ling)
        plex = self._phrase_lexicon(view.content_words, shared)
        adm = self._admissible_cached(view, ling_ids, plex) if self.hierarchical else None
        if log_count is not None and adm is not None and adm.instruction is not None and p.parent is None:
            log_count = with_instruction_belief(log_count, adm.instruction)
        lc = None if log_count is None else [float(x) for x in log_count]
        # The memo of logits by feature set.
        return (view, row, lc, plex, adm, _source_plan(sent, views, p), _later_siblings(sent, p), {})

    def _phrase_lexicon(self, words: tuple[str, ...], shared: "_Shared") -> PhraseLexicon:
        """A :class:`PhraseLexicon` of these words, shared by the sentence's phrases with the same words and by
        both passes (it caches per word and per symbol what depends only on the words, the anchors, the lexicon
        and the world)."""
        plex = shared.lexicons.get(words)
        if plex is None:
            plex = shared.lexicons[words] = PhraseLexicon(words, self.model.anchors, self.lexicon, self._lex_cache,
                                                         self._base_cache)
        return plex

    def _phrase_scores(self, ling: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """The phrase's feature ids, its row ``W[L].sum(0)`` indexed by feature rank (:meth:`_sym_rank`) and its
        count log-probabilities, cached by its linguistic features (the arrays are shared: callers must not
        modify them)."""
        return self._phrase_entry(ling)[:3]

    def _phrase_entry(self, ling: tuple[str, ...]) -> tuple:
        """:meth:`_phrase_scores` and the row for :func:`_ranked_logits_memo`: ``(row, values)``, its values the
        same doubles in an ``array('d')`` (a copy of the buffer: a list of Python floats took 18 us per phrase
        to make). Cached by the linguistic features, like the scores."""
        hit = self._phrase_cache.get(ling)
        if hit is None:
            if len(self._phrase_cache) > 4096:
                self._phrase_cache.clear()
            ling_ids = self.model.ling_ids(ling)
            # Position 0 stands for "no such feature" (never gathered): ranks start at 1.
            row = np.concatenate([[0.0], self.model.phrase_row(ling_ids)[self._sym_rank()[1]]])
            log_count = self.model.count_logprobs(ling_ids) if self.model.count_W is not None else None
            hit = self._phrase_cache[ling] = (ling_ids, row, log_count, (row, array("d", row.tobytes())))
        return hit

    def _sym_rank(self) -> tuple[dict[str, int], np.ndarray]:
        """Each symbol feature's rank in name order (from 1), and the feature index of each rank: a phrase
        row indexed by rank sums a candidate's features in sorted-name order, as :meth:`Model.logits` does
        with ``sorted(feats)``, while sorting small integers instead of strings."""
        if self._rank is None:
            names = sorted(self.model.sym)
            self._rank = ({f: r for r, f in enumerate(names, 1)},
                          np.array([self.model.sym[f] for f in names], dtype=np.int64))
        return self._rank

    def _admissible_cached(self, view: PhraseView, ling_ids: np.ndarray, plex: PhraseLexicon) -> Admissible:
        key = (view.ling, plex.key)
        adm = self._adm_cache.get(key)
        if adm is None:
            if len(self._adm_cache) > 50_000:
                self._adm_cache.clear()
            adm = self._adm_cache[key] = self.admissible(view, ling_ids, plex)
        return adm

    def admissible(self, view: PhraseView, ling_ids: np.ndarray, plex: PhraseLexicon) -> Admissible:
        """First HDCG pass: which colours, types and kinds this phrase's subtree can use."""
        fams = {}
        instruction = None
        for fam, rules in RULE_FAMILIES.items():
            z = self._rule_logits(fam, rules, ling_ids, plex)
            p = 1 / (1 + np.exp(-z))
            if fam == "kind" and p.size:
                instruction = float(max(pr for r, pr in zip(rules, p) if r in INSTRUCTION_KINDS))
            if p.size and p.max() >= RULE_CONFIDENT:
                fams[fam] = frozenset(r.split("=", 1)[1] for r, pr in zip(rules, p) if pr >= RULE_ADMIT)
        return Admissible(fams.get("colour"), fams.get("type"),
                          None if "kind" not in fams else fams["kind"] | _ALWAYS_KINDS, instruction)

    def _rule_logits(self, fam: str, rules: Sequence[str], ling_ids: np.ndarray, plex: PhraseLexicon) -> np.ndarray:
        """``model.rule_logits(ling_ids, [[f"rule={r}", f"rulefam={fam}"] + plex.features(r) for r in rules])``,
        bit-identical: the same weights added left to right from the integer 0, with the feature ids looked up
        once per family and words (:meth:`_rule_ids`) and the phrase's row summed once per phrase."""
        m = self.model
        if m.rule_W is None or m.rule_W.size == 0:
            return np.zeros(len(rules))
        if self._rule_row is None or self._rule_row[0] is not ling_ids:
            row = m.rule_W[ling_ids].sum(axis=0) if ling_ids.size else np.zeros(m.rule_W.shape[1])
            self._rule_row = (ling_ids, row.tolist())
        row = self._rule_row[1]
        out = []
        for ids in self._rule_ids(fam, rules, plex):
            acc = 0
            for i in ids:
                acc = acc + row[i]
            out.append(acc)
        return np.array(out)

    def _rule_ids(self, fam: str, rules: Sequence[str], plex: PhraseLexicon) -> list[list[int]]:
        """Per rule of ``fam``: the ids of its known features in :meth:`_rule_logits`' order (the two fixed ones,
        then the phrase's lexicon features of the rule), kept per family and words (what they depend on, with
        the model): the phrases of every sentence with the same words share them (shared: callers must not
        modify them)."""
        key = (fam, plex.key)
        out = self._rule_id_cache.get(key)
        if out is None:
            get = self.model.rule_sym.get
            fixed = self._rule_fixed.get(fam)
            if fixed is None:
                fixed = self._rule_fixed[fam] = [[i for i in map(get, (f"rule={r}", f"rulefam={fam}"))
                                                  if i is not None] for r in rules]
            if len(self._rule_id_cache) > 50_000:
                self._rule_id_cache.clear()
            out = self._rule_id_cache[key] = [ids + [i for i in map(get, plex.features(r)) if i is not None]
                                              for r, ids in zip(rules, fixed)]
        return out

    # -------------------------------------------------------------- whole monologues
    def ground(self, parse: Parse, world: World) -> tuple[Groundings, list[SentenceResult]]:
        """Ground every sentence; MDCG threads the discourse context from sentence to sentence."""
        results = []
        ctx = Context()
        if self.contextual:
            for sent in parse.sentences:
                r = self.ground_sentence(sent, world, ctx, first=sent.index == 0)
                results.append(r)
                ctx = advance(ctx, sent.index, r.root, sent.text, named_in(r))
        else:
            results = self._ground_flat(parse, world)
        return to_groundings(parse, results, self), results

    def _ground_flat(self, parse: Parse, world: World) -> list[SentenceResult]:
        """Flat DCG: no context; each sentence's space also holds every other sentence's entities."""
        first_pass = [self.ground_sentence(s, world, Context(), first=s.index == 0) for s in parse.sentences]
        entities = []
        for r in first_pass:
            for pid, syms in r.phrases.items():
                if pid == r.sentence.root.id:
                    continue
                p = r.sentence.phrase(pid)
                for s in sorted(syms, key=str):  # a set: its iteration order follows string hashing
                    if s.group in ("object", "set"):
                        entities.append(Source(s, pid, 3, p.type, "other", (-1, -1)))
        out = []
        for s, first in zip(parse.sentences, first_pass):
            others = [e for e in entities if not e.phrase.startswith(f"s{s.index}.")]
            r = self.ground_sentence(s, world, Context(), first=s.index == 0, extra_sources=others)
            # The first pass is part of flat DCG's work: its factor evaluations and time count too.
            out.append(replace(r, factor_evaluations=r.factor_evaluations + first.factor_evaluations,
                               ground_ms=r.ground_ms + first.ground_ms))
        return out


_ALWAYS_KINDS = frozenset({"pick", "place"})


def _ranked_logits(row: np.ndarray, rank_of: dict[str, int], cands: Sequence[Candidate]) -> np.ndarray:
    """``Model.logits(row', [sorted(c.feats) for c in cands])`` where ``row[r]`` is ``row'`` of the feature
    of rank ``r`` (:meth:`Grounder._sym_rank`; ``row[0]`` is never read): bit-identical, the same values
    summed in the same order. Candidates are grouped by their number of known features and each group is
    summed row-wise (numpy sums a row of a 2-D gather exactly as the same 1-D slice)."""
    if not cands:
        return np.zeros(0)
    get = rank_of.get  # unknown features map to None, none to rank 0
    return grouped_row_sums(row, [sorted(filter(None, map(get, c.feats))) for c in cands])


def _ranked_logits_memo(row: tuple[np.ndarray, Sequence[float]], rank_of: dict[str, int], cands: Sequence[Candidate],
                        memo: dict | None) -> list[float]:
    """``_ranked_logits(row[0], rank_of, cands).tolist()``. A candidate's logit is its known features' row values
    summed in rank order, whatever the other candidates (a row of the grouped sum is summed exactly as the same
    1-D slice), so the same features always give the same double: with a ``memo`` (one per phrase row), logits
    are kept under their feature sets, for the candidates that a phrase's child combinations and a second pass
    regenerate. The sums are numpy's, done in Python (:func:`_np_sum`) where that is checked to be exact
    (:func:`_sum_mode`)."""
    if not cands:
        return []
    mode = _sum_mode()
    if mode == "direct":
        return _ranked_logits(row[0], rank_of, cands).tolist()
    get = rank_of.get
    rowl = row[1]
    if memo is None:
        if mode == "python":  # unknown features map to None, none to rank 0
            return [_np_sum([rowl[r] for r in sorted(filter(None, map(get, c.feats)))]) for c in cands]
        return _ranked_logits(row[0], rank_of, cands).tolist()
    keys = [frozenset(c.feats) for c in cands]
    vals = list(map(memo.get, keys))
    if None in vals:
        miss = [k for k, v in enumerate(vals) if v is None]
        if mode == "python":
            for k in miss:
                vals[k] = memo[keys[k]] = _np_sum([rowl[r] for r in sorted(filter(None, map(get, keys[k])))])
        else:
            for k, v in zip(miss, _ranked_logits(row[0], rank_of, [cands[k] for k in miss]).tolist()):
                vals[k] = memo[keys[k]] = v
    return vals


def _np_sum(v: list[float]) -> float:
    """``float(np.add.reduce(np.array(v)))`` in Python, for numpy 1.x: the identity 0.0 plus numpy's pairwise
    sum (sequential below 8 values, eight interleaved partial sums up to 128, halves above). ``sum`` is
    CPython's: left to right in doubles, from its start value (``0`` then ``0 + v[0]``)."""
    n = len(v)
    if n < 8:
        return 0.0 + sum(v)
    return 0.0 + _pairwise(v, n)


def _pairwise(a: list[float], n: int) -> float:
    if n <= 128:
        m = n - n % 8
        if m == 8:
            r = ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7]))
        else:  # accumulator j adds a[j], a[j + 8], a[j + 16], ... below m, in that order
            r = (((sum(a[8:m:8], a[0]) + sum(a[9:m:8], a[1])) + (sum(a[10:m:8], a[2]) + sum(a[11:m:8], a[3])))
                 + ((sum(a[12:m:8], a[4]) + sum(a[13:m:8], a[5])) + (sum(a[14:m:8], a[6]) + sum(a[15:m:8], a[7]))))
        return sum(a[m:], r) if m < n else r
    n2 = n // 2
    n2 -= n2 % 8
    return _pairwise(a[:n2], n2) + _pairwise(a[n2:], n - n2)


@functools.lru_cache(maxsize=1)
def _sum_mode() -> str:
    """How :func:`_ranked_logits_memo` may sum, checked once on random rows of every length up to 300 with values
    of very different magnitudes and signed zeros (numpy and Python versions can change how they sum):
    ``"python"`` when :func:`_np_sum` gives numpy's sums exactly and a row of a 2-D sum is summed as the same 1-D
    array (so a logit does not depend on the other candidates and can be kept), ``"numpy"`` when only the
    latter holds, ``"direct"`` (no memo: :func:`_ranked_logits` on all the candidates) when neither does."""
    rng = np.random.default_rng(12345)
    python = True
    for n in itertools.chain(range(0, 300), rng.integers(1, 300, 200).tolist()):
        a = rng.standard_normal(n) * 10.0 ** rng.integers(-12, 13, n)
        if n % 5 == 0:
            a[rng.integers(0, max(n, 1), n // 3)] = -0.0
        if n % 31 == 0:
            a[:] = -0.0
        b = rng.permutation(a)
        ref = float(np.add.reduce(a))
        if np.add.reduce(np.stack([a, b]), axis=1).tolist() != [ref, float(np.add.reduce(b))]:
            return "direct"
        got = _np_sum(a.tolist())
        if got != ref or math.copysign(1.0, got) != math.copysign(1.0, ref):
            python = False
    return "python" if python else "numpy"


#: Container allocations between young-generation collections while a sentence is grounded (CPython's default
#: is 700). Generation makes millions of short-lived candidates, feature sets and tuples: with the default, most
#: young collections free almost nothing, and the live temporaries they promote bring the (whole-heap) full
#: collections sooner. On the corpus speed workload (hmdcg) this took 10-20% off the CPU time.
GC_YOUNG_THRESHOLD = 10_000
_gc_depth = 0


@contextlib.contextmanager
def _fewer_young_collections() -> Iterator[None]:
    """Raise the young generation's threshold to :data:`GC_YOUNG_THRESHOLD` for the duration (unless the
    collector is off, or already set higher, or an enclosing use did it), then collect the young generation
    (inside the caller's timing: the work put off is not left to whoever allocates next) and restore the
    thresholds."""
    global _gc_depth
    old = gc.get_threshold()
    raised = _gc_depth == 0 and gc.isenabled() and 0 < old[0] < GC_YOUNG_THRESHOLD
    if raised:
        gc.set_threshold(GC_YOUNG_THRESHOLD, *old[1:])
    _gc_depth += 1
    try:
        yield
    finally:
        _gc_depth -= 1
        if raised:
            gc.collect(0)
            gc.set_threshold(*old)


def _neg_logp(entry: tuple) -> float:
    return -entry[0]


class _Shared:
    """What the passes over one sentence share (:meth:`Grounder._search`)."""

    def __init__(self, views: dict[str, PhraseView], generated: dict | None):
        self.views = views
        #: Candidates and logits by (phrase, descendant sources, local sources, sibling sources), or None.
        self.generated = generated
        #: Per phrase: :meth:`Grounder._phrase_info`.
        self.phrases: dict[str, tuple] = {}
        self.lexicons: dict[tuple[str, ...], PhraseLexicon] = {}
        self._by_str: dict[int, tuple[frozenset, list[Symbol]]] = {}

    def sorted_by_str(self, syms: frozenset[Symbol]) -> list[Symbol]:
        """``sorted(syms, key=str)``, once per grounding object."""
        hit = self._by_str.get(id(syms))
        if hit is None or hit[0] is not syms:
            hit = self._by_str[id(syms)] = (syms, sorted(syms, key=str))
        return hit[1]

    def descendant_sources(self, plan: list[tuple], merged: dict[str, frozenset[Symbol]]) -> list[Source]:
        """``_sources(sent, views, p, merged)`` from the phrase's :func:`_source_plan` (equal sources; one
        object per source and phrase, shared between child combinations and passes)."""
        out = []
        for cid, d, ptype, dep, span, path, pron, first, made in plan:
            syms = merged.get(cid)
            if not syms:
                continue
            for s in self.sorted_by_str(syms):
                src = made.get(s)
                if src is None:
                    src = made[s] = Source(s, cid, d, ptype, dep, span, path, pron, first=first)
                out.append(src)
        return out

    def sibling_sources(self, sent: Sentence, views: dict[str, PhraseView], later: list[str],
                        hyps: dict[str, list[Hyp]]) -> list[Source]:
        """``sibling_sources`` of the later siblings' best groundings."""
        if not later:
            return []
        out = []
        for cid in later:
            c = sent.phrase(cid)
            first = sent.tokens[min(c.tokens)].lemma if c.tokens else ""
            for s in sorted(_own_grounding(hyps[cid][0], cid), key=str):
                out.append(Source(s, cid, 1, c.type, views[cid].head_dep, c.span, c.type, first=first))
        return out


def _own_grounding(h: Hyp, pid: str) -> frozenset[Symbol]:
    """``h.groundings()[pid]`` for the hypothesis of phrase ``pid`` (whose own grounding comes last)."""
    g = h.ground
    if g and g[-1][0] == pid:
        return g[-1][1]
    return h.groundings()[pid]


def _source_plan(sent: Sentence, views: dict[str, PhraseView], p) -> list[tuple]:
    """The descendants of ``p`` in :func:`_sources`' order, each with what its sources carry."""
    out = []
    stack = [(c, 1, c.type) for c in sent.children(p)]
    while stack:
        c, d, path = stack.pop(0)
        v = views[c.id]
        pron = c.type == "NP" and sent.tokens[c.head].pos == "PRON" and not sent.children(c)
        first = sent.tokens[min(c.tokens)].lemma if c.tokens else ""
        out.append((c.id, d, c.type, v.head_dep, c.span, path, pron, first, {}))
        stack.extend((g, d + 1, f"{g.type}<{path}" if d < 3 else path) for g in sent.children(c))
    return out


def _merged_hyp(combo: tuple[float, tuple[Hyp, ...]], pid: str) -> Hyp:
    """The hypothesis of phrase ``pid`` made of one combination of its children's, itself grounded to nothing."""
    logp, hs = combo
    merged: dict[str, frozenset[Symbol]] = {}
    for h in hs:
        merged.update(h.ground)
    return Hyp(logp, tuple(sorted(merged.items())) + ((pid, frozenset()),), sum((h.probs for h in hs), ()))


def _child_combos(lists: list[list[Hyp]], k: int) -> list[tuple[float, tuple[Hyp, ...]]]:
    """The k best combinations of children's hypotheses by summed log-probability (exact, via a heap)."""
    if not lists:
        return [(0.0, ())]
    start = tuple(0 for _ in lists)
    heap = [(-sum(l[0].logp for l in lists), start)]
    seen = {start}
    out = []
    while heap and len(out) < k:
        neg, idx = heapq.heappop(heap)
        out.append((-neg, tuple(l[i] for l, i in zip(lists, idx))))
        for j in range(len(lists)):
            if idx[j] + 1 < len(lists[j]):
                nxt = idx[:j] + (idx[j] + 1,) + idx[j + 1:]
                if nxt not in seen:
                    seen.add(nxt)
                    heapq.heappush(heap, (-sum(l[i].logp for l, i in zip(lists, nxt)), nxt))
    return out


def _sources(sent: Sentence, views: dict[str, PhraseView], p, merged: dict[str, frozenset[Symbol]]) -> list[Source]:
    """Every grounding below ``p``, with its depth, phrase type, path and whether it is a pronoun."""
    return [Source(s, cid, d, ptype, dep, span, path, pron, first=first)
            for cid, d, ptype, dep, span, path, pron, first, _ in _source_plan(sent, views, p)
            for s in sorted(merged.get(cid, ()), key=str)]


def _later_siblings(sent: Sentence, p) -> list[str]:
    """Ids of the siblings after ``p`` up to the next noun or verb phrase (processed before ``p``)."""
    if p.parent is None:
        return []
    out = []
    for c in sent.children(sent.phrase(p.parent)):
        if c.span[0] < p.span[1] or c.id == p.id:
            continue
        if c.type in ("NP", "VP", "SBAR"):
            break
        out.append(c.id)
    return out


def sibling_sources(sent: Sentence, views: dict[str, PhraseView], p, ground: dict[str, frozenset[Symbol]]
                    ) -> list[Source]:
    """Groundings of the phrases right after ``p`` under the same parent: modifiers spaCy may have attached
    to the verb ("pick up [the green cube] [on the left]")."""
    out = []
    for cid in _later_siblings(sent, p):
        c = sent.phrase(cid)
        first = sent.tokens[min(c.tokens)].lemma if c.tokens else ""
        for s in sorted(ground.get(cid, ()), key=str):
            out.append(Source(s, cid, 1, c.type, views[cid].head_dep, c.span, c.type, first=first))
    return out


def needs_local(sent: Sentence) -> bool:
    """A pronoun noun phrase that comes after another noun phrase of the sentence."""
    nps = [p for p in sent.phrases if p.type == "NP"]
    return any(sent.tokens[p.head].pos == "PRON" and any(q.span[1] <= p.span[0] for q in nps if q is not p)
               for p in nps)


def local_sources(sent: Sentence, views: dict[str, PhraseView], ground: dict[str, frozenset[Symbol]]
                  ) -> dict[str, list[Source]]:
    """For every phrase: the entity groundings of phrases that end before it starts and are not its
    ancestors or descendants (their own groundings, not their parents')."""
    entries = []
    for q in sent.phrases:
        if q.type not in ("NP", "SBAR"):
            continue
        syms = [s for s in ground.get(q.id, ()) if s.group in ("object", "set") or s.kind == "sense"]
        v = views[q.id]
        for s in sorted(syms, key=str):
            entries.append((q, Source(s, q.id, 1, q.type, v.head_dep, q.span)))
    out: dict[str, list[Source]] = {}
    for p in sent.phrases:
        out[p.id] = [src for q, src in entries if q.span[1] <= p.span[0]]
    return out


def named_in(r: SentenceResult) -> list[Symbol]:
    """What the sentence's phrases other than its root were grounded to (for the context's ``named``)."""
    root = r.sentence.root.id
    return [x for pid, syms in sorted(r.phrases.items()) if pid != root for x in sorted(syms, key=str)]


def to_groundings(parse: Parse, results: Sequence[SentenceResult], grounder: Grounder | None = None) -> Groundings:
    sents = []
    for r in results:
        s = r.sentence
        phrases = []
        for p in s.phrases:
            syms = r.phrases.get(p.id, frozenset())
            pr = r.probs.get(p.id, {})
            prob = float(np.prod(list(pr.values()))) if pr else None
            phrases.append(PhraseGrounding(p.id, p.type, p.span, parse.text[p.span[0]:p.span[1]], syms, prob))
        root_probs = r.probs.get(s.root.id, {})
        sents.append(SentenceGroundings(s.index, s.text, r.root, s.span, tuple(phrases),
                                        float(np.prod(list(root_probs.values()))) if root_probs else None))
    meta = {}
    if grounder is not None:
        meta = {"mode": grounder.mode, "beam": grounder.beam,
                "ground_ms": [round(r.ground_ms, 3) for r in results],
                "factor_evaluations": [r.factor_evaluations for r in results]}
    return Groundings(parse.text, tuple(sents), meta)


# --------------------------------------------------------------------------- streaming
@dataclass
class FeedResult:
    """What one streamed sentence produced: its groundings and the spec of everything so far."""

    sentence: SentenceGroundings
    result: SentenceResult
    context: Context
    spec: object = None
    compiled: object = None


class Monologue:
    """Streaming MDCG: ``Monologue(world).feed(sentence)`` grounds one sentence in the context of the earlier ones.

    Each call returns that sentence's groundings and the spec compiled from all
    root groundings so far, so execution can start on sentence 1 while later
    sentences are still being said.
    """

    def __init__(self, world: World, grounder: Grounder | None = None, parser: Parser | None = None,
                 compile_spec: bool = True):
        from .default_model import default_grounder
        self.world = world
        self.grounder = grounder or default_grounder()
        self.parser = parser or Parser()
        self.compile_spec = compile_spec
        self.context = Context()
        self.texts: list[str] = []
        self.roots: list[frozenset[Symbol]] = []
        self.sentences: list[SentenceGroundings] = []
        self._text = ""

    def feed(self, sentence: str) -> FeedResult:
        from .parse import check_text
        check_text(sentence)
        start = len(self._text) + (1 if self._text else 0)
        self._text = (self._text + " " if self._text else "") + sentence.strip()
        parse = self.parser.parse(self._text, sentences=[(start, len(self._text))])
        sent = parse.sentences[0]
        sent = Sentence(len(self.texts), sent.text, sent.span, sent.tokens,
                        tuple(_renumber(p, len(self.texts)) for p in sent.phrases), sent.parse_ms)
        r = self.grounder.ground_sentence(sent, self.world, self.context, first=not self.texts)
        self.context = advance(self.context, sent.index, r.root, sent.text, named_in(r))
        self.texts.append(sent.text)
        self.roots.append(r.root)
        sg = to_groundings(Parse(self._text, (sent,), sent.parse_ms, parse.model), [r]).sentences[0]
        self.sentences.append(sg)
        out = FeedResult(sg, r, self.context)
        if self.compile_spec:
            from .compiler import compile_task
            from .task import build_task
            task = build_task(self.world, self.context.instructions, None, dict(enumerate(self.texts)))
            out.compiled = compile_task(task)
            out.spec = out.compiled.spec
        return out

    def groundings(self) -> Groundings:
        return Groundings(self._text, tuple(self.sentences))


def _renumber(p, index: int):
    from .parse import Phrase

    def fix(pid: str | None) -> str | None:
        return None if pid is None else f"s{index}." + pid.split(".", 1)[1]
    return Phrase(fix(p.id), p.type, p.head, p.words, p.tokens, tuple(fix(c) for c in p.children), p.span,
                  fix(p.parent))
