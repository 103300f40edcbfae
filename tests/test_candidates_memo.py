"""Candidate generation gives the same candidates with its memos as without them.

:mod:`lang2ltl.candidates` keeps, per world, per context, per phrase lexicon and per generator, what the
candidates of every child combination would otherwise recompute (base features by symbol and by
``_base_key``, spatial facts, set membership, composed symbols, safety patterns, context roles, the
kind-independent action features...). Here every memo is emptied after each use, so each lookup computes
afresh; on corpus monologues every ``generate()`` must give the same candidates in the same order with the
same feature sets and sources, and the groundings must be bit-identical.
"""
import pytest

from corpora.format import load_corpus
from lang2ltl import candidates as cand
from lang2ltl.default_model import load_model
from lang2ltl.infer import Grounder
from lang2ltl.parse import Parser
from lang2ltl.symbols import Symbol, region as region_sym
from lang2ltl.world import parse_world

N_ENTRIES = 14


def _forget_after(cls, name, clear):
    """``cls.name`` with ``clear(self)`` run after every call (its memo forgotten)."""
    orig = getattr(cls, name)

    def wrapped(self, *a, **kw):
        try:
            return orig(self, *a, **kw)
        finally:
            clear(self)
    return wrapped


def _no_memos(monkeypatch):
    def pop(*names):
        def clear(self):
            for n in names:
                self.__dict__.pop(n, None)
        return clear

    def fresh_base(self):
        self._base = {}
        self._by_key.clear()  # shared with the other lexicons of the same words (the grounder's BaseFeatureCache)
        self._by_symbol.clear()

    patches = [
        (cand.PhraseLexicon, "base_features", fresh_base),
        (cand.WorldFeatures, "satisfies", pop("_satisfies")),
        (cand.WorldFeatures, "set_member", pop("_members")),
        (cand.WorldFeatures, "set_size", pop("_set_sizes")),
        (cand.WorldFeatures, "never_patterns", lambda self: self._never.clear()),
        (cand.WorldFeatures, "context_info", lambda self: setattr(self, "_context", None)),
        (cand._ContextInfo, "object_part", lambda self: self._objects.clear()),
        (cand._ContextInfo, "other", lambda self: self._other.clear()),
        (cand.Generator, "action_features", pop("_action_memo", "_action_o_memo")),
        (cand.Generator, "_inner_feats", pop("_inner_memo")),
        (cand.Generator, "of_group", pop("_group_memo")),
        (cand.Generator, "_walked", pop("_walk_memo")),
        (cand.Generator, "agreement", pop("_agreement_memo")),
    ]
    for name in ("action", "wrapped", "ref_relation", "region", "with_arg", "symbol"):
        patches.append((cand.WorldFeatures, name, lambda self: self._symbols.clear()))
    for cls, name, clear in patches:
        monkeypatch.setattr(cls, name, _forget_after(cls, name, clear))


@pytest.fixture(scope="module")
def monologues():
    parser = Parser()
    entries = [e for e in load_corpus(None) if len(e.sentences) >= 2][:N_ENTRIES]
    return [(e.world(), parser.parse(e.text, [s.span for s in e.sentences])) for e in entries]


def _run(monologues, mode, monkeypatch):
    generated = []
    orig = cand.Generator.generate

    def generate(self):
        out = orig(self)
        generated.append([(c.symbol, frozenset(c.feats), tuple(c.sources.items())) for c in out])
        return out
    with monkeypatch.context() as m:
        m.setattr(cand.Generator, "generate", generate)
        g = Grounder(load_model(), mode=mode)
        results = []
        for world, parse in monologues:
            _, rs = g.ground(parse, world)
            results += [(sorted(map(str, r.root)), {k: sorted(map(str, v)) for k, v in r.phrases.items()},
                         {k: sorted((str(s), repr(p)) for s, p in v.items()) for k, v in r.probs.items()},
                         repr(r.logp), r.factor_evaluations) for r in rs]
    return generated, results


@pytest.mark.parametrize("mode", ["hmdcg", "mdcg"])
def test_generation_is_the_same_without_its_memos(monologues, mode, monkeypatch):
    gen, res = _run(monologues, mode, monkeypatch)
    with monkeypatch.context() as m:
        _no_memos(m)
        gen0, res0 = _run(monologues, mode, m)
    assert len(gen) == len(gen0) > 100
    assert sum(len(x) for x in gen) > 5000
    for i, (a, b) in enumerate(zip(gen, gen0)):
        assert a == b, f"generate() call {i} differs"
    assert res == res0


