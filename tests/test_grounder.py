"""The grounder: features, candidates, the objective's gradient, exact search, trained behaviour, plan."""
import dataclasses
import itertools
import json
import math
import subprocess
import sys
import time

import numpy as np
import pytest
import scipy.sparse as sp

from lang2ltl import candidates as cand_mod
from lang2ltl import infer
from lang2ltl.candidates import Candidate, Generator, PhraseLexicon, Source, WorldFeatures
from lang2ltl.default_model import default_grounder, load_model
from lang2ltl.discourse import Context
from lang2ltl.features import phrase_views
from lang2ltl.infer import Grounder, kbest_assignments
from lang2ltl.model import ActiveObjective, Dataset, Model, active_pairs, log_sigmoid, objective
from lang2ltl.parse import Parser
from lang2ltl.symbols import Symbol, parse_symbol
from lang2ltl.world import parse_world

WORLD = parse_world({"objects": [
    {"id": "r1", "type": "cube", "color": "red", "position": [-0.05, 0.20, 0.02]},
    {"id": "r2", "type": "cube", "color": "red", "position": [-0.15, -0.22, 0.02]},
    {"id": "b1", "type": "cube", "color": "blue", "position": [-0.05, -0.20, 0.02]},
    {"id": "left_bin", "type": "bin", "position": [-0.10, 0.45, 0.0]},
    {"id": "right_bin", "type": "bin", "position": [-0.10, -0.45, 0.0]},
]})


@pytest.fixture(scope="module")
def parser():
    return Parser()


def test_linguistic_features_carry_words_structure_and_child_words(parser):
    sent = parser.parse("Then put the red one in the left bin.").sentences[0]
    views = phrase_views(sent, None, True)
    root = views[sent.root.id]
    assert {"bias", "t=VP", "root", "sent0", "w=put", "l=put", "ct=ADVP", "cw=then", "ct=PP"} <= set(root.ling)
    pp = next(v for v in views.values() if v.type == "PP")
    assert {"w=in", "cw=left", "cw=bin"} <= set(pp.ling)
    np_ = next(v for v in views.values() if v.type == "NP" and "w=red" in v.ling)
    assert "w=one" in np_.ling and np_.content_words[:2] == ("red", "one") or "red" in np_.content_words


def _gen(ptype, desc, ctx=Context(), is_root=False, words=()):
    plex = PhraseLexicon(words, {}, None, {})
    return Generator(WorldFeatures(WORLD), ctx, plex, ptype, (0, 40), desc, None, is_root).generate()


def _src(sym, ptype="NP", span=(5, 10), depth=1, dep="dobj"):
    return Source(parse_symbol(sym, WORLD), "x", depth, ptype, dep, span)


def test_candidates_compose_from_descendants():
    pp = {str(c.symbol) for c in _gen("PP", [_src("left_bin", "NP", (20, 32))])}
    assert "in(left_bin)" in pp and "on(table)" in pp and "next_to(left_bin)" in pp
    vp = _gen("VP", [_src("r1"), _src("in(left_bin)", "PP", (20, 32)), _src("arm(left)", "PP", (33, 40))],
              is_root=True)
    by = {str(c.symbol): c for c in vp}
    assert "place(object=r1, region=in(left_bin))" in by
    assert "place(object=r1, region=in(left_bin), arm=left)" in by
    assert "never(place(object=r1, region=in(left_bin)))" in by
    assert "act:o_before_r" in by["place(object=r1, region=in(left_bin))"].feats
    assert "act:arm_unused" in by["place(object=r1, region=in(left_bin))"].feats
    np_ = {str(c.symbol) for c in _gen("NP", [])}
    assert {"r1", "b1", "left_bin", "all(colour=red)", "missing(colour=purple, type=cube)"} <= np_


def test_candidate_features_use_spatial_facts_and_context():
    ctx = infer.advance(Context(), 0, [parse_symbol("pick(object=b1)", WORLD)], "pick up the blue one")
    np_ = {str(c.symbol): c for c in _gen("NP", [_src("left", "PP", (12, 20))], ctx=ctx)}
    assert "c:obj1" in np_["b1"].feats and "c:held1" in np_["b1"].feats and "c:obj1" not in np_["r1"].feats
    assert "a:sat:left" in np_["r1"].feats and "a:uns:left" in np_["r2"].feats
    assert "sp:side_left" in np_["r1"].feats


def _tiny_dataset(rng):
    n_ph, n_l, n_q = 6, 5, 4
    L = sp.csr_matrix((rng.random((n_ph, n_l)) < 0.5).astype(float))
    rows = rng.integers(0, n_ph, 20)
    Q = sp.csr_matrix((rng.random((20, n_q)) < 0.5).astype(float))
    y = (rng.random(20) < 0.4).astype(float)
    return Dataset(L, Q, rows, y, rng.random(20) + 0.5)


def test_actions_see_a_cube_already_in_place_and_wrappers_see_a_cube_yet_to_arrive():
    world = parse_world({"objects": [
        {"id": "r1", "type": "cube", "color": "red", "position": [-0.05, 0.20, 0.02]},
        {"id": "r2", "type": "cube", "color": "red", "position": [-0.10, 0.45, 0.05], "on": "left_bin"},
        {"id": "y1", "type": "cube", "color": "yellow", "position": [-0.05, -0.20, 0.02], "arrives_at_ms": 3000},
        {"id": "left_bin", "type": "bin", "position": [-0.10, 0.45, 0.0]},
    ]})
    wf = WorldFeatures(world)
    sym = lambda t: parse_symbol(t, world)  # noqa: E731
    assert wf.already_there(sym("r2"), sym("in(left_bin)")) and not wf.already_there(sym("r1"), sym("in(left_bin)"))
    assert wf.already_there(sym("r1"), sym("on(table)")) and not wf.already_there(sym("r2"), sym("on(table)"))
    assert not wf.already_there(sym("all(colour=red)"), sym("in(left_bin)"))   # r1 is not in it
    assert not wf.already_there(sym("y1"), sym("on(table)"))   # not there yet
    assert wf.arrival(sym("place(object=r1, region=on(y1))")) == "obj"
    assert wf.arrival(sym("place(object=all(colour=yellow), region=in(left_bin))")) == "set"
    assert wf.arrival(sym("place(object=all(colour=red), region=in(left_bin))")) is None
    plex = PhraseLexicon((), {}, None, {})
    sense = Source(sym("sense(object=y1)"), "x", 1, "SBAR", "advcl", (0, 20))
    desc = [sense, Source(sym("y1"), "x", 2, "NP", "nsubj", (5, 12)), Source(sym("r1"), "x", 1, "NP", "dobj", (25, 30)),
            Source(sym("on(y1)"), "x", 1, "PP", "prep", (31, 40))]
    by = {str(c.symbol): c for c in Generator(wf, Context(), plex, "VP", (0, 40), desc, None, True).generate()}
    wrapped = by["whenever(place(object=r1, region=on(y1)))"].feats
    assert {"wrap:whenever_arriving_obj", "wrap:sense_in_action"} <= wrapped
    assert "wrap:whenever_arriving_obj" not in by["place(object=r1, region=on(y1))"].feats
    kept = {str(c.symbol): c for c in Generator(wf, Context(), plex, "VP", (0, 40),
                                                [Source(sym("r2"), "x", 1, "NP", "nsubj", (0, 10)),
                                                 Source(sym("in(left_bin)"), "x", 1, "PP", "prep", (11, 30))],
                                                None, True).generate()}
    assert "act:r_holds" in kept["place(object=r2, region=in(left_bin))"].feats


