"""Training: correspondences from the annotated corpus, learned lexicon anchors, L-BFGS.

For every sentence of every training entry:

1. parse it with the corpus's segmentation and align the annotated phrase
   spans to the parser's phrases by character overlap (one to one, Jaccard at
   least :data:`ALIGN_MIN`); spans that find no phrase are counted and reported;
2. generate each aligned phrase's candidates from the *true* groundings of
   its descendants and the true context of earlier sentences (teacher forcing);
3. emit one example per (phrase, candidate): true when the candidate is among
   the phrase's annotated symbols. True symbols the generator cannot produce are
   counted as unreachable.

Lexicon anchors (the words most associated with each lexical property) are
learned first from the same alignments. The first-pass rule model of HDCG is
trained on the same phrases with rule symbols as candidates.
"""
from __future__ import annotations

import gc
import logging
import random
import time
from collections import Counter, defaultdict
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Iterator, Sequence

import numpy as np

from .candidates import RULE_FAMILIES, BaseFeatureCache, Generator, PhraseLexicon, WorldFeatures, lexical_properties, rule_symbols
from .discourse import Context, advance
from .examples import Examples, FeatureRows, linguistic_index, merge, symbol_index, to_dataset
from .features import STOP, phrase_views
from .infer import _later_siblings, _sources, local_sources, sibling_sources
from .lexicon import Lexicon, load_lexicon
from .model import Model, train_counts, train_weights, usable_cores
from .parse import Parser, Sentence
from .spelling import Speller, vocabulary
from .symbols import Symbol, parse_symbol
from .world import World

logger = logging.getLogger(__name__)

ALIGN_MIN = 0.5
#: L2 regularization weight of the log-likelihood objective.
L2 = 1.0
#: A linguistic feature must occur in this many phrases to get weights (a word seen once generalizes nowhere).
MIN_LING_COUNT = 2
#: L-BFGS iterations per round. Stopping early regularizes: on dev + lexical holdout, 60 iterations
#: scored 58.4% sentence exact match against 57.4% for 120 and 58.2% for 300 (to convergence), and
#: trains in a fraction of the time.
MAX_ITER = 60
#: Share of training phrases added again with one word swapped for a lexicon neighbour (simulated unseen words).
UNSEEN_RATE = 0.25


def _holdout_words() -> set[str]:
    """The lexical holdout's words: never put into training text, not even as simulated neighbours."""
    try:
        from corpora.splits import lexical_words
        return set(lexical_words())
    except Exception:  # noqa: BLE001 - training outside the shipped corpus has no holdout
        return set()
#: Negatives kept per phrase (all positives are always kept); the rest are subsampled with weight 1/rate.
NEGATIVE_RATE = 1.0
ANCHOR_MIN_COUNT = 2
ANCHOR_MIN_SHARE = 0.3
ANCHOR_MAX = 12


@dataclass
class AlignedSentence:
    """A parsed sentence with the true groundings of its aligned phrases."""

    sentence: Sentence
    world: World
    gold: dict[str, frozenset[Symbol]]        # parser phrase id -> true symbols (aligned phrases only)
    root: frozenset[Symbol]
    first: bool
    context: Context = field(default_factory=Context)
    entry_id: str = ""
    unaligned_spans: int = 0


def _chars(text: str, span: tuple[int, int]) -> set[int]:
    return {i for i in range(span[0], span[1]) if not text[i].isspace()}


