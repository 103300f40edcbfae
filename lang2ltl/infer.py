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

import heapq
import math
import time
from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

from .candidates import INSTRUCTION_KINDS, RULE_FAMILIES, Admissible, Candidate, Generator, PhraseLexicon, Source, WorldFeatures
from .discourse import Context, advance
from .features import PhraseView, phrase_views
from .groundings import Groundings, PhraseGrounding, SentenceGroundings
from .lexicon import Lexicon, load_lexicon
from .model import Model, log_sigmoid
from .parse import Parse, Parser, Sentence
from .symbols import Symbol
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
    n = len(logits)
    z = np.asarray(logits, dtype=float)
    const = float(sum(log_sigmoid(-x) for x in z))
    order = np.argsort(-z, kind="stable")
    zs = z[order]
    prefix = np.concatenate([[0.0], np.cumsum(zs)])

    def prior(m: int) -> float:
        if log_count is None:
            return 0.0
        return float(log_count[min(m, len(log_count) - 1)])

    heap: list[tuple[float, int, tuple[int, ...]]] = []
    for m in range(n + 1):
        heap.append((-(const + prefix[m] + prior(m)), m, tuple(range(m))))
    heapq.heapify(heap)
    out: list[tuple[float, frozenset[int]]] = []
    seen: set[tuple[int, ...]] = set()
    while heap and len(out) < k:
        neg, m, ranks = heapq.heappop(heap)
        if ranks in seen:
            continue
        seen.add(ranks)
        out.append((-neg, frozenset(int(order[r]) for r in ranks)))
        for j in range(m):  # move one chosen rank one step down, keeping the tuple sorted
            nxt = ranks[j] + 1
            if nxt < n and (j == m - 1 or nxt < ranks[j + 1]):
                child = ranks[:j] + (nxt,) + ranks[j + 1:]
                if child not in seen:
                    score = -neg - zs[ranks[j]] + zs[nxt]
                    heapq.heappush(heap, (-score, m, child))
    return out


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
        self._world_cache: dict[int, WorldFeatures] = {}
        self.factor_evaluations = 0

    @property
    def speller(self):
        sp = getattr(self, "_speller", None)
        if sp is None:
            from .spelling import Speller
            sp = self._speller = Speller(self.model.meta.get("vocabulary", {}), self.lexicon)
        return sp

    @property
    def hierarchical(self) -> bool:
        return self.mode in ("hdcg", "hmdcg")

    @property
    def contextual(self) -> bool:
        return self.mode in ("mdcg", "hmdcg")

    def world_features(self, world: World) -> WorldFeatures:
        key = id(world)
        if key not in self._world_cache:
            self._world_cache = {key: WorldFeatures(world)}
        return self._world_cache[key]

    # -------------------------------------------------------------- one sentence
    def ground_sentence(self, sent: Sentence, world: World, ctx: Context, first: bool = False,
                        extra_sources: Sequence[Source] = ()) -> SentenceResult:
        """Ground one sentence. When a pronoun follows other noun phrases of the same sentence
        ("pick up the blue one and hold it"), a second pass gives every phrase the first pass's
        groundings of the phrases before it, so "it" can find its antecedent in the sentence."""
        t0 = time.perf_counter()
        evals0 = self.factor_evaluations
        said = sent
        sent = self.speller.fix(sent)  # features see "right" where the text says "rigth"
        first_pass = self._search(sent, world, ctx, first, extra_sources, None)
        if needs_local(sent):
            views = phrase_views(sent, self.lexicon, first)
            best = first_pass[sent.root.id][0].groundings()
            local = local_sources(sent, views, best)
            hyps = self._search(sent, world, ctx, first, extra_sources, local)
        else:
            hyps = first_pass
        best = hyps[sent.root.id][0]
        phrases = best.groundings()
        probs = {pid: dict(pp) for pid, pp in best.probs}
        return SentenceResult(said, phrases[sent.root.id], phrases, probs, best.logp,
                              self.factor_evaluations - evals0, (time.perf_counter() - t0) * 1000)

    def _search(self, sent: Sentence, world: World, ctx: Context, first: bool, extra_sources: Sequence[Source],
                local: dict[str, list[Source]] | None) -> dict[str, list[Hyp]]:
        wf = self.world_features(world)
        views = phrase_views(sent, self.lexicon, first)
        ctx_used = ctx if self.contextual else Context()
        hyps: dict[str, list[Hyp]] = {}
        for p in sent.bottom_up():
            view = views[p.id]
            kids = sent.children(p)
            combos = _child_combos([hyps[c.id] for c in kids], self.beam)
            ling_ids = self.model.ling_ids(view.ling)
            row = self.model.phrase_row(ling_ids)
            log_count = self.model.count_logprobs(ling_ids) if self.model.count_W is not None else None
            plex = PhraseLexicon(view.content_words, self.model.anchors, self.lexicon, self._lex_cache)
            adm = self.admissible(view, ling_ids, plex) if self.hierarchical else None
            if log_count is not None and adm is not None and adm.instruction is not None and p.parent is None:
                log_count = with_instruction_belief(log_count, adm.instruction)
            out: list[Hyp] = []
            for combo_logp, combo in combos:
                merged = {}
                for h in combo:
                    merged.update(h.ground)
                desc = _sources(sent, views, p, merged) + list(extra_sources)
                rank = lambda cs, row=row: self.model.logits(row, [sorted(c.feats) for c in cs])  # noqa: E731
                sib = sibling_sources(sent, views, p, {c: hyps[c][0].groundings()[c] for c in _later_siblings(sent, p)})
                cands = Generator(wf, ctx_used, plex, view.type, view.span, desc, adm, p.parent is None,
                                  rank, local=(local or {}).get(p.id, ()), siblings=sib).generate()
                self.factor_evaluations += len(cands)
                logits = self.model.logits(row, [sorted(c.feats) for c in cands])
                for lp, chosen in kbest_assignments(logits, self.beam, log_count):
                    syms = frozenset(cands[i].symbol for i in chosen)
                    probs = tuple((cands[i].symbol, float(1 / (1 + math.exp(-logits[i])))) for i in sorted(chosen))
                    g = tuple(sorted(merged.items())) + ((p.id, syms),)
                    out.append(Hyp(combo_logp + lp, g, sum((h.probs for h in combo), ()) + ((p.id, probs),)))
            out.sort(key=lambda h: -h.logp)
            hyps[p.id] = out[:self.beam]
        return hyps

    def admissible(self, view: PhraseView, ling_ids: np.ndarray, plex: PhraseLexicon) -> Admissible:
        """First HDCG pass: which colours, types and kinds this phrase's subtree can use."""
        fams = {}
        instruction = None
        for fam, rules in RULE_FAMILIES.items():
            feats = [[f"rule={r}", f"rulefam={fam}"] + plex.features(r) for r in rules]
            z = self.model.rule_logits(ling_ids, feats)
            p = 1 / (1 + np.exp(-z))
            if fam == "kind" and p.size:
                instruction = float(max(pr for r, pr in zip(rules, p) if r in INSTRUCTION_KINDS))
            if p.size and p.max() >= RULE_CONFIDENT:
                fams[fam] = frozenset(r.split("=", 1)[1] for r, pr in zip(rules, p) if pr >= RULE_ADMIT)
        return Admissible(fams.get("colour"), fams.get("type"),
                          None if "kind" not in fams else fams["kind"] | _ALWAYS_KINDS, instruction)

    # -------------------------------------------------------------- whole monologues
    def ground(self, parse: Parse, world: World) -> tuple[Groundings, list[SentenceResult]]:
        """Ground every sentence; MDCG threads the discourse context from sentence to sentence."""
        results = []
        ctx = Context()
        if self.contextual:
            for sent in parse.sentences:
                r = self.ground_sentence(sent, world, ctx, first=sent.index == 0)
                results.append(r)
                ctx = advance(ctx, sent.index, r.root, sent.text)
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
                for s in syms:
                    if s.group in ("object", "set"):
                        entities.append(Source(s, pid, 3, p.type, "other", (-1, -1)))
        out = []
        for s in parse.sentences:
            others = [e for e in entities if not e.phrase.startswith(f"s{s.index}.")]
            out.append(self.ground_sentence(s, world, Context(), first=s.index == 0, extra_sources=others))
        return out


_ALWAYS_KINDS = frozenset({"pick", "place"})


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
    out = []
    stack = [(c, 1, c.type) for c in sent.children(p)]
    while stack:
        c, d, path = stack.pop(0)
        v = views[c.id]
        pron = c.type == "NP" and sent.tokens[c.head].pos == "PRON" and not sent.children(c)
        first = sent.tokens[min(c.tokens)].lemma if c.tokens else ""
        for s in sorted(merged.get(c.id, ()), key=str):
            out.append(Source(s, c.id, d, c.type, v.head_dep, c.span, path, pron, first=first))
        stack.extend((g, d + 1, f"{g.type}<{path}" if d < 3 else path) for g in sent.children(c))
    return out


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
        self.context = advance(self.context, sent.index, r.root, sent.text)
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