def test_objective_over_repeated_phrase_rows_equals_a_per_candidate_reference():
    """Phrases with the same linguistic features share one row of L @ W; the value and the gradient
    are still those of the plain per-candidate sums."""
    rng = np.random.default_rng(3)
    base = (rng.random((4, 6)) < 0.5).astype(float)
    L = sp.csr_matrix(base[[0, 1, 0, 2, 1, 3, 0]])            # 7 phrases, 4 distinct rows
    n_c, n_q = 25, 5
    phrase = rng.integers(0, 7, n_c)
    Q = sp.csr_matrix((rng.random((n_c, n_q)) < 0.5).astype(float))
    y = (rng.random(n_c) < 0.4).astype(float)
    w = rng.random(n_c) + 0.5
    data = Dataset(L, Q, phrase, y, w)
    assert data.Lu.shape[0] == 4
    theta = rng.normal(0, 0.5, 6 * n_q)
    W = theta.reshape(6, n_q)
    value, grad = 0.5 * 0.3 * float(theta @ theta), 0.3 * theta.copy()
    Ld, Qd = L.toarray(), Q.toarray()
    for i in range(n_c):
        z = float(Ld[phrase[i]] @ W @ Qd[i])
        sgn = 1.0 if y[i] > 0 else -1.0
        value += w[i] * math.log1p(math.exp(-sgn * z))
        grad += w[i] * (1 / (1 + math.exp(-z)) - y[i]) * np.outer(Ld[phrase[i]], Qd[i]).ravel()
    got_value, got_grad = objective(theta, data, 0.3)
    assert math.isclose(got_value, value, rel_tol=1e-12)
    assert np.allclose(got_grad, grad, rtol=1e-12, atol=1e-12)


def test_active_objective_is_bit_identical_to_the_objective():
    """train_weights' objective over the active pairs gives the very value and gradient (restricted to
    those pairs) of the dense-form objective, so L-BFGS takes the same steps."""
    rng = np.random.default_rng(5)
    base = (rng.random((4, 7)) < 0.5).astype(float)
    L = sp.csr_matrix(base[[0, 1, 0, 2, 1, 3, 0, 2]])
    n_c, n_q = 40, 6
    Q = sp.csr_matrix((rng.random((n_c, n_q)) < 0.5).astype(float))
    data = Dataset(L, Q, rng.integers(0, 8, n_c), (rng.random(n_c) < 0.4).astype(float), rng.random(n_c) + 0.5)
    rows, cols = active_pairs(data)
    keep = rng.random(len(rows)) < 0.8                      # as if some pairs were not allowed
    flat = (rows * n_q + cols)[keep]
    fast = ActiveObjective(data, flat)
    for _ in range(3):
        theta = np.zeros(7 * n_q)
        theta[flat] = rng.normal(0, 0.7, len(flat))
        value, grad = objective(theta, data, 0.3)
        got_value, got_grad = fast(theta[flat], 0.3)
        assert got_value == value and np.array_equal(got_grad, grad[flat])


def _random_dataset(rng, n_phrases: int, n_ling: int, n_cands: int, n_sym: int, density: float) -> Dataset:
    """Random 0/1 features, phrases, labels (30% true) and weights: an objective's test input."""
    L = sp.csr_matrix((rng.random((n_phrases, n_ling)) < density).astype(float))
    Q = sp.csr_matrix((rng.random((n_cands, n_sym)) < density).astype(float))
    return Dataset(L, Q, rng.integers(0, n_phrases, n_cands), (rng.random(n_cands) < 0.3).astype(float),
                   rng.random(n_cands) + 0.5)


@pytest.mark.parametrize("workers", [2, 3])
def test_threaded_objective_equals_the_active_objective(workers, monkeypatch):
    """Split over threads in blocks of candidates and cells, the objective sums the same terms in another
    order; train_weights with threads reaches the weights of one thread."""
    from lang2ltl.model import ThreadedObjective, train_weights
    rng = np.random.default_rng(7)
    n_c, n_q = 400, 8
    data = _random_dataset(rng, 30, 9, n_c, n_q, 0.4)
    rows, cols = active_pairs(data)
    flat = rows * n_q + cols
    serial = ActiveObjective(data, flat)
    threaded = ThreadedObjective(serial, workers)
    try:
        assert len(threaded.C) == workers and sum(c.shape[0] for c in threaded.C) == n_c
        for _ in range(3):
            theta = rng.normal(0, 0.7, len(flat))
            (v1, g1), (v2, g2) = serial(theta, 0.3), threaded(theta, 0.3)
            assert v2 == pytest.approx(v1, rel=1e-13) and np.allclose(g2, g1, rtol=1e-12, atol=1e-13)
    finally:
        threaded.close()
    from lang2ltl import model as model_mod
    monkeypatch.setattr(model_mod, "THREADED_MIN_ROWS", 1)
    calls = []
    monkeypatch.setattr(ThreadedObjective, "close", lambda self: calls.append(self) or self.pool.shutdown())
    one, _ = train_weights(data, max_iter=40, threads=1)
    two, _ = train_weights(data, max_iter=40, threads=workers)
    assert len(calls) == 1 and np.allclose(one, two, atol=1e-7) and np.abs(one).max() > 0.1


@pytest.mark.parametrize("max_iter", [3, 12, 500])
def test_own_lbfgs_takes_the_steps_of_scipys_lbfgsb(max_iter):
    """Training's L-BFGS follows scipy's L-BFGS-B without bounds: the same iterates (up to rounding) after
    a few iterations, after more, and at convergence, with the same number of function evaluations."""
    from scipy.optimize import minimize
    from lang2ltl.model import minimize_lbfgs
    rng = np.random.default_rng(11)
    n_q = 10
    data = _random_dataset(rng, 60, 12, 900, n_q, 0.3)
    rows, cols = active_pairs(data)
    fun = ActiveObjective(data, rows * n_q + cols)
    x0 = rng.normal(0, 0.1, len(rows))
    ref = minimize(fun, x0, args=(0.3,), jac=True, method="L-BFGS-B", options={"maxiter": max_iter, "gtol": 1e-5,
                                                                               "maxcor": 10})
    own = minimize_lbfgs(fun, x0, args=(0.3,), max_iter=max_iter, gtol=1e-5, memory=10)
    assert own["nit"] == ref.nit and own["nfev"] == ref.nfev and own["success"] == ref.success
    assert own["fun"] == pytest.approx(ref.fun, rel=1e-10) and np.allclose(own["x"], ref.x, atol=1e-7)
    assert max_iter < 500 or own["success"]


def test_gradient_matches_finite_differences():
    rng = np.random.default_rng(0)
    data = _tiny_dataset(rng)
    theta = rng.normal(0, 0.5, data.shape[0] * data.shape[1])
    _, grad = objective(theta, data, 0.3)
    eps = 1e-6
    for k in range(len(theta)):
        e = np.zeros_like(theta)
        e[k] = eps
        num = (objective(theta + e, data, 0.3)[0] - objective(theta - e, data, 0.3)[0]) / (2 * eps)
        assert math.isclose(num, grad[k], rel_tol=1e-4, abs_tol=1e-6)


def test_kbest_assignments_are_exact_with_and_without_a_count_factor():
    rng = np.random.default_rng(1)
    for trial in range(100):
        z = rng.normal(0, 2, rng.integers(0, 7))
        lc = np.log(rng.dirichlet(np.ones(4))) if trial % 2 else None
        got = kbest_assignments(z, 8, lc)
        brute = []
        for bits in itertools.product([0, 1], repeat=len(z)):
            s = frozenset(i for i, b in enumerate(bits) if b)
            score = sum(log_sigmoid(z[i]) if i in s else log_sigmoid(-z[i]) for i in range(len(z)))
            brute.append(score + (lc[min(len(s), 3)] if lc is not None else 0.0))
        assert np.allclose([g[0] for g in got], sorted(brute, reverse=True)[:8])