def align(text: str, sent: Sentence, annotated: Sequence[tuple[tuple[int, int], tuple[Symbol, ...]]],
          sentence_span: tuple[int, int]) -> tuple[dict[str, frozenset[Symbol]], int]:
    """Map annotated spans to parser phrases one to one by Jaccard overlap; returns (gold, unmatched count)."""
    pairs = []
    ann_chars = [_chars(text, span) for span, _ in annotated]
    for p in sent.phrases:
        pc = _chars(text, p.span if p.parent is not None else sentence_span)
        # A phrase's own words also count: spaCy often hangs a modifier under a one-word
        # phrase ("red in left bin"), and the annotator's span is then just the word.
        own = set()
        for i in p.words:
            t = sent.tokens[i]
            own |= _chars(text, (t.start, t.end)) if t.pos != "PUNCT" else set()
        for j, (span, _) in enumerate(annotated):
            if p.parent is None and span == sentence_span:
                pairs.append((2.0, p.id, j))
                continue
            a = ann_chars[j]
            inter = len(pc & a)
            if not inter:
                continue
            jac = inter / len(pc | a)
            if own:
                jac = max(jac, 0.95 * len(own & a) / len(own | a))
            if jac >= ALIGN_MIN:
                pairs.append((jac, p.id, j))
    pairs.sort(key=lambda x: -x[0])
    used_p, used_a = set(), set()
    gold = {}
    for jac, pid, j in pairs:
        if pid in used_p or j in used_a:
            continue
        used_p.add(pid)
        used_a.add(j)
        gold[pid] = frozenset(annotated[j][1])
    # Second chance for spans spaCy split: the annotated phrase starts where a parser phrase
    # starts and holds all its own words ("the red block [behind the other one]", with the PP
    # attached to the verb). The parser phrase takes the annotation's symbols.
    for j, (span, syms) in enumerate(annotated):
        if j in used_a:
            continue
        for p in sent.phrases:
            if p.id in used_p or p.parent is None:
                continue
            own = [sent.tokens[i] for i in p.words if sent.tokens[i].pos != "PUNCT"]
            if own and p.span[0] == span[0] and all(span[0] <= t.start and t.end <= span[1] for t in own):
                used_p.add(p.id)
                used_a.add(j)
                gold[p.id] = frozenset(syms)
                break
    return gold, len(annotated) - len(used_a)


def _corpus_texts(entries: Sequence) -> list[tuple[str, list[tuple[int, int]]]]:
    """Each entry's text with the corpus's sentence boundaries, as :meth:`Parser.parse_many` takes them."""
    return [(e.text, [x.span for x in e.sentences]) for e in entries]


def _align_chunk(state: tuple, lo: int, hi: int) -> list[AlignedSentence]:
    entries, parser, normalize, parses = state
    return _aligned(entries[lo:hi], parser, normalize, parses[lo:hi] if parses is not None else None)


def aligned_sentences(entries: Iterable, parser: Parser | None = None,
                      normalize: Callable[[Sequence[Sentence]], list[Sentence]] | None = None,
                      parses: Sequence | None = None, workers: int | None = 1) -> list[AlignedSentence]:
    """Parse and align every sentence of the corpus entries (true context threaded through).
    ``normalize`` (spelling repair of a batch of sentences, :meth:`Speller.fix_many`) may parse sentences
    again before alignment;
    ``parses`` are the entries' parses when the caller has them already. Entries are independent:
    with ``workers`` (None: as many as :func:`forked_map` uses) forked workers share them."""
    entries = list(entries)
    state = (entries, parser or Parser(), normalize, parses)
    return [a for part in forked_map(_align_chunk, len(entries), state, workers) for a in part]


def _aligned(entries: Sequence, parser: Parser, normalize, parses) -> list[AlignedSentence]:
    out = []
    if parses is None:
        parses = parser.parse_many(_corpus_texts(entries))
    sents = [s for p in parses for s in p.sentences]
    fixed = normalize(sents) if normalize is not None else sents   # one batch: spaCy parses it faster
    at = 0
    for k, e in enumerate(entries):
        world = e.world()
        symbols: dict[str, Symbol] = {}   # an entry's symbols, parsed once (a root is also a phrase)

        def symbol(text: str) -> Symbol:
            out = symbols.get(text)
            if out is None:
                out = symbols[text] = parse_symbol(text, world)
            return out
        ctx = Context()
        n = len(parses[k].sentences)
        for i, (sent, ann) in enumerate(zip(fixed[at:at + n], e.sentences)):
            annotated = [(p.span, tuple(symbol(t) for t in p.symbols)) for p in ann.phrases]
            gold, unmatched = align(e.text, sent, annotated, ann.span)
            root = frozenset(symbol(t) for t in ann.root.symbols)
            gold[sent.root.id] = root
            out.append(AlignedSentence(sent, world, gold, root, i == 0, ctx, e.id, unmatched))
            ctx = advance(ctx, i, root, sent.text, [x for _, syms in annotated for x in syms])
        at += n
    return out