WORLD = parse_world({"objects": [
    {"id": "r1", "type": "cube", "color": "red", "position": [0.05, 0.15, 0.02]},
    {"id": "r2", "type": "cube", "color": "red", "position": [0.0, -0.1, 0.02]},
    {"id": "b1", "type": "cube", "color": "blue", "position": [0.1, 0.0, 0.02], "on": "r2"},
    {"id": "left_bin", "type": "bin", "color": "green", "position": [0.0, 0.3, 0.0]},
]})


def test_world_memos_agree_with_the_functions_they_keep():
    wf = cand.WorldFeatures(WORLD)
    rels = [Symbol(k) for k in ("left", "right", "front", "back", "leftmost", "top", "bottom")]
    rels += [Symbol(k, (("ref", Symbol.obj(o)),)) for k in ("near", "closest", "under") for o in ("r1", "b1")]
    rels += [region_sym("in", "left_bin"), region_sym("on", "r2")]
    sets = [Symbol.make("all", type="cube"), Symbol.make("all", colour="red")]
    sets += [s.replace(rel=r) for s in sets[:2] for r in rels] + [sets[0].replace(except_=Symbol.obj("r1")),
                                                                   sets[0].replace(except_=sets[1])]
    for _ in range(2):  # computed, then kept
        for oid in WORLD.ids:
            for r in rels:
                for among in (wf.present_of_type(WORLD.get(oid).type), wf.cubes_of_colour("red")):
                    assert wf.satisfies(oid, r, among) == cand.satisfies(WORLD, oid, r, among)
        for c in wf.present_cubes:
            for s in sets:
                assert wf.set_member(c, s) == cand._set_member(WORLD, c, s)
    a = wf.action("place", Symbol.obj("r1"), region_sym("in", "left_bin"), "left")
    assert a == Symbol.make("place", object=Symbol.obj("r1"), region=region_sym("in", "left_bin"), arm="left")
    assert str(a) == "place(object=r1, region=in(left_bin), arm=left)"
    assert wf.action("place", Symbol.obj("r1"), region_sym("in", "left_bin"), "left") is a
    assert wf.wrapped("never", a) == Symbol("never", (("rule", a),))
    assert wf.ref_relation("near", Symbol.obj("b1")) == Symbol("near", (("ref", Symbol.obj("b1")),))
    assert wf.region("on", "table") == region_sym("on", "table")


def test_symbols_with_the_same_base_key_have_the_same_base_features():
    lex = cand.PhraseLexicon(["put", "red", "one", "left", "hand", "bin"],
                             {"oc=red": frozenset({"red"}), "k=place": frozenset({"put"}),
                              "arm=left": frozenset({"left"}), "ot=bin": frozenset({"bin"}),
                              "k=never": frozenset({"never"})}, None, {})
    r1, b1 = Symbol.obj("r1"), Symbol.obj("b1")
    syms = [r1, Symbol.obj("r2"), b1, Symbol.obj("left_bin"), Symbol.obj("nowhere"),
            Symbol.make("place", object=r1, region=region_sym("in", "left_bin")),
            Symbol.make("place", object=b1, region=region_sym("on", "r1"), arm="left"),
            Symbol.make("place", object=r1, arm="left"), Symbol.make("all", colour="red"),
            Symbol.make("all", colour="red", rel=Symbol("left")), Symbol.make("missing", colour="red", type="bin"),
            Symbol("arm", (("arm", "left"),)), Symbol("never", (("rule", Symbol.make("pick", object=r1)),)),
            Symbol("never", (("rule", Symbol("arm", (("arm", "left"),))),)), Symbol("left")]
    by_key: dict = {}
    for s in syms:
        fresh = cand.PhraseLexicon(lex.words, lex.anchors, None, {}).base_features(s, WORLD)
        assert lex.base_features(s, WORLD) == fresh
        by_key.setdefault(cand._base_key(s, WORLD), set()).add(fresh)
    assert all(len(v) == 1 for v in by_key.values())
    assert len(by_key) < len(syms)  # some keys are shared (r1 and r2; two placements without an arm)
    assert lex.base_features(r1, WORLD) != lex.base_features(b1, WORLD)


def test_inner_features_follow_the_candidate_features():
    from lang2ltl.discourse import Context
    gen = cand.Generator(cand.WorldFeatures(WORLD), Context(), cand.PhraseLexicon([], {}, None, {}), "VP", (0, 1), [])
    sym = Symbol.make("pick", object=Symbol.obj("r1"))
    gen.add(sym, ["act:o_d1", "x"])
    assert sorted(gen._inner_feats(sym)) == ["act:o_d1"]
    gen.add(sym, ["act:o_pronoun"])
    assert sorted(gen._inner_feats(sym)) == ["act:o_d1", "act:o_pronoun"]