def test_a_root_is_never_a_temporal_marker_alone():
    """"After that, the green one goes on top": a root that is only "then" orders nothing, so the root's
    best assignments skip it (exactly: every other assignment keeps its rank and score)."""
    cands = [Candidate(Symbol("then")), Candidate(Symbol("first")), Candidate(parse_symbol("pick(object=r1)", WORLD))]
    zl, lc = [3.0, 0.5, -1.0], [math.log(p) for p in (0.05, 0.8, 0.1, 0.05)]
    plain = infer._kbest(zl, 12, lc)
    assert plain[0][1] == frozenset({0})             # "then" alone would win
    got = infer.root_kbest(zl, 3, lc, cands)
    assert [c for _, c in got] == [c for _, c in plain if not c or not c <= {0, 1}][:3]
    assert all(math.isclose(a, b) for (a, _), (b, _) in zip(got, [x for x in plain if not x[1] or 2 in x[1]]))
    assert frozenset({0, 2}) in [c for _, c in got]   # "then" with an instruction is fine
    assert [c for _, c in infer.root_kbest([2.0], 2, None, [Candidate(Symbol("then"))])] == [frozenset()]


def test_a_root_never_says_an_instruction_and_one_that_contains_it():
    """"place r1" and "first place r1, then pick b1" as two goals say the first twice: the root's best
    assignments skip every set holding both, and are otherwise the exact best."""
    syms = ["place(object=r1, region=in(left_bin))", "pick(object=b1)",
            "sequence(first=place(object=r1, region=in(left_bin)), then=pick(object=b1))", "never(pick(object=b1))"]
    cands = [Candidate(parse_symbol(t, WORLD)) for t in syms]
    assert sorted(infer._nested_pairs(cands)) == [(0, 2), (1, 2), (1, 3)]
    zl = [2.0, 1.5, 1.8, 1.0]
    plain = infer._kbest(zl, 16, None)
    assert {0, 2} <= plain[0][1]                       # unconstrained, both would be chosen
    got = infer.root_kbest(zl, 5, None, cands)
    ok = [(lp, c) for lp, c in plain if not ({0, 2} <= c or {1, 2} <= c or {1, 3} <= c)]
    assert [c for _, c in got] == [c for _, c in ok][:5]
    assert all(math.isclose(a, b) for (a, _), (b, _) in zip(got, ok))
    assert len(infer.root_kbest(zl, 50, None, cands)) == len(ok)   # all of them, when fewer than asked


@pytest.mark.parametrize("lookahead", [2, 64])
def test_a_root_crowded_with_ill_formed_assignments_is_repaired_in_bounded_time(lookahead, monkeypatch):
    """One likely action inside twelve likely sequences: nearly every good assignment holds a pair. The
    look-ahead is bounded; past it, the best ill-formed assignments lose their contained instruction and
    are scored as :func:`_kbest` scores any assignment."""
    act = "place(object=r1, region=in(left_bin))"
    picks = [f"pick(object={o}{a})" for o in ("r2", "b1") for a in ("", ", arm=left", ", arm=right")]
    seqs = [f"sequence(first={act}, then={p})" for p in picks] + [f"sequence(first={p}, then={act})" for p in picks]
    cands = [Candidate(parse_symbol(t, WORLD)) for t in [act] + seqs]
    zl = [4.0] + [3.0 - 0.01 * i for i in range(len(seqs))]
    lc = [math.log(p) for p in (0.01, 0.3, 0.5, 0.19)]
    monkeypatch.setattr(infer, "ROOT_LOOKAHEAD", lookahead)   # 2: the best 5 are all ill-formed, so repaired
    t0 = time.perf_counter()
    got = infer.root_kbest(zl, 3, lc, cands)
    assert time.perf_counter() - t0 < 1.0
    inside = infer._nested_pairs(cands)
    assert len(got) == 3 and all(infer._well_formed(c, frozenset(), inside) for _, c in got)
    assert all(math.isclose(lp, infer._assignment_logp(zl, lc, c)) for lp, c in got)
    assert [lp for lp, _ in got] == sorted((lp for lp, _ in got), reverse=True)
    best = infer._kbest(zl, 1, lc)[0]
    assert math.isclose(infer._assignment_logp(zl, lc, best[1]), best[0])   # the same score as the search's


def test_beam_search_equals_brute_force_on_a_small_tree(monkeypatch, parser):
    """Narrow test of the search: a stub generator gives each phrase three candidates whose logits
    depend on the children's groundings; the real inference code must find the brute-force optimum."""
    sent = parser.parse("put it in the bin").sentences[0]
    rng = np.random.default_rng(3)
    table = {}

    class Stub:
        def __init__(self, wf, ctx, plex, ptype, span, desc, adm=None, is_root=False, rank=None, **kw):
            self.key = (ptype, span, tuple(sorted(str(d.symbol) for d in desc if d.depth == 1)))

        def generate(self):
            out = []
            for j in range(3):
                c = Candidate(Symbol.obj(f"c{j}"))
                c.feats = {f"f{hash((self.key, j)) % 50}"}
                out.append(c)
            return out

    monkeypatch.setattr(infer, "Generator", Stub)
    feats = [f"f{i}" for i in range(50)]
    model = Model({"bias": 0}, {f: i for i, f in enumerate(feats)}, rng.normal(0, 2, (1, 50)))
    g = Grounder(model, beam=200, mode="mdcg", lexicon=False)
    g.lexicon = None
    result = g.ground_sentence(sent, WORLD, Context())

    # brute force: every phrase's every subset, children before parents
    order = sent.bottom_up()

    def best(i, assigned):
        if i == len(order):
            return 0.0
        p = order[i]
        desc = infer._sources(sent, {v: w for v, w in phrase_views(sent, None, False).items()}, p, assigned)
        cands = Stub(None, None, None, p.type, p.span, desc).generate()
        z = model.logits(model.phrase_row(np.array([0])), [sorted(c.feats) for c in cands])
        top = -1e9
        for bits in itertools.product([0, 1], repeat=len(cands)):
            chosen = frozenset(c.symbol for c, b in zip(cands, bits) if b)
            lp = sum(log_sigmoid(zz) if b else log_sigmoid(-zz) for zz, b in zip(z, bits))
            top = max(top, lp + best(i + 1, {**assigned, p.id: chosen}))
        return top

    assert math.isclose(result.logp, best(0, {}), rel_tol=1e-9)


@pytest.fixture(scope="module")
def grounder():
    return default_grounder()


def _roots(grounder, parser, world, text):
    parse = parser.parse(text)
    _, results = grounder.ground(parse, world)
    return [sorted(map(str, r.root)) for r in results]


def test_trained_model_resolves_it_from_the_previous_sentence(grounder, parser):
    roots = _roots(grounder, parser, WORLD, "Pick up the blue cube. Put it in the right bin.")
    assert roots[1] == ["place(object=b1, region=in(right_bin))"]


def test_trained_model_cancels_with_never_mind(grounder, parser):
    roots = _roots(grounder, parser, WORLD, "Put the blue cube in the right bin. Never mind.")
    assert roots[1] == ["cancel"]


def test_trained_model_grounds_a_correction(grounder, parser):
    roots = _roots(grounder, parser, WORLD, "Put the red cube on the left in the left bin. Sorry, I meant on the blue cube.")
    assert roots[1] == ["correct(region=on(b1))"]
    roots = _roots(grounder, parser, WORLD,
                   "Put the red cube on the right in the right bin. No wait, put it on the blue cube instead.")
    assert roots[1] == ["correct(object=r2, region=on(b1))"]


PLAN_CASES = [
    ("Pick up the blue cube. Drop it in the right bin.", {"b1": "right_bin"}),
    ("Put the red cube on the left in the left bin. Then put the blue one in the right bin.",
     {"r1": "left_bin", "b1": "right_bin"}),
    ("Stack the blue cube on the red one on the right.", {"b1": "r2"}),
]