def learn_anchors(data: Sequence[AlignedSentence]) -> dict[str, frozenset[str]]:
    """Words most associated with each lexical property, from the true groundings of aligned phrases."""
    with_prop: dict[str, Counter] = defaultdict(Counter)
    word_count: Counter = Counter()
    for a in data:
        views = phrase_views(a.sentence, None, a.first)
        for pid, syms in a.gold.items():
            words = set(views[pid].content_words)
            word_count.update(words)
            props = {p for s in syms for p in lexical_properties(s)}
            for s in syms:
                if s.kind == "object" and s.id in a.world:
                    o = a.world.get(s.id)
                    props.add(f"ot={o.type}")
                    if o.color:
                        props.add(f"oc={o.color}")
            for prop in props:
                with_prop[prop].update(words)
    anchors = {}
    for prop, counts in with_prop.items():
        good = [w for w, c in counts.most_common() if c >= ANCHOR_MIN_COUNT and c / word_count[w] >= ANCHOR_MIN_SHARE
                and w.isalpha() and w not in STOP]
        anchors[prop] = frozenset(good[:ANCHOR_MAX])
    for prop in list(anchors):  # the world's own vocabulary names its colours and types
        if prop.startswith(("oc=", "ot=")):
            anchors[prop] = anchors[prop] | {prop.split("=", 1)[1]}
    from .world import COLOURS
    for c in COLOURS:
        anchors.setdefault(f"oc={c}", frozenset({c}))
    return anchors


def _unseen_variant(view, sent: Sentence, lexicon: Lexicon, rng: random.Random, avoid: set[str]):
    """The phrase with one content word swapped for a lexicon neighbour (``grab`` for ``take``), so the
    weights of the lexicon features are learned the way they are used: on words training never saw."""
    own = [sent.tokens[i] for i in sent.phrase(view.id).words
           if sent.tokens[i].pos in ("NOUN", "VERB", "ADJ") and sent.tokens[i].lemma.isalpha()]
    if not own:
        return None
    tok = rng.choice(own)
    cands = [w for w in lexicon.neighbours(tok.lemma, tok.pos) if w not in avoid]
    if not cands:
        return None
    new = rng.choice(cands)
    drop = {f"w={tok.lower}", f"l={tok.lemma}"}
    ss = lexicon.supersense(tok.lemma, tok.pos)
    if ss:
        drop.add(f"ss={ss}")
    ling = [f for f in view.ling if f not in drop] + [f"w={new}", f"l={new}"]
    new_ss = lexicon.supersense(new, tok.pos)
    if new_ss:
        ling.append(f"ss={new_ss}")
    words = tuple(new if w in (tok.lower, tok.lemma) else w for w in view.content_words)
    return ling, words


@dataclass(frozen=True)
class BuildSettings:
    """What one round of example building uses besides the sentences."""

    anchors: dict[str, frozenset[str]]
    lexicon: Lexicon | None
    rules: bool = True
    predict: "Callable[[int, AlignedSentence], dict[str, frozenset[Symbol]]] | None" = None
    unseen_rate: float = 0.0
    avoid: frozenset[str] = frozenset()
    seed: int = 0
    first_round: Examples | None = None
    #: The phrase lexicons' caches (word relations, base features: they depend only on the words, the anchors
    #: and the lexicon), shared by every range one process builds: a forked worker keeps its own copy
    #: across the ranges it is given.
    caches: dict = field(default_factory=dict, compare=False, repr=False)


def _rule_candidates(plex: PhraseLexicon) -> list[list[str]]:
    return [[f"rule={r}", f"rulefam={fam}"] + plex.features(r) for fam, names in RULE_FAMILIES.items() for r in names]


