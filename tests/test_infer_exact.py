"""The optimized search gives exactly what the straightforward search gives.

``ReferenceGrounder`` below is the search as it was written before the speed-ups: a new candidate generation
and a numpy scoring for every child combination, sources rebuilt by :func:`infer._sources`, a hypothesis for
every assignment. The grounder must agree with it bit for bit (groundings, per-symbol probabilities,
log-probabilities) on corpus monologues, with each of its ways of summing logits, and needs no more factor
evaluations: it stops a phrase's search at the child combinations that can no longer change its result.
"""
import math

import numpy as np
import pytest

from corpora.format import load_corpus
from lang2ltl import infer
from lang2ltl.candidates import Candidate, Generator, PhraseLexicon
from lang2ltl.default_model import load_model
from lang2ltl.discourse import Context
from lang2ltl.features import phrase_views
from lang2ltl.infer import (Grounder, Hyp, SentenceResult, _child_combos, _later_siblings, _ranked_logits, _sources,
                            kbest_assignments, local_sources, needs_local, root_kbest, sibling_sources,
                            with_instruction_belief)
from lang2ltl.parse import Parser


class ReferenceGrounder(Grounder):
    """The straightforward search (the code before the speed-ups)."""

    def ground_sentence(self, sent, world, ctx, first=False, extra_sources=()):
        evals0 = self.factor_evaluations
        sent = self.speller.fix(sent)   # the result carries the repaired sentence, whose phrases it grounds
        generated: dict = {}
        first_pass = self._ref_search(sent, world, ctx, first, extra_sources, None, generated)
        if needs_local(sent):
            views = phrase_views(sent, self.lexicon, first, self.backoff)
            best = first_pass[sent.root.id][0].groundings()
            hyps = self._ref_search(sent, world, ctx, first, extra_sources, local_sources(sent, views, best),
                                    generated)
        else:
            hyps = first_pass
        best = hyps[sent.root.id][0]
        phrases = best.groundings()
        probs = {pid: dict(pp) for pid, pp in best.probs}
        return SentenceResult(sent, phrases[sent.root.id], phrases, probs, best.logp,
                              self.factor_evaluations - evals0, 0.0)

    def _ref_search(self, sent, world, ctx, first, extra_sources, local, generated):
        wf = self.world_features(world)
        views = phrase_views(sent, self.lexicon, first, self.backoff)
        ctx_used = ctx if self.contextual else Context()
        hyps = {}
        rank_of = self._sym_rank()[0]
        for p in sent.bottom_up():
            view = views[p.id]
            combos = _child_combos([hyps[c.id] for c in sent.children(p)], self.beam)
            ling_ids, ranked, log_count = self._phrase_scores(view.ling)
            plex = PhraseLexicon(view.content_words, self.model.anchors, self.lexicon, self._lex_cache)
            adm = self._admissible_cached(view, ling_ids, plex) if self.hierarchical else None
            if log_count is not None and adm is not None and adm.instruction is not None and p.parent is None:
                log_count = with_instruction_belief(log_count, adm.instruction)
            out = []
            sib = sibling_sources(sent, views, p, {c: hyps[c][0].groundings()[c] for c in _later_siblings(sent, p)})
            for combo_logp, combo in combos:
                merged = {}
                for h in combo:
                    merged.update(h.ground)
                desc = _sources(sent, views, p, merged) + list(extra_sources)
                loc = (local or {}).get(p.id, ())
                key = (p.id, tuple(desc), adm, tuple(loc), tuple(sib))
                hit = generated.get(key)
                if hit is None:
                    rank = lambda cs, row=ranked: _ranked_logits(row, rank_of, cs)  # noqa: E731
                    cands = Generator(wf, ctx_used, plex, view.type, view.span, desc, adm, p.parent is None,
                                      rank, local=loc, siblings=sib).generate()
                    logits = _ranked_logits(ranked, rank_of, cands)
                    best = []
                    if p.parent is None:  # a root keeps only well-formed goals (part of the search, not a speed-up)
                        lc = None if log_count is None else [float(x) for x in log_count]
                        assignments = root_kbest(np.asarray(logits, dtype=float).tolist(), self.beam, lc, cands)
                    else:
                        assignments = kbest_assignments(logits, self.beam, log_count)
                    for lp, chosen in assignments:
                        syms = frozenset(cands[i].symbol for i in chosen)
                        probs = tuple((cands[i].symbol, float(1 / (1 + math.exp(-logits[i]))))
                                      for i in sorted(chosen))
                        best.append((lp, syms, probs))
                    hit = generated[key] = (len(cands), best)
                n_cands, best = hit
                self.factor_evaluations += n_cands
                ground = tuple(sorted(merged.items()))
                below = sum((h.probs for h in combo), ())
                for lp, syms, probs in best:
                    out.append(Hyp(combo_logp + lp, ground + ((p.id, syms),), below + ((p.id, probs),)))
            out.sort(key=lambda h: -h.logp)
            hyps[p.id] = out[:self.beam]
        return hyps