@pytest.mark.parametrize("text, moved", PLAN_CASES)
def test_plan_on_fixed_monologues_reaches_the_expected_final_state(tmp_path, text, moved):
    world = tmp_path / "w.json"
    world.write_text(json.dumps(WORLD.to_json()))
    res = subprocess.run([sys.executable, "-m", "lang2ltl", "plan", str(world), text, "--json"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    expected = {c.id: c.support for c in WORLD.present_cubes} | moved
    assert out["final_state"] == expected
    assert {"sentences", "groundings", "spec", "realizable", "core", "actions", "timings"} <= set(out)
    assert {"parse_ms", "ground_ms", "synth_ms"} <= set(out["timings"])


@pytest.mark.parametrize("text, fragment", [
    ("", "empty"),
    ("hello robot, nice weather today", "nothing in the text"),
    ("put the purple cube in the left bin", "no purple cube"),
])
def test_plan_bad_input(tmp_path, text, fragment):
    world = tmp_path / "w.json"
    world.write_text(json.dumps(WORLD.to_json()))
    res = subprocess.run([sys.executable, "-m", "lang2ltl", "plan", str(world), text], capture_output=True, text=True)
    assert res.returncode == 2 and fragment in res.stderr and "Traceback" not in res.stderr


def test_shipped_model_clears_the_regression_floor(grounder):
    """Accuracy floor on the test split, well below the targets; a broken model fails it."""
    from corpora.splits import load_splits
    from lang2ltl.evaluate import evaluate_entries
    from corpora.format import load_corpus
    test = [e for e in load_corpus() if e.id in set(load_splits()["test"])]
    rep = evaluate_entries(grounder, test, outcomes=False, spacy_segmentation=False)
    assert rep.sentence_accuracy >= 0.60  # the shipped model gets 75%; retraining noise is about 2 points
    zero = Grounder(load_model().zeroed(), beam=grounder.beam, mode=grounder.mode)
    rep0 = evaluate_entries(zero, test[:15], outcomes=False, spacy_segmentation=False)
    assert rep0.sentence_accuracy < rep.sentence_accuracy - 0.2


def test_every_predicted_root_grounding_is_a_well_formed_symbol(grounder, parser):
    """What the grounder composes ("same for X" after "don't let go of it") must be a symbol the
    inventory accepts, so the compiler never meets a placement without a destination."""
    from corpora.format import load_corpus
    from corpora.splits import load_splits
    ids = set(load_splits()["test"]) | set(load_splits()["dev"])
    for e in [e for e in load_corpus() if e.id in ids]:
        world = e.world()
        _, results = grounder.ground(parser.parse(e.text, [s.span for s in e.sentences]), world)
        for r in results:
            for sym in r.root:
                assert parse_symbol(str(sym), world) == sym, (e.id, str(sym))


def test_lexical_holdout_scores_only_sentences_with_held_out_words_in_both_segmentations(grounder):
    import re
    from corpora.format import load_corpus
    from corpora.splits import load_splits
    from lang2ltl.evaluate import evaluate_entries
    splits = load_splits()
    held = set(splits["lexical_words"])
    entries = [e for e in load_corpus() if e.id in set(splits["lexical"])][:6]
    rep = evaluate_entries(grounder, entries, outcomes=False, lexical_words=sorted(held))
    with_word = sum(bool(set(re.findall(r"[a-z]+", e.sentence_text(i).lower())) & held)
                    for e in entries for i in range(len(e.sentences)))
    assert 0 < rep.sentences == with_word < sum(len(e.sentences) for e in entries)
    assert 0.0 <= rep.sentence_accuracy_spacy <= 1.0 and 0.0 <= rep.sentence_accuracy <= 1.0


def test_train_fits_a_small_corpus_and_the_model_file_round_trips(tmp_path):
    from corpora.format import load_corpus
    from lang2ltl.train import train
    # by id, so that entries added later (with later ids) do not change the sample
    entries = sorted((e for e in load_corpus() if e.world_id in ("sort-01", "sort-02")), key=lambda e: e.id)[:8]
    model = train(entries, max_iter=150, rounds=1)
    path = tmp_path / "m.json"
    model.save(path)
    back = Model.load(path)
    assert back.ling == model.ling and np.allclose(back.W, model.W, atol=1e-4)
    from lang2ltl.evaluate import evaluate_entries
    rep = evaluate_entries(Grounder(back, beam=3), entries, outcomes=False, spacy_segmentation=False)
    assert rep.sentence_accuracy >= 0.7


def test_fold_evaluation_holds_each_world_out_once_by_the_given_folds():
    """``fold_evaluation`` (``eval --folds``, ``bench/grounder.py --only cv``): every entry is scored once, in
    the fold its world is given, and the pooled accuracy counts every held-out sentence once."""
    from corpora.format import load_corpus
    from lang2ltl.evaluate import fold_evaluation
    entries = sorted((e for e in load_corpus() if e.world_id in ("sort-01", "sort-02")), key=lambda e: e.id)[:8]
    res = fold_evaluation(entries, 2, fold_of=lambda w: 0 if w == "sort-01" else 1)
    folds = res["folds"]
    assert [f["test"] for f in folds] == [sum(e.world_id == w for e in entries) for w in ("sort-01", "sort-02")]
    assert [f["train"] for f in folds] == [folds[1]["test"], folds[0]["test"]]
    assert sum(f["sentences"] for f in folds) == sum(len(e.sentences) for e in entries)
    pooled = sum(f["sentences"] * f["sentence_accuracy"] for f in folds) / sum(f["sentences"] for f in folds)
    assert abs(res["pooled_sentence_accuracy"] - pooled) < 1e-3
    assert 0.0 <= res["pooled_monologue_accuracy"] <= 1.0


def test_the_first_pass_belief_in_an_instruction_moves_the_roots_count_off_nothing():
    from lang2ltl.infer import with_instruction_belief
    words = np.log(np.array([0.8, 0.15, 0.04, 0.01]))   # the words alone: probably "nothing to do"
    sure = np.exp(with_instruction_belief(words, 0.95))
    assert abs(sure.sum() - 1) < 1e-9 and sure[0] < 0.2 < sure[1]
    unsure = np.exp(with_instruction_belief(words, 0.05))
    assert unsure[0] > np.exp(words[0])                 # agreement makes "nothing" surer still
    assert np.allclose(sure[1:] / sure[1:].sum(), np.exp(words[1:]) / np.exp(words[1:]).sum())


def test_spelling_repairs_only_unknown_words():
    """A misspelling nothing knows becomes the much more frequent training word one edit away, and the
    sentence is parsed again with it; the text and the character spans stay the speaker's. English
    words, function words and frequent training words stay."""
    from lang2ltl.lexicon import load_lexicon
    from lang2ltl.spelling import Speller, vocabulary
    train = Parser().parse("Put the yellow block on the right. Put the yellow block right there. Unstack it.")
    vocab = vocabulary(train.sentences)
    sp_ = Speller(vocab, load_lexicon())
    sent = Parser().parse("put the yelow blcok on the rigth").sentences[0]
    fixed = sp_.fix(sent)
    assert [t.lemma for t in fixed.tokens] == ["put", "the", "yellow", "block", "on", "the", "right"]
    assert [(t.start, t.end) for t in fixed.tokens] == [(t.start, t.end) for t in sent.tokens]
    assert fixed.text == sent.text and fixed.span == sent.span
    same = Parser().parse("unstack the bloc").sentences[0]  # "unstack" was trained; "bloc" is English
    assert sp_.fix(same) is same
    assert Speller({}, load_lexicon()).fix(sent) is sent  # a model without a vocabulary repairs no typos


def test_shorthand_is_written_out_and_parsed_again_with_the_original_spans(parser):
    """spaCy reads "on ur left pls" with "left" as a verb over "pls" (or, repaired, as the modifier of a noun
    "pls"); written out ("on your left please") the relation is a noun phrase under its preposition again,
    while every token and phrase keeps the typed offsets."""
    from lang2ltl.spelling import Speller
    text = "Pick up the red one. stack the 2 on ur left pls"
    sent = parser.parse(text).sentences[1]
    left = next(t for t in sent.tokens if t.text == "left")
    assert left.dep != "pobj"                      # the misparse the repair is for
    fixed = Speller({}, None, parser).fix(sent)
    words = {text[t.start:t.end]: t for t in fixed.tokens}
    assert words["ur"].text == "your" and words["pls"].text == "please"
    assert words["left"].pos != "VERB" and words["left"].dep == "pobj"
    pp = next(p for p in fixed.phrases if p.type == "PP")
    assert text[pp.span[0]:pp.span[1]] == "on ur left"
    assert fixed.text == sent.text == text[fixed.span[0]:fixed.span[1]]
    assert fixed.parse_ms > sent.parse_ms      # the second parse counts as parsing
    assert all(text[p.span[0]:p.span[1]].strip() == text[p.span[0]:p.span[1]] for p in fixed.phrases)


def test_spelling_repair_of_a_batch_parses_each_sentence_as_one_at_a_time(parser):
    """Training repairs all its sentences in one spaCy stream per round (typos, then verbless fragments);
    each comes out as its own :meth:`Speller.fix` would parse it."""
    from lang2ltl.lexicon import load_lexicon
    from lang2ltl.spelling import Speller, vocabulary
    sents = [s for t in ("Pick up the red one. stack the 2 on ur left pls", "red in left bin. Then the blue one.",
                         "grab the blu blcok. Put it in the rihgt bin.") for s in parser.parse(t).sentences]
    train = parser.parse("Grab the blue block. Put the blue block in the right bin. Grab the block on the right.")
    sp_ = Speller(vocabulary(train.sentences), load_lexicon(), parser)
    batch = sp_.fix_many(sents)
    one = [sp_.fix(s) for s in sents]
    key = lambda s: (s.text, s.span, [(t.i, t.text, t.pos, t.dep, t.head, t.start, t.end) for t in s.tokens],  # noqa: E731
                     [(p.type, p.span) for p in s.phrases])
    assert [key(s) for s in batch] == [key(s) for s in one]
    assert sum(b is not s for b, s in zip(batch, sents)) >= 3   # typos, shorthand and a fragment were parsed again
    assert sp_.fix_many([]) == []

    class OneAtATime:   # a parser need only have ``reparse`` (the nonce bench's held parser has no more)
        def reparse(self, sent, words):
            return parser.reparse(sent, words)
    plain = Speller(vocabulary(train.sentences), load_lexicon(), OneAtATime())
    assert [key(s) for s in plain.fix_many(sents)] == [key(s) for s in one]


def test_reparse_maps_replaced_words_to_the_words_they_replace(parser):
    """A replacement of another length ("u" -> "you", "w" -> "with") spans the typed word exactly,
    and the words after it keep their offsets."""
    text = "can u put it in the bin w ur left hand"
    sent = parser.parse(text).sentences[0]
    words = {t.i: w for t, w in ((t, {"u": "you", "w": "with", "ur": "your"}.get(t.text)) for t in sent.tokens) if w}
    again = parser.reparse(sent, words)
    assert [text[t.start:t.end] for t in again.tokens] == text.split()
    assert [t.text for t in again.tokens] == "can you put it in the bin with your left hand".split()
    assert parser.reparse(sent, {}) is sent


def test_a_verbless_fragment_is_parsed_as_the_command_it_abbreviates(parser):
    """"then the yellow one in front of it, same bin" has no verb: it is parsed again as "then put the
    yellow one ...", the verb after the leading discourse word, spanning the word it precedes, while
    every other token keeps its typed offsets. A sentence with a verb, and one with nothing but
    discourse words, stay as they are."""
    from lang2ltl.spelling import FRAGMENT_VERB, Speller, verb_slot
    text = "then the yellow one in front of it, same bin"
    sent = parser.parse(text).sentences[0]
    assert not any(t.pos in ("VERB", "AUX") for t in sent.tokens)
    assert verb_slot(sent).text == "the"
    fixed = Speller({}, None, parser).fix(sent)
    verb = next(t for t in fixed.tokens if t.text == FRAGMENT_VERB)
    assert verb.pos == "VERB" and verb.dep == "ROOT" and text[verb.start:verb.end] == "the"
    typed = [t for t in fixed.tokens if t is not verb]
    assert [text[t.start:t.end] for t in typed] == [t.text for t in sent.tokens]
    assert fixed.root.type == "VP" and fixed.text == text
    assert text[fixed.root.span[0]:fixed.root.span[1]] == text
    then = next(p for p in fixed.phrases if text[p.span[0]:p.span[1]] == "then")
    assert then.parent == fixed.root.id                  # "then" modifies the inserted verb
    has_verb = parser.parse("put the red one on the blue one").sentences[0]
    assert verb_slot(has_verb) is None and Speller({}, None, parser).fix(has_verb) is has_verb
    assert verb_slot(parser.parse("oh no").sentences[0]) is None
    mistagged = parser.parse("unstack the bloc").sentences[0]   # spaCy tags "unstack" ADP: it is the verb
    assert not any(t.pos in ("VERB", "AUX") for t in mistagged.tokens) and verb_slot(mistagged) is None
    correction = parser.parse("No wait, onto the red one on the left.").sentences[0]
    assert verb_slot(correction).text == "onto"                 # a real preposition starts the fragment


def test_your_other_hand_sees_which_arm_the_context_used(parser):
    """After "with your left hand, pick up the blue one", the arm candidates say which arm acted a
    sentence ago (``c:arm_d1``) and which is the other one (``c:arm_other``), so "your other hand"
    can be learned; with no arm in the context neither feature fires."""
    from lang2ltl.discourse import advance
    ctx = advance(Context(), 0, [parse_symbol("pick(object=b1, arm=left)", WORLD)], "pick it up with your left")
    feats = {str(c.symbol): c.feats for c in _gen("NP", [], ctx=ctx, words=("other", "hand"))}
    assert "c:arm_d1" in feats["arm(left)"] and "c:arm_other" not in feats["arm(left)"]
    assert "c:arm_other" in feats["arm(right)"] and not any(f.startswith("c:arm_d") for f in feats["arm(right)"])
    fresh = {str(c.symbol): c.feats for c in _gen("NP", [], words=("other", "hand"))}
    assert not any(f.startswith("c:arm") for f in fresh["arm(left)"] | fresh["arm(right)"])


def test_a_bin_named_without_a_preposition_is_offered_as_the_destination():
    """"blue ones on the left, left bin": the bin's noun phrase sits directly under the root, so the
    root also offers ``in(left_bin)`` as a destination (``act:r_bare``); a bin inside a PP is a region
    already and is not offered twice, and a phrase that is not the root offers nothing."""
    desc = [_src("r1", "NP", (0, 5)), _src("left_bin", "NP", (10, 18))]
    by = {str(c.symbol): c for c in _gen("VP", desc, is_root=True)}
    assert "act:r_bare" in by["place(object=r1, region=in(left_bin))"].feats
    inner = {str(c.symbol) for c in _gen("VP", desc)}
    assert "place(object=r1, region=in(left_bin))" not in inner
    in_pp = [_src("r1", "NP", (0, 5)), _src("in(left_bin)", "PP", (6, 18)), dataclasses.replace(_src("left_bin", "NP", (9, 18), 2), path="NP<PP")]
    by = {str(c.symbol): c for c in _gen("VP", in_pp, is_root=True)}
    assert "act:r_bare" not in by["place(object=r1, region=in(left_bin))"].feats


def test_a_subject_the_verb_owns_is_an_object_by_its_colour_words():
    """"That other blue one stays put": spaCy leaves the subject among the verb's own words, so no phrase
    names a cube; the root offers the cubes and set of the colour its words name (here only blue), and
    the staying-put rule on them. Without a colour or type word it offers none."""
    plex_words = ("other", "blue", "one", "stay", "put")
    gen = Generator(WorldFeatures(WORLD), Context(), PhraseLexicon(plex_words, {"oc=blue": frozenset({"blue"}),
                                                                               "oc=red": frozenset({"red"})}, None, {}),
                    "VP", (0, 30), [], None, True)
    syms = {str(c.symbol) for c in gen.generate()}
    assert "never(pick(object=b1))" in syms and "never(pick(object=all(colour=blue)))" in syms
    assert not any("r1" in s or "r2" in s for s in syms)
    bare = Generator(WorldFeatures(WORLD), Context(), PhraseLexicon(("stay", "put"), {"oc=blue": frozenset({"blue"})},
                                                                    None, {}), "VP", (0, 30), [], None, True)
    assert not any(str(c.symbol).startswith("never(pick") for c in bare.generate())


def test_then_inside_a_verb_phrase_splits_its_actions_into_a_sequence():
    """"Put the red one on the blue one, then the other red one on top of it": one verb, a "then" between
    the objects; the first step's object comes before the "then" and the second's after it."""
    desc = [_src("r2", "NP", (4, 15)), _src("on(b1)", "PP", (16, 31)), _src("b1", "NP", (19, 31), 2),
            _src("then", "ADVP", (33, 37)), _src("r1", "NP", (38, 55)), _src("on(r2)", "PP", (56, 70))]
    syms = {str(c.symbol): c for c in _gen("VP", desc, is_root=True)}
    seq = "sequence(first=place(object=r2, region=on(b1)), then=place(object=r1, region=on(r2)))"
    assert seq in syms and "seq:split" in syms[seq].feats
    assert "sequence(first=place(object=r1, region=on(r2)), then=place(object=r2, region=on(b1)))" not in syms or \
        "seq:split" not in syms["sequence(first=place(object=r1, region=on(r2)), then=place(object=r2, region=on(b1)))"].feats


def test_deep_verbs_and_markers_reach_the_root(parser):
    """"any red that shows up goes in the left bin": the trigger's verb and marker sit two phrases
    below the root (in a relative clause of the subject); ``dv=``/``dm=`` carry them up, and only
    words deeper than the root's children's own words."""
    sent = parser.parse("any red that shows up goes in the left bin").sentences[0]
    root = phrase_views(sent, None, True)[sent.root.id].ling
    assert "dv=show" in root
    assert not any(f.startswith(("dv=go", "dm=")) for f in root)
    sent = parser.parse("whenever you see a blue cube, put it in the right bin").sentences[0]
    sbar = next(p for p in sent.phrases if p.type == "SBAR")
    views = phrase_views(sent, None, True)
    assert not any(f.startswith("dv=") for f in views[sbar.id].ling)   # "see" is the clause's own word
    assert "cw=whenever" in views[sbar.id].ling or "dm=whenever" in views[sbar.id].ling


def test_count_features_reach_the_cardinality_factor_only(parser):
    """``n:`` features (verbs, conjuncts, destination PPs under a phrase) describe how many symbols a
    phrase grounds to: the training objective gives them no weights against symbol features."""
    from lang2ltl.model import allowed_pair
    sent = parser.parse("Put the yellow block in the right bin and the orange one in the left bin.").sentences[0]
    ling = phrase_views(sent, None, True)[sent.root.id].ling
    assert "n:role_pp=2" in ling and "n:verbs=1" in ling
    assert not allowed_pair("n:role_pp=2", "k=place") and allowed_pair("w=put", "k=place")


def test_a_bin_named_in_an_earlier_description_is_a_context_feature_of_the_same_bin(parser):
    """"The red one in the left bin stays. Put the blue one in the same bin": ``left_bin`` was named
    one sentence ago (inside a noun phrase, not by an instruction), which ``c:n1`` says; the right
    bin was not named."""
    from lang2ltl.discourse import advance
    ctx = advance(Context(), 0, [parse_symbol("never(pick(object=r1))", WORLD)], "the red one stays",
                  named=[parse_symbol("r1", WORLD), parse_symbol("left_bin", WORLD)])
    sent = parser.parse("Put the blue one in the same bin.").sentences[0]
    views = phrase_views(sent, None, False)
    np_ = next(p for p in sent.phrases if p.type == "NP" and "bin" in views[p.id].words)
    v = views[np_.id]
    gen = Generator(WorldFeatures(WORLD), ctx, PhraseLexicon(v.content_words, {}, None, {}), v.type, v.span, [])
    feats = {str(c.symbol): c.feats for c in gen.generate()}
    assert "c:n1" in feats["left_bin"] and "c:n_only" in feats["left_bin"]
    assert not any(f.startswith("c:n") for f in feats["right_bin"])


def test_round_two_reads_no_root_prediction_and_grounding_below_the_root_keeps_each_childs_best(parser):
    """Round 2 predicts with :meth:`Grounder.ground_below_root`, which skips the root's search. That is
    sound only if no example reads a root's predicted grounding: a junk root grounding changes nothing.
    Under a root with one child, the child's best is what the full search picks too."""
    from corpora.format import load_corpus
    from lang2ltl import train as train_mod
    data = train_mod.aligned_sentences(load_corpus(None)[:10])
    anchors = train_mod.learn_anchors(data)
    g = Grounder(load_model(), mode="hmdcg")
    below = [g.ground_below_root(a.sentence, a.world, a.context, a.first) for a in data]
    assert all(a.sentence.root.id not in b for a, b in zip(data, below)) and any(below)
    junk = [dict(b, **{a.sentence.root.id: frozenset({parse_symbol("cancel", a.world)})}) for a, b in zip(data, below)]

    def built(pred):
        ex = train_mod.build_examples(data, anchors, None, rules=False, predict=lambda k, a: pred[k], workers=1)
        return ex.labels, ex.cand_ptr, [ex.cands.names(ex.vocab, i) for i in range(len(ex.cands))]
    assert built(below) == built(junk)
    sent = parser.parse("Take the blue cube.").sentences[0]
    full = g.ground_sentence(sent, WORLD, Context(), True)
    assert len(sent.children(sent.root)) == 1 and full.root
    assert g.ground_below_root(sent, WORLD, Context(), True) == {k: v for k, v in full.phrases.items()
                                                                 if k != sent.root.id}


def test_round_two_examples_are_the_same_when_forked_workers_predict_them(monkeypatch):
    """In round 2 each forked worker grounds its own sentences with the first-round model and builds their
    examples: the examples one process builds from the same predictions."""
    from corpora.format import load_corpus
    from lang2ltl import train as train_mod
    from lang2ltl.lexicon import load_lexicon
    data = train_mod.aligned_sentences(load_corpus(None)[:14])
    lex = load_lexicon()
    anchors = train_mod.learn_anchors(data)
    g = Grounder(load_model(), mode="hmdcg")
    predicted = [train_mod.predicted_phrases(g, a) for a in data]
    monkeypatch.setattr(train_mod, "PARALLEL_MIN", 1)
    seen = []

    def given(k, a):
        seen.append(k)
        return predicted[k]
    serial = train_mod.build_examples(data, anchors, lex, rules=False, predict=given, unseen_rate=0.25, workers=1)
    forked = train_mod.build_examples(data, anchors, lex, rules=False, unseen_rate=0.25, workers=2,
                                      predict=lambda k, a: train_mod.predicted_phrases(g, a))
    assert sorted(seen) == list(range(len(data))) and any(p for p in predicted)
    for name in ("labels", "counts", "cand_ptr", "row_of"):
        assert getattr(serial, name) == getattr(forked, name), name
    assert [serial.cands.names(serial.vocab, i) for i in range(len(serial.cands))] == \
        [forked.cands.names(forked.vocab, i) for i in range(len(forked.cands))]


def _dataset_arrays(ds):
    return [ds.L.toarray(), ds.Q.indices, ds.Q.indptr, ds.phrase, ds.y, ds.weight]


def test_to_dataset_indexes_rows_and_subsamples_negatives_in_candidate_order():
    """Each candidate row holds its features' columns, sorted; features outside the index drop out; with
    a negative rate, negatives are drawn in candidate order and the kept ones weigh 1/rate. A repeated
    phrase row counts once more towards its features' row counts."""
    import random
    from lang2ltl.examples import Examples, linguistic_index, symbol_index, to_dataset
    rnd = random.Random(4)
    names = [f"f{i}" for i in range(12)] + ["bias"]
    ex = Examples()
    ref = []
    for _ in range(9):
        ling = rnd.sample(names, 4)
        cands = [rnd.sample(names, 3) for _ in range(rnd.randint(1, 4))]
        labels = [rnd.randint(0, 1) for _ in cands]
        ex.add_phrase(ling, cands, labels, sum(labels), 0)
        ref.append((ling, cands, labels))
    ex.repeats = [0, 0, 3]
    ling = linguistic_index(ex, 3)
    counts = {n: sum(n in l for l, _, _ in ref) + 2 * (n in ref[0][0]) + (n in ref[3][0]) for n in names}
    assert ling == {"bias": 0, **{n: i + 1 for i, n in enumerate(sorted(n for n in names if n != "bias"
                                                                         and counts[n] >= 3))}}
    assert len(ling) > 1 and ling != linguistic_index(Examples(**{**ex.__dict__, "repeats": []}), 3)
    sym = symbol_index(ex.vocab, ex.cands)
    assert sym == {n: i for i, n in enumerate(sorted({f for _, cs, _ in ref for c in cs for f in c} - {"bias"}))}
    got = to_dataset(ex, ling, sym, 0.5, random.Random(0))
    draw = random.Random(0)
    rows, phrase, y, weight = [], [], [], []
    for pi, (_, cands, labels) in enumerate(ref):
        for feats, lab in zip(cands, labels):
            if not lab and draw.random() > 0.5:
                continue
            rows.append(sorted(sym[f] for f in feats if f in sym))
            phrase.append(pi)
            y.append(lab)
            weight.append(1.0 if lab else 2.0)
    assert 0 < len(rows) < sum(len(c) for _, c, _ in ref)
    assert [list(got.Q.indices[got.Q.indptr[i]:got.Q.indptr[i + 1]]) for i in range(len(rows))] == rows
    assert list(got.phrase) == phrase and list(got.y) == y and list(got.weight) == weight
    assert [sorted(np.flatnonzero(r)) for r in got.L.toarray()] == [sorted(ling[f] for f in set(l) if f in ling)
                                                                    for l, _, _ in ref]


def test_examples_built_in_forked_workers_are_the_ones_built_in_one_process(monkeypatch):
    """Sentences are shared out to forked workers and their examples merged: the same rows, labels,
    rule candidates and datasets as building them all in this process (simulated-unseen copies included)."""
    from corpora.format import load_corpus
    from lang2ltl import train as train_mod
    from lang2ltl.examples import linguistic_index, symbol_index, to_dataset
    from lang2ltl.lexicon import load_lexicon
    data = train_mod.aligned_sentences(load_corpus(None)[:14])
    lex = load_lexicon()
    anchors = train_mod.learn_anchors(data)
    monkeypatch.setattr(train_mod, "PARALLEL_MIN", 1)
    one = train_mod.build_examples(data, anchors, lex, unseen_rate=0.5, workers=1)
    two = train_mod.build_examples(data, anchors, lex, unseen_rate=0.5, workers=2)
    assert len(one) == len(two) > len(one.row_of)          # some simulated-unseen copies
    for name in ("labels", "counts", "missed", "rule_labels", "cand_ptr", "rule_ptr", "row_of"):
        assert getattr(one, name) == getattr(two, name), name
    for rows in ("ling", "cands", "rule_cands"):
        a, b = getattr(one, rows), getattr(two, rows)
        assert [a.names(one.vocab, i) for i in range(len(a))] == [b.names(two.vocab, i) for i in range(len(b))]
    built = []
    for ex in (one, two):
        ling, sym = linguistic_index(ex, 2), symbol_index(ex.vocab, ex.cands)
        built.append((ling, sym, _dataset_arrays(to_dataset(ex, ling, sym))))
    assert built[0][:2] == built[1][:2]
    assert all(np.array_equal(x, y) for x, y in zip(built[0][2], built[1][2]))


def test_round_two_counts_phrases_it_would_repeat_instead_of_building_them_again():
    """A phrase whose descendants, later siblings and earlier phrases the first round predicted right gets
    the same examples in round 2: it is listed as a repeat of its round-1 row, and counting that row twice
    gives the objective that building it again does. A wrong prediction is built again."""
    import collections
    from corpora.format import load_corpus
    from lang2ltl import train as train_mod
    from lang2ltl.examples import linguistic_index, merge, symbol_index, to_dataset
    from lang2ltl.lexicon import load_lexicon
    from lang2ltl.model import objective
    data = train_mod.aligned_sentences(load_corpus(None)[:12])
    lex = load_lexicon()
    anchors = train_mod.learn_anchors(data)
    b1 = train_mod.build_examples(data, anchors, lex, unseen_rate=0.25)
    g = Grounder(load_model(), mode="hmdcg")
    predicted = [train_mod.predicted_phrases(g, a) for a in data]

    def round2(pred, first=None):
        return train_mod.build_examples(data, anchors, lex, rules=False, predict=lambda k, a: pred[k], unseen_rate=0.25,
                                        seed=1, first_round=first)
    full, rep = round2(predicted), round2(predicted, b1)
    assert rep.repeats and len(rep) + len(rep.repeats) == len(full) and not full.repeats
    assert (rep.phrases, rep.positives, rep.unreachable) == (full.phrases, full.positives, full.unreachable)

    def key(ex, i):
        return (tuple(ex.ling.names(ex.vocab, i)), tuple(ex.labels[ex.cand_ptr[i]:ex.cand_ptr[i + 1]]),
                tuple(tuple(ex.cands.names(ex.vocab, j)) for j in range(ex.cand_ptr[i], ex.cand_ptr[i + 1])))
    got = collections.Counter(key(rep, i) for i in range(len(rep)))
    got.update(key(b1, r) for r in rep.repeats)
    assert got == collections.Counter(key(full, i) for i in range(len(full)))
    # the same objective, from the weights
    with_full, with_rep = merge([b1, full]), merge([b1, rep])
    ling = linguistic_index(with_full, 2)
    assert linguistic_index(with_rep, 2) == ling
    sym = symbol_index(with_full.vocab, with_full.cands)
    ds_full, ds_rep = to_dataset(with_full, ling, sym), to_dataset(with_rep, ling, sym)
    ds_rep.weight *= train_mod.repeat_weights(len(with_rep), with_rep.repeats)[ds_rep.phrase]
    theta = np.random.default_rng(0).normal(size=ds_full.shape[0] * ds_full.shape[1]) * 0.1
    (v1, g1), (v2, g2) = objective(theta, ds_full, 1.0), objective(theta, ds_rep, 1.0)
    assert v1 == pytest.approx(v2, rel=1e-12) and np.allclose(g1, g2, rtol=1e-10, atol=1e-10)
    # empty predictions repeat only phrases that read no other phrase's grounding
    assert len(round2([{pid: frozenset() for pid in p} for p in predicted], b1).repeats) < len(rep.repeats)


def test_training_parses_in_forked_workers_only_with_a_parser_that_keeps_no_state(monkeypatch, parser):
    """spaCy's parses are the same from forked workers; a parser with state of its own (the nonce bench's
    held parses) parses in this process, where its state stays."""
    from corpora.format import load_corpus
    from lang2ltl import train as train_mod
    monkeypatch.setattr(train_mod, "PARALLEL_MIN", 1)
    entries = load_corpus(None)[:6]
    strip = lambda ps: [[(s.text, s.span, s.tokens, s.phrases) for s in p.sentences] for p in ps]  # noqa: E731
    assert strip(train_mod.parse_entries(parser, entries, workers=2)) == \
        strip(train_mod.parse_entries(parser, entries, workers=1)) == strip([parser.parse(e.text, [x.span for x in
                                                                                            e.sentences]) for e in entries])

    class Held:
        seen: list = []

        def parse_many(self, texts):
            self.seen.extend(t for t, _ in texts)
            return [parser.parse(t, s) for t, s in texts]
    held = Held()
    train_mod.parse_entries(held, entries, workers=2)
    assert held.seen == [e.text for e in entries]


def test_training_pauses_the_garbage_collector_and_restores_it():
    import gc
    from lang2ltl.train import _collector_paused
    assert gc.isenabled()
    with pytest.raises(ValueError):
        with _collector_paused():
            assert not gc.isenabled()
            raise ValueError
    assert gc.isenabled()


def test_flat_dcg_counts_the_work_of_both_its_passes(parser):
    """Flat DCG grounds each sentence once alone (to collect every sentence's entities) and again
    with the other sentences' entities: its factor evaluations (and time) are those of both passes."""
    model = load_model()
    text = "Pick up the red one on the left. Put it in the right bin."
    parse = parser.parse(text)
    flat = Grounder(model, 3, "dcg")
    _, results = flat.ground(parse, WORLD)
    for sent, r in zip(parse.sentences, results):
        alone = Grounder(model, 3, "dcg").ground_sentence(sent, WORLD, Context(), first=sent.index == 0)
        assert r.factor_evaluations > alone.factor_evaluations


def test_flat_dcg_does_not_depend_on_string_hashing():
    """Flat DCG hands every sentence the other sentences' entities; read from sets, their order (and with it
    the search) followed Python's per-process string hashing. Two hash seeds must give the same groundings."""
    code = ("import json; from corpora.format import load_corpus; from lang2ltl.default_model import default_grounder;"
            "from lang2ltl.parse import Parser; g = default_grounder(None, 'dcg', None); p = Parser(); out = []\n"
            "for e in [e for e in load_corpus(None) if e.id in ('sg-057', 'si-015', 'sb-030')]:\n"
            "    _, rs = g.ground(p.parse(e.text, [s.span for s in e.sentences]), e.world())\n"
            "    out.append([[sorted(map(str, r.root)), repr(r.logp), r.factor_evaluations] for r in rs])\n"
            "print(json.dumps(out))")
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                           env={**__import__("os").environ, "PYTHONHASHSEED": seed}).stdout for seed in ("1", "7")]
    assert runs[0] == runs[1] and json.loads(runs[0])