def _rule_labels(gold: frozenset[Symbol], world: World) -> list[int]:
    used: set[str] = set()
    for s in gold:
        used |= rule_symbols(s, world)
    return [1 if r in used else 0 for names in RULE_FAMILIES.values() for r in names]


def _build_range(data: Sequence[AlignedSentence], lo: int, hi: int, st: BuildSettings) -> Examples:
    """The examples of sentences ``lo``..``hi`` (see :func:`build_examples`)."""
    b = Examples()
    cache: dict = st.caches.setdefault("lexicon", {})
    # as the grounder keeps it: phrases of the same words share base features
    base_cache: BaseFeatureCache = st.caches.setdefault("base", BaseFeatureCache())
    rule_blocks: dict[str, FeatureRows] = {}

    def rules_of(plex: PhraseLexicon) -> FeatureRows:
        block = rule_blocks.get(plex.key)
        if block is None:
            block = rule_blocks[plex.key] = b.rule_block(_rule_candidates(plex))
        return block
    wf_cache: dict[int, WorldFeatures] = {}
    first = st.first_round
    for k in range(lo, hi):
        a = data[k]
        rng = random.Random(f"{st.seed}:{k}")   # per sentence: the same draws however sentences are shared out
        b.unaligned_spans += a.unaligned_spans
        wf = wf_cache.setdefault(id(a.world), WorldFeatures(a.world))
        views = phrase_views(a.sentence, st.lexicon, a.first)
        children = a.gold if st.predict is None else st.predict(k, a)
        local = local_sources(a.sentence, views, children)
        true_local = local_sources(a.sentence, views, a.gold) if first is not None else local
        for p in a.sentence.bottom_up():
            if p.id not in a.gold:
                continue
            view = views[p.id]
            plex = PhraseLexicon(view.content_words, st.anchors, st.lexicon, cache, base_cache)
            desc = _sources(a.sentence, views, p, children)
            gold = a.gold[p.id]
            keep = frozenset(sub for g in gold for sub in g.walk())
            later = _later_siblings(a.sentence, p)
            sib = sibling_sources(a.sentence, views, p, {c: children.get(c, frozenset()) for c in later})
            row = first.row_of.get((k, p.id)) if first is not None else None
            b.phrases += 1
            rule_labels = _rule_labels(gold, a.world) if st.rules else None

            def add_row(ling: Sequence[str], words_lex: PhraseLexicon) -> tuple[int, set[Symbol]]:
                """One row: the phrase's candidates as these words make them (the phrase's own, or a
                simulated-unseen copy's), with its rule candidates; its index and the symbols generated."""
                cands = Generator(wf, a.context, words_lex, view.type, view.span, desc, None, p.parent is None,
                                  keep=keep, local=local[p.id], siblings=sib).generate()
                have = {c.symbol for c in cands}
                out = b.add_phrase(ling, [c.feats for c in cands], [1 if c.symbol in gold else 0 for c in cands],
                                   len(gold & have), len(gold - have))
                if rule_labels is not None:
                    b.add_rules(rules_of(words_lex), rule_labels)
                return out, have
            if row is not None and local[p.id] == true_local[p.id] and desc == _sources(a.sentence, views, p, a.gold) \
                    and sib == sibling_sources(a.sentence, views, p, {c: a.gold.get(c, frozenset()) for c in later}):
                b.repeats.append(row)
                b.unreachable += first.missed[row]
                b.positives += first.counts[row]
            else:
                b.row_of[k, p.id], have = add_row(view.ling, plex)
                b.unreachable += len(gold - have)
                b.positives += len(gold & have)
            if st.unseen_rate and st.lexicon is not None and rng.random() < st.unseen_rate:
                variant = _unseen_variant(view, a.sentence, st.lexicon, rng, st.avoid)
                if variant is not None:
                    vling, vwords = variant
                    add_row(vling, PhraseLexicon(vwords, st.anchors, st.lexicon, cache, base_cache))
    return b


def _build_chunk(state: tuple, lo: int, hi: int) -> Examples:
    data, settings = state
    return _build_range(data, lo, hi, settings)