def _dump(results, evaluations: bool = True):
    """Everything a result says, floats by their exact representation (and, unless told not to, its work)."""
    return [(r.sentence.index, sorted(map(str, r.root)),
             sorted((pid, sorted(map(str, syms))) for pid, syms in r.phrases.items()),
             sorted((pid, sorted((str(s), repr(x)) for s, x in pp.items())) for pid, pp in r.probs.items()),
             repr(r.logp)) + ((r.factor_evaluations,) if evaluations else ()) for r in results]


@pytest.fixture(scope="module")
def monologues():
    """A few corpus monologues, parsed: some with a second (pronoun) pass, some with several sentences."""
    parser = Parser()
    entries = load_corpus()
    picked, two_pass = [], 0
    for e in entries[::7]:
        parse = parser.parse(e.text, [s.span for s in e.sentences])
        local = any(needs_local(s) for s in parse.sentences)
        if local and two_pass < 4 or len(picked) < 8 and len(e.sentences) >= 2:
            picked.append((e.world(), parse))
            two_pass += local
        if len(picked) >= 12 and two_pass >= 4:
            break
    assert two_pass >= 2
    return picked


@pytest.mark.parametrize("mode", ["hmdcg", "dcg"])
def test_search_matches_the_straightforward_search(monologues, mode):
    model = load_model()
    fast, ref = Grounder(model, 3, mode), ReferenceGrounder(model, 3, mode)
    fewer = 0
    for world, parse in monologues:
        got, want = fast.ground(parse, world)[1], ref.ground(parse, world)[1]
        assert _dump(got, False) == _dump(want, False)
        assert all(a.factor_evaluations <= b.factor_evaluations for a, b in zip(got, want))
        fewer += sum(a.factor_evaluations < b.factor_evaluations for a, b in zip(got, want))
    assert fewer > 0   # the bound does cut searches short


@pytest.mark.parametrize("sum_mode", ["numpy", "direct"])
def test_every_way_of_summing_logits_gives_the_same_search(monologues, monkeypatch, sum_mode):
    model = load_model()
    ref = Grounder(model, 3, "hmdcg")
    want = [_dump(ref.ground(parse, world)[1]) for world, parse in monologues[:5]]
    monkeypatch.setattr(infer, "_sum_mode", lambda: sum_mode)
    fast = Grounder(model, 3, "hmdcg")
    assert [_dump(fast.ground(parse, world)[1]) for world, parse in monologues[:5]] == want


def test_python_sums_are_numpys_sums():
    assert infer._sum_mode() in ("python", "numpy", "direct")
    if infer._sum_mode() != "python":
        pytest.skip("numpy sums differently here: logits are summed by numpy")
    rng = np.random.default_rng(7)
    for n in list(range(0, 140)) + [255, 256, 257, 300, 517]:
        for _ in range(3):
            a = rng.standard_normal(n) * 10.0 ** rng.integers(-9, 10, n)
            want = float(np.add.reduce(a))
            got = infer._np_sum(a.tolist())
            assert got == want and math.copysign(1, got) == math.copysign(1, want), n


def test_memoized_logits_equal_the_grouped_numpy_logits():
    model = load_model()
    g = Grounder(model)
    rank_of, _ = g._sym_rank()
    names = sorted(model.sym)
    rng = np.random.default_rng(3)
    _, row, _ = g._phrase_scores(("bias", "t=NP", "w=red", "l=cube"))
    cands = []
    for k in range(300):
        feats = set(rng.choice(names, int(rng.integers(0, 25)), replace=False).tolist())
        if k % 4 == 0:
            feats.add("no such feature")
        cands.append(Candidate(None, feats))
    want = _ranked_logits(row, rank_of, cands).tolist()
    memo: dict = {}
    assert infer._ranked_logits_memo((row, row.tolist()), rank_of, cands, None) == want
    assert infer._ranked_logits_memo((row, row.tolist()), rank_of, cands[::2], memo) == want[::2]
    assert infer._ranked_logits_memo((row, row.tolist()), rank_of, cands, memo) == want  # half from the memo
    assert infer._kbest(want[:12], 5, [-1.0, -2.0, -0.5, -3.0]) == kbest_assignments(np.array(want[:12]), 5,
                                                                                       np.array([-1.0, -2.0, -0.5, -3.0]))