def test_a_region_on_the_cube_being_moved_is_also_read_as_its_same_coloured_twin():
    """"Put the front red cube on the other red one", with both noun phrases read as r2: moving r2 onto
    itself is impossible, so the verb also offers the other red cube as the destination (``act:r_alt``);
    a region on a cube that is not moved offers no twin when no relation is said."""
    desc = [_src("r2", "NP", (4, 22)), _src("on(r2)", "PP", (23, 44)), _src("r2", "NP", (26, 44), 2)]
    by = {str(c.symbol): c for c in _gen("VP", desc, is_root=True)}
    assert "act:r_alt" in by["place(object=r2, region=on(r1))"].feats
    assert "place(object=r2, region=on(r2))" not in by
    plain = {str(c.symbol) for c in _gen("VP", [_src("b1", "NP", (4, 15)), _src("on(r2)", "PP", (16, 30))],
                                         is_root=True)}
    assert "place(object=b1, region=on(r2))" in plain and "place(object=b1, region=on(r1))" not in plain


def test_an_instruction_said_directly_takes_no_evidence_from_another_reading_of_it():
    """"Put the red one on the left in the left bin and put the other red one in the right bin": the
    relation under the verb makes the first red cube re-readable as its twin (``act:o_alt``), which the
    second conjunct names directly; the direct instruction keeps only its own derivation's evidence, while
    an instruction reached only by re-reading keeps the alternative's."""
    desc = [_src("r2", "NP", (4, 15)), _src("left", "PP", (16, 27)), _src("in(left_bin)", "PP", (28, 43)),
            _src("r1", "NP", (52, 71), 2), _src("in(right_bin)", "PP", (72, 88), 2)]
    by = {str(c.symbol): c for c in _gen("VP", desc, is_root=True)}
    direct = by["place(object=r1, region=in(right_bin))"].feats
    assert "act:o_alt" not in direct and "act:o_d2" in direct
    only_alt = {str(c.symbol): c for c in _gen("VP", desc[:3], is_root=True)}
    assert "act:o_alt" in only_alt["place(object=r1, region=in(left_bin))"].feats