def build_examples(data: Sequence[AlignedSentence], anchors: dict[str, frozenset[str]], lexicon: Lexicon | None,
                   rules: bool = True, predict: Callable[[int, AlignedSentence], dict[str, frozenset[Symbol]]] | None = None,
                   unseen_rate: float = 0.0, avoid: Iterable[str] = (), seed: int = 0,
                   first_round: Examples | None = None, workers: int | None = None) -> Examples:
    """Examples for every aligned phrase. Descendants' groundings are the true ones, or, with
    ``predict`` (sentence index and sentence -> phrase groundings), what a first-round model predicts for
    them: each worker grounds its own sentences, right before building their examples. With
    ``unseen_rate``, that share of phrases is also added with one word swapped for a lexicon
    neighbour outside ``avoid`` (the lexical holdout's words are never used), drawn per sentence
    from ``seed``.

    With ``predict`` and ``first_round`` (what this function built from the true groundings), a phrase
    whose descendants, later siblings and earlier phrases were predicted right would get the very examples
    it got in the first round: it is not built again but listed in ``repeats`` (its first-round row), for
    the caller to count those examples twice. Its simulated-unseen copy is still drawn and built.

    Sentences are independent: on a multi-core machine forked workers share them, and the examples are
    the same (:func:`forked_map`)."""
    if first_round is not None and rules:
        raise ValueError("a later round builds no rule examples: a repeated phrase would have none")
    settings = BuildSettings(anchors, lexicon, rules, predict, unseen_rate, frozenset(avoid), seed, first_round)
    parts = forked_map(_build_chunk, len(data), (data, settings), workers)
    return parts[0] if len(parts) == 1 else merge(parts)


#: Below this many sentences work is done in this process (forking costs more).
PARALLEL_MIN = 400
#: At most this many forked workers share training's work (one per core of the 2-core machines).
FORKED_WORKERS = 2
#: Work is cut into this many ranges per worker, so that a worker that drew quick ones takes more.
CHUNKS_PER_WORKER = 6
_FORKED: tuple | None = None


def _run_forked(job: tuple[Callable, int, int]):
    fn, lo, hi = job
    return fn(_FORKED, lo, hi)