def test_a_tower_said_bottom_to_top_is_a_sequence_of_placements_each_on_the_one_before():
    """"Build a tower: blue at the bottom, then red on top" (and the same said top first): the cube at the
    bottom goes on the table first, the one on top on it; cubes named with no place in the pile make none."""
    seq = "sequence(first=place(object=b1, region=on(table)), then=place(object=r1, region=on(b1)))"
    up = [_src("b1", "ADJP", (5, 9), 2), _src("on(table)", "PP", (10, 23), 3), _src("r1", "ADJP", (25, 28), 2),
          _src("top", "PP", (29, 35), 3)]
    by = {str(c.symbol): c for c in _gen("VP", up, is_root=True)}
    assert {"tower:n2", "tower:bottom", "tower:top", "tower:said_order"} <= by[seq].feats
    down = [_src("r1", "NP", (0, 3)), _src("top", "PP", (4, 10), 2), _src("b1", "NP", (12, 16)),
            _src("on(table)", "PP", (17, 30), 2)]
    by = {str(c.symbol): c for c in _gen("VP", down, is_root=True)}
    assert "tower:reordered" in by[seq].feats
    plain = _gen("VP", [_src("r1", "NP", (0, 3)), _src("b1", "NP", (12, 16))], is_root=True)
    assert not any(f.startswith("tower:") for c in plain for f in c.feats)