def forked_map(fn: Callable[[Any, int, int], Any], n: int, state: Any, workers: int | None = None) -> list:
    """``fn(state, lo, hi)`` over consecutive ranges covering ``0..n``, in order: in forked workers that
    share ``state`` (inherited, not pickled) when the machine has two cores and there is enough work,
    else in one call in this process."""
    global _FORKED
    import multiprocessing
    workers = workers if workers is not None else min(FORKED_WORKERS, usable_cores())
    if workers < 2 or n < PARALLEL_MIN or "fork" not in multiprocessing.get_all_start_methods():
        return [fn(state, 0, n)]
    step = -(-n // (CHUNKS_PER_WORKER * workers))
    jobs = [(fn, i, min(i + step, n)) for i in range(0, n, step)]
    _FORKED = state
    try:
        with multiprocessing.get_context("fork").Pool(workers) as pool:
            return pool.map(_run_forked, jobs)
    finally:
        _FORKED = None


def predicted_phrases(g, a: AlignedSentence) -> dict[str, frozenset[Symbol]]:
    """What grounder ``g`` grounds the phrases under the root of a training sentence to, given its true
    context (:meth:`Grounder.ground_below_root`: the examples never read a root's predicted grounding).
    Chosen by cross-validation: 4-fold by world, 67.6% sentence exact against 67.5% when the root picked the
    children's combination, and the second round's examples build in about 5 s less."""
    return g.ground_below_root(a.sentence, a.world, a.context, a.first)


def _parse_chunk(state: tuple, lo: int, hi: int) -> list:
    parser, entries = state
    return parser.parse_many(_corpus_texts(entries[lo:hi]))


def parse_entries(parser: Parser, entries: Sequence, workers: int | None = None) -> list:
    """Every entry's text parsed with the corpus's sentence boundaries (in forked workers on a multi-core
    machine, the parses being the same, when the parser says it keeps no state of its own: ``forkable``)."""
    workers = workers if getattr(parser, "forkable", False) else 1
    return [p for part in forked_map(_parse_chunk, len(entries), (parser, entries), workers) for p in part]


def _names(index: dict[str, int]) -> list[str]:
    out = [""] * len(index)
    for f, i in index.items():
        out[i] = f
    return out


def repeat_weights(n_phrases: int, repeats: Sequence[int]) -> np.ndarray:
    """Per phrase row: 1 plus how often ``repeats`` lists it (its examples count that many times)."""
    return 1.0 + np.bincount(np.asarray(repeats, dtype=np.int64), minlength=n_phrases)[:n_phrases]


def _train_rules(ex: Examples, ling: dict[str, int], l2: float, max_iter: int
                 ) -> tuple[dict[str, int], np.ndarray, dict, np.ndarray]:
    """The first-pass model (which rule symbols, admissible kinds, colours, relations, actions, a phrase
    uses), then the count factor's (how many groundings the words ask for, those the candidates miss
    included) over the same linguistic rows."""
    rule_sym = symbol_index(ex.vocab, ex.rule_cands)
    rds = to_dataset(ex, ling, rule_sym, rules=True)
    RW, stats = train_weights(rds, l2=l2, max_iter=max_iter)
    CW = train_counts(rds.L, np.asarray(ex.counts) + np.asarray(ex.missed), l2=l2)
    return rule_sym, RW, stats, CW


@contextmanager
def _collector_paused() -> Iterator[None]:
    """The cyclic garbage collector off for a while. Training allocates millions of small container objects
    (feature lists, candidates, parses) that all live until it ends; the collector would scan them over and
    over as they pile up. What training leaves as cyclic garbage is small and collected afterwards."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


@contextmanager
def _blas_in_one_thread() -> Iterator[None]:
    """OpenBLAS (numpy's and scipy's) limited to one thread while training. Training runs its own threads
    and forked workers on every core; OpenBLAS's threads, which spin for a while after each dot product,
    took cores from them (with them, the round-2 optimization ran in twice the time)."""
    import scipy.linalg.blas  # noqa: F401 - loaded now, so that its OpenBLAS is limited too
    from threadpoolctl import threadpool_limits
    with threadpool_limits(limits=1, user_api="blas"):
        yield


@_collector_paused()
@_blas_in_one_thread()
def train(entries: Sequence, l2: float = L2, max_iter: int = MAX_ITER, negative_rate: float = NEGATIVE_RATE,
          parser: Parser | None = None, lexicon: Lexicon | None | bool = True, families: Sequence[str] = (),
          rounds: int = 2, beam: int = 3, unseen_rate: float = UNSEEN_RATE,
          avoid_words: Iterable[str] | None = None, progress=None) -> Model:
    """Train a model on corpus entries. ``families`` lists feature-family prefixes to drop (ablations).

    With ``rounds=2`` a second round adds examples whose descendants carry the first
    round's predictions (the true labels stay), warm-started from the first round.
    """
    t0 = time.perf_counter()
    lex = load_lexicon() if lexicon is True else (lexicon or None)
    parser = parser or Parser()
    entries = list(entries)
    parses = parse_entries(parser, entries)
    vocab = vocabulary(s for p in parses for s in p.sentences)
    speller = Speller(vocab, lex, parser)
    # Misspelt words and shorthand train as the words they stand for, parsed as such.
    data = aligned_sentences(entries, parser, speller.fix_many, parses, workers=None)
    t_parse = time.perf_counter()
    anchors = learn_anchors(data)
    avoid = set(avoid_words) if avoid_words is not None else _holdout_words()
    built = build_examples(data, anchors, lex, unseen_rate=unseen_rate, avoid=avoid)
    drop = tuple(families)
    ex = built.without(drop) if drop else built
    t_feats = time.perf_counter()
    ling_index = linguistic_index(ex, MIN_LING_COUNT)
    sym_index = symbol_index(ex.vocab, ex.cands)
    # HDCG's first-pass (rule) model and the count factor train alongside: each fills the time the other
    # spends in serial steps
    with ThreadPoolExecutor(1, thread_name_prefix="rules") as side:
        rules = side.submit(_train_rules, ex, ling_index, l2, max_iter)
        ds = to_dataset(ex, ling_index, sym_index, negative_rate, random.Random(0))
        W, stats = train_weights(ds, l2=l2, max_iter=max_iter, names=(_names(ling_index), _names(sym_index)))
        t_round1 = time.perf_counter()
        rule_sym, RW, rstats, CW = rules.result()
    t_rules = time.perf_counter()
    stats2 = None
    repeated = 0
    if rounds >= 2:
        # Round 2: parents learn from the children groundings the model really predicts, so they can
        # correct the usual mistakes (a noun phrase that could not see a relation spaCy put elsewhere).
        first = Model(ling_index, sym_index, W, anchors, RW, rule_sym, CW, {})
        from .infer import Grounder
        g = Grounder(first, beam=beam, mode="hmdcg", lexicon=lex)
        b2 = build_examples(data, anchors, lex, rules=False, predict=lambda k, a: predicted_phrases(g, a),
                            unseen_rate=unseen_rate, avoid=avoid, seed=1, first_round=built)
        both = merge([built, b2], vocab=built.vocab)
        both = both.without(drop) if drop else both
        repeated = len(b2.repeats)
        ling2 = linguistic_index(both, MIN_LING_COUNT)   # a repeated phrase counts twice, as its examples do
        sym2 = symbol_index(both.vocab, both.cands)
        init = np.zeros((len(ling2), len(sym2)))
        li = np.array([ling2[f] for f in ling_index]), np.array([ling_index[f] for f in ling_index])
        sj = [(sym2[f], j) for f, j in sym_index.items() if f in sym2]
        init[np.ix_(li[0], [a for a, _ in sj])] = W[np.ix_(li[1], [b for _, b in sj])]
        ds = to_dataset(both, ling2, sym2, negative_rate, random.Random(0))
        ds.weight *= repeat_weights(len(both), both.repeats)[ds.phrase]
        W, stats2 = train_weights(ds, l2=l2, max_iter=max_iter, init=init, names=(_names(ling2), _names(sym2)))
        RW2 = np.zeros((len(ling2), RW.shape[1]))
        RW2[li[0]] = RW[li[1]]
        CW2 = np.zeros((len(ling2), CW.shape[1]))
        CW2[li[0]] = CW[li[1]]
        ling_index, sym_index, RW, CW = ling2, sym2, RW2, CW2
        built.unreachable += b2.unreachable
    t1 = time.perf_counter()
    meta = {"entries": [e.id for e in entries], "sentences": len(data), "phrases": built.phrases,
            "examples": int(round(float(ds.weight.sum()))) if negative_rate == 1.0 else int(ds.y.size),
            "example_rows": int(ds.y.size), "repeated_phrases": repeated, "positives": built.positives, "unreachable": built.unreachable,
            "unaligned_spans": built.unaligned_spans, "l2": l2, "negative_rate": negative_rate,
            "dropped_families": list(families), "unseen_rate": unseen_rate, "optimizer": stats, "optimizer_round2": stats2, "rounds": rounds,
            "rule_optimizer": rstats,
            "timings_ms": {"parse": round((t_parse - t0) * 1000, 1), "features": round((t_feats - t_parse) * 1000, 1),
                           "optimize": round((t1 - t_feats) * 1000, 1), "total": round((t1 - t0) * 1000, 1),
                           "round1_ms": round((t_round1 - t_feats) * 1000, 1),
                           "rules_and_counts_ms": round((t_rules - t_round1) * 1000, 1),  # beyond round 1
                           "round2_ms": round((t1 - t_rules) * 1000, 1)},  # its predictions included
            "lexicon": lex is not None,
            "vocabulary": vocab}
    logger.info("trained on %d sentences, %d examples in %.1f s", len(data), ds.y.size, t1 - t0)
    return Model(ling_index, sym_index, W, anchors, RW, rule_sym, CW, meta)