def test_an_unlearned_word_backs_off_to_the_nearest_learned_lemma(parser):
    """"grab" never occurs in training (a lexical-holdout word); WordNet and the thesaurus relate it to the
    learned "take" and "catch", whose lemma features it then also carries. A learned word, an adverb,
    and a word WordNet lacks are never backed off, and without a back-off the features are unchanged."""
    from lang2ltl.backoff import Backoff
    from lang2ltl.lexicon import load_lexicon
    known = {"take": 200, "catch": 3, "put": 500, "bin": 300, "container": 6, "then": 400, "also": 20}
    bo = Backoff(known, load_lexicon())
    assert "take" in bo.lemmas_for("grab", "VERB")
    assert "container" in bo.lemmas_for("basket", "NOUN")
    assert bo.lemmas_for("take", "VERB") == ()          # learned
    assert bo.lemmas_for("too", "ADV") == ()            # adverbs stay as they are
    assert bo.lemmas_for("blicket", "NOUN") == ()       # not in WordNet
    sent = parser.parse("grab the red cube").sentences[0]
    with_bo = phrase_views(sent, None, True, bo)[sent.root.id]
    plain = phrase_views(sent, None, True)[sent.root.id]
    assert "l=take" in with_bo.ling and "h=take" in with_bo.ling and "l=take" not in plain.ling
    assert "take" in with_bo.content_words and set(plain.ling) <= set(with_bo.ling)


def test_the_grounder_backs_off_only_words_its_model_did_not_learn(grounder):
    learned = infer.learned_lemmas(grounder.model)
    assert "put" in learned and "grab" not in learned     # the shipped model never saw the held-out words
    assert grounder.backoff.lemmas_for("put", "VERB") == ()
    assert grounder.backoff.lemmas_for("grab", "VERB")

