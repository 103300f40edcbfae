"""Benchmark of the grounder: accuracy, learned-vs-rules evidence, speed and scaling (outside CI).

    .venv/bin/python bench/grounder.py                 # everything (about 40-50 minutes)
    .venv/bin/python bench/grounder.py --only accuracy,speed      # sections: accuracy segmentation learned nonce speed scaling training cv

Sections (each prints a table; all are saved to bench/results/grounder.{md,json}):

- accuracy: the shipped model on the test split (per task), dev, the lexical holdout and two held-back
  sets no model trains on: the phrasings (corpora/phrasings: towers, "do the same", staying put,
  follow-ups) and the fresh authors (corpora/fresh: round 11's everyday monologues by five new authors): sentence
  exact match (corpus, learned and spaCy segmentation), monologue exact match, final-state match
  (corpus and learned segmentation), per phrase.
- segmentation: the learned sentence segmenter against spaCy's boundaries (boundary precision, recall,
  F1, monologues segmented exactly) and the final-state match each gives, on the test and dev splits.
- learned: trained weights against all-zero weights; one retrained model per removed feature family
  (ablations); the nonce test (content words replaced consistently by invented words in train and test,
  retrained), which must stay within 5 points of the original.
- speed: grounding and parse ms per sentence (median, p95) on the corpus worlds (up to 8 cubes); MDCG
  against flat DCG on every monologue of 2 or more sentences (factor evaluations and wall-clock).
- scaling: HDCG against DCG on test worlds with distractor cubes up to 16 and 32 (colours the world
  lacks, placed so that every labelled relation still holds), with accuracy. Entries whose expected
  groundings a distractor could change are left out: labels over all cubes, and a cube described
  without its colour ("the other one", "the one beside it"), which a distractor fits as well.
- training: time to train on the whole corpus.
- cv: 4-fold cross-validation by world over the whole corpus (a world's fold is crc32(world id) % 4, so
  every world is held out once whatever the corpus order); sentence and monologue exact match per fold
  and pooled. Training orders some candidates by string hash: run with PYTHONHASHSEED=0, as `make model`
  does, to reproduce the saved figures exactly.
"""
from __future__ import annotations

import argparse
import json
import random
import re
import statistics
import sys
import time
import zlib
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import lang2ltl  # noqa: E402,F401
from corpora.format import CORPUS_DIR, Entry, PhraseAnnotation, SentenceAnnotation, load_corpus  # noqa: E402
from corpora.splits import load_splits, training_ids  # noqa: E402
from corpora.validate import check_relations  # noqa: E402
from lang2ltl.default_model import load_model  # noqa: E402
from lang2ltl.evaluate import evaluate_entries, fold_evaluation  # noqa: E402
from lang2ltl.infer import DEFAULT_BEAM, Grounder  # noqa: E402
from lang2ltl.io import atomic_write_json, atomic_write_text  # noqa: E402
from lang2ltl.parse import Parse, Parser, Phrase, Sentence, Token, load_pipeline  # noqa: E402
from lang2ltl.spelling import FRAGMENT_VERB  # noqa: E402
from lang2ltl.train import train  # noqa: E402
from lang2ltl.world import COLOURS, parse_world  # noqa: E402

OUT: dict = {}
MD: list[str] = []


def section(title: str) -> None:
    MD.extend(["", f"## {title}", ""])
    print(f"\n== {title}", flush=True)


def table(header: list[str], rows: list[list]) -> None:
    MD.append("| " + " | ".join(header) + " |")
    MD.append("|" + "---|" * len(header))
    for r in rows:
        MD.append("| " + " | ".join(str(x) for x in r) + " |")
        print("  " + " | ".join(str(x) for x in r), flush=True)


def pct(x: float) -> str:
    return f"{100 * x:.1f}%"


def split_entries(entries, name):
    sp = load_splits()
    ids = set(sp[name])
    return [e for e in entries if e.id in ids]


# --------------------------------------------------------------------------- accuracy
def accuracy(entries, grounder) -> None:
    section("Accuracy of the shipped model")
    sp = load_splits()
    rows = []
    res = {}
    for name in ("test", "dev", "lexical"):
        es = split_entries(entries, name)
        rep = evaluate_entries(grounder, es, outcomes=True, spacy_segmentation=True,
                               lexical_words=sp["lexical_words"] if name == "lexical" else None)
        res[name] = rep.to_json()
        res[name].pop("errors", None)
        rows.append([name, len(es), rep.sentences, pct(rep.sentence_accuracy), pct(rep.sentence_accuracy_segmented),
                     pct(rep.sentence_accuracy_spacy), pct(rep.monologue_accuracy), pct(rep.final_state_accuracy),
                     pct(rep.final_state_accuracy_segmented), pct(rep.phrase_accuracy),
                     ", ".join(f"{k} {pct(v)}" for k, v in rep.by_task.items())])
    # entries no split lists and no model trains on, on training worlds: the targeted phrasings of round 10
    # (corpora/phrasings) and the fresh monologues of round 11's new authors (corpora/fresh)
    for name, label in (("phrasings", "phrasings (held back)"), ("fresh", "fresh authors (held back)")):
        held = load_corpus([CORPUS_DIR / name])
        rep = evaluate_entries(grounder, held, outcomes=True, spacy_segmentation=False)
        res[name] = {k: v for k, v in rep.to_json().items() if k != "errors"}
        rows.append([label, len(held), rep.sentences, pct(rep.sentence_accuracy), "", "",
                     pct(rep.monologue_accuracy), pct(rep.final_state_accuracy), "", pct(rep.phrase_accuracy),
                     ", ".join(f"{k} {pct(v)}" for k, v in rep.by_task.items())])
    table(["split", "monologues", "sentences", "sentence exact", "sentence exact (learned segmentation)",
           "sentence exact (spaCy segmentation)", "monologue exact", "final state",
           "final state (learned segmentation)", "phrase", "by task"], rows)
    MD.append("")
    MD.append("Per phenomenon (test split, sentence exact match): " + ", ".join(
        f"{k} {pct(v['accuracy'])} (n={v['sentences']})" for k, v in res["test"]["phenomena"].items()))
    OUT["accuracy"] = res


# --------------------------------------------------------------------------- segmentation
def segmentation(entries) -> None:
    """The learned segmenter against spaCy's sentence boundaries, and what each does to outcomes."""
    from lang2ltl.evaluate import self_segmented
    from lang2ltl.parse import SPACY
    from lang2ltl.segment import boundary_scores
    section("Sentence segmentation: learned segmenter against spaCy")
    learned_p = Parser()
    spacy_p = Parser(learned_p.nlp, SPACY)
    grounder = Grounder(load_model())
    rows, res = [], {}
    for name in ("test", "dev"):
        es = split_entries(entries, name)
        gold = [[tuple(s.span) for s in e.sentences] for e in es]
        for label, p in (("spaCy", spacy_p), ("learned", learned_p)):
            b = boundary_scores([p.segment(e.text) for e in es], gold)
            fs = sum(self_segmented(grounder, p, e, e.world(), [True] * len(e.sentences), True)[1] for e in es)
            res[f"{name}/{label}"] = {**b, "final_state": fs / len(es)}
            rows.append([name + (" (in training)" if name == "dev" else ""), label, len(es), pct(b["precision"]),
                         pct(b["recall"]), f"{b['f1']:.3f}", pct(b["exact"]), pct(fs / len(es))])
    table(["split", "segmentation", "monologues", "boundary precision", "boundary recall", "boundary F1",
           "monologues segmented exactly", "final state (shipped model)"], rows)
    t = res["test/learned"], res["test/spaCy"]
    MD.append("")
    MD.append(f"Test split, learned / spaCy: boundary F1 {t[0]['f1']:.3f} / {t[1]['f1']:.3f}, exact segmentation "
              f"{pct(t[0]['exact'])} / {pct(t[1]['exact'])}, final state {pct(t[0]['final_state'])} / "
              f"{pct(t[1]['final_state'])}. The segmenter is learned from the corpus's own sentence boundaries "
              "on the shipped model's training entries (lang2ltl/segment.py).")
    OUT["segmentation"] = res


# --------------------------------------------------------------------------- learned vs rules
FAMILIES = {
    "words (w=, l=, h=)": ("w=", "l=", "h="),
    "child and deeper words (cw=, c1_, dv=, dm=)": ("cw=", "c1_", "dv=", "dm="),
    "syntax (t=, dep=, p=, hp=, ct=)": ("t=", "dep=", "p=", "hp=", "ct="),
    "supersenses (ss=)": ("ss=",),
    "lexicon matches (lx:)": ("lx:",),
    "spatial facts and agreement (sp:, a:)": ("sp:", "a:"),
    "discourse context (c:, ctx:)": ("c:", "ctx:"),
    "composition (act:, seq:, wrap:, nev:)": ("act:", "seq:", "wrap:", "nev:"),
}


def learned(entries, quick: bool) -> None:
    section("Learned, not rules")
    test = split_entries(entries, "test")
    train_set = [e for e in entries if e.id in set(training_ids(entries))]
    shipped = load_model()
    base = evaluate_entries(Grounder(shipped), test, outcomes=False, spacy_segmentation=False).sentence_accuracy
    zero = evaluate_entries(Grounder(shipped.zeroed()), test, outcomes=False,
                            spacy_segmentation=False).sentence_accuracy
    rows = [["trained (shipped)", pct(base), ""], ["all-zero weights", pct(zero), f"{100 * (zero - base):+.1f}"]]
    OUT["learned"] = {"trained": base, "zero": zero, "ablations": {}}
    fams = list(FAMILIES.items())[:3] if quick else list(FAMILIES.items())
    for name, prefixes in fams:
        t0 = time.perf_counter()
        model = train(train_set, families=prefixes)
        acc = evaluate_entries(Grounder(model), test, outcomes=False, spacy_segmentation=False).sentence_accuracy
        rows.append([f"without {name}", pct(acc), f"{100 * (acc - base):+.1f}"])
        OUT["learned"]["ablations"][name] = {"accuracy": acc, "train_s": round(time.perf_counter() - t0, 1)}
    table(["model (test split)", "sentence exact", "points vs trained"], rows)


_SYLL = ["ba", "ko", "di", "fu", "ze", "mo", "ta", "pli", "gro", "nu", "ve", "sa", "wu", "ri", "lo", "xe"]


def _nonce_word(word: str, i: int) -> str:
    rng = random.Random(sum(ord(c) * 31 ** k for k, c in enumerate(word)) + i)
    stem = "".join(rng.choice(_SYLL) for _ in range(2)) + rng.choice("bdgkmnpt")
    for suf in ("ing", "ed", "s"):
        if word.endswith(suf) and len(word) > len(suf) + 2:
            return stem + suf
    return stem


def nonce_corpus(entries: list[Entry]) -> tuple[list[Entry], dict[str, tuple]]:
    """Every noun, verb, adjective and adverb form (colours, types, verbs, relations...) replaced by a
    consistent invented word, in the text and with every span moved; worlds and labels unchanged.
    Also returns, per nonce text, what :class:`HeldParser` needs to keep the original parse."""
    nlp = load_pipeline()
    mapping: dict[str, str] = {}
    out, held = [], {}
    for e in entries:
        doc = nlp(e.text)
        changes = []  # (old_end, length difference) per replaced token
        new_text, pos = "", 0
        for t in doc:
            new_text += e.text[pos:t.idx]
            word = t.text
            if t.pos_ in ("NOUN", "VERB", "ADJ", "ADV", "PROPN") and t.is_alpha and len(word) > 2:
                low = word.lower()
                if low not in mapping:
                    mapping[low] = _nonce_word(low, len(mapping))
                word = mapping[low].capitalize() if t.text[0].isupper() else mapping[low]
                changes.append((t.idx + len(t.text), len(word) - len(t.text)))
            new_text += word
            pos = t.idx + len(t.text)
        new_text += e.text[pos:]

        def move(x: int, changes=changes) -> int:  # annotation spans start and end on token boundaries
            return x + sum(d for end, d in changes if end <= x)

        sents = tuple(SentenceAnnotation((move(s.span[0]), move(s.span[1])),
                                         tuple(PhraseAnnotation((move(p.span[0]), move(p.span[1])), p.type,
                                                                p.symbols) for p in s.phrases))
                      for s in e.sentences)
        out.append(Entry(e.id, e.task, e.source, e.world_ref, new_text, sents, e.expected))
        held[new_text] = (e.text, [s.span for s in e.sentences], move)
    return out, {"texts": held, "words": mapping}


class HeldParser:
    """Parses a nonce text as its original was parsed: the same tags, dependencies and phrases, with
    the invented words in place of the real ones. It separates what the grounder learns about words
    from how well spaCy tags words it has never seen."""

    def __init__(self, info: dict):
        self.real = Parser()
        self.texts, self.words = info["texts"], info["words"]
        #: (nonce sentence text, span) -> (the original sentence, the offset map, the nonce monologue text)
        self.origins: dict[tuple, tuple] = {}

    def _held(self, s: Sentence, text: str, move, inserted=frozenset()) -> tuple[tuple, tuple]:
        """``s``'s tokens and phrases (an original-text parse) with the nonce words in place and the
        offsets moved; tokens in ``inserted`` (the verb a fragment repair added) keep their word."""
        toks = []
        for t in s.tokens:
            a, b = move(t.start), move(t.end)
            new = t.text if t.i in inserted else text[a:b]
            lemma = t.lemma if new == t.text else self.words.setdefault(
                t.lemma.lower(), _nonce_word(t.lemma.lower(), len(self.words)))
            toks.append(Token(t.i, new, lemma, t.pos, t.tag, t.dep, t.head, a, b))
        phrases = tuple(Phrase(q.id, q.type, q.head, q.words, q.tokens, q.children,
                               (move(q.span[0]), move(q.span[1])), q.parent) for q in s.phrases)
        return tuple(toks), phrases

    def parse(self, text: str, sentences=None) -> Parse:
        orig, spans, move = self.texts[text]
        p = self.real.parse(orig, spans)
        sents = []
        for s in p.sentences:
            toks, phrases = self._held(s, text, move)
            a, b = move(s.span[0]), move(s.span[1])
            sents.append(Sentence(s.index, text[a:b], (a, b), toks, phrases, s.parse_ms))
            self.origins[(sents[-1].text, (a, b))] = (s, move, text)
        return Parse(text, tuple(sents), p.parse_ms, p.model)

    def parse_many(self, texts) -> list[Parse]:
        """``parse`` of each (text, boundaries) pair, in this process: parsing records the origins that
        ``reparse`` reads (so the class has no ``forkable``, and training parses with it here)."""
        return [self.parse(text, spans) for text, spans in texts]

    def reparse(self, sent: Sentence, words: dict[int, str]) -> Sentence:
        """Spelling repairs keep the held parse: only the words change (tags and tree stay). A verbless
        fragment's inserted verb is parsed as the original's would be (spaCy on the original words
        with the verb), then given the invented words, so the fragment repair is held too."""
        verb = FRAGMENT_VERB + " "
        inserted = {i for i, w in words.items() if w.startswith(verb)}
        origin = self.origins.get((sent.text, sent.span))
        if inserted and origin is not None:
            orig, move, text = origin
            real = self.real.reparse(orig, {i: verb + orig.tokens[i].text for i in inserted})
            added = {t.i for t in real.tokens if t.text == FRAGMENT_VERB
                     and orig.text[t.start - orig.span[0]:t.end - orig.span[0]] != FRAGMENT_VERB}
            toks, phrases = self._held(real, text, move, frozenset(added))
            at = {(t.start, t.end): w for t, w in ((sent.tokens[i], w) for i, w in words.items() if i not in inserted)}
            toks = tuple(replace(t, text=at[(t.start, t.end)], lemma=at[(t.start, t.end)].lower())
                         if t.i not in added and (t.start, t.end) in at else t for t in toks)
            return Sentence(sent.index, sent.text, sent.span, toks, phrases, real.parse_ms)
        toks = tuple(replace(t, text=words[t.i], lemma=words[t.i].lower()) if t.i in words else t
                     for t in sent.tokens)
        return Sentence(sent.index, sent.text, sent.span, toks, sent.phrases, sent.parse_ms)


def nonce(entries) -> None:
    section("Nonce test")
    test = split_entries(entries, "test")
    train_set = [e for e in entries if e.id in set(training_ids(entries))]
    base = evaluate_entries(Grounder(load_model()), test, outcomes=False, spacy_segmentation=False).sentence_accuracy
    nz_list, info = nonce_corpus(train_set + test)
    nz = {e.id: e for e in nz_list}
    rows = [["original words", "spaCy", pct(base), ""]]
    OUT["nonce"] = {"original": base, "example": nz[test[0].id].text}
    for label, parser in (("spaCy parses the invented text", Parser()),
                          ("the original parse, invented words", HeldParser(info))):
        model = train([nz[e.id] for e in train_set], avoid_words=(), parser=parser)
        g = Grounder(model)
        g.speller.parser = parser  # repaired words are parsed the way the variant parses
        acc = evaluate_entries(g, [nz[e.id] for e in test], parser, outcomes=False,
                               spacy_segmentation=False).sentence_accuracy
        rows.append(["invented words", label, pct(acc), f"{100 * (acc - base):+.1f}"])
        OUT["nonce"][label] = {"accuracy": acc, "within_5_points": abs(acc - base) <= 0.05}
    table(["corpus (test split)", "parse", "sentence exact", "points vs original"], rows)
    MD.append("")
    MD.append(f"Example of a nonce test text: \"{nz[test[0].id].text}\"")


# --------------------------------------------------------------------------- speed
def speed(entries) -> None:
    section("Speed (corpus worlds, up to 8 cubes)")
    model = load_model()
    parser = Parser()
    multi = [e for e in entries if len(e.sentences) >= 2]
    rows, per = [], {}
    for mode in ("mdcg", "dcg", "hmdcg", "hdcg"):
        g = Grounder(model, DEFAULT_BEAM, mode)
        times, evals, walls = [], [], []
        for e in multi:
            w = e.world()
            parse = parser.parse(e.text, [s.span for s in e.sentences])
            t0 = time.perf_counter()
            _, results = g.ground(parse, w)
            walls.append((time.perf_counter() - t0) * 1000)
            evals.append(sum(r.factor_evaluations for r in results))
            times += [r.ground_ms for r in results]
        per[mode] = {"evals": evals, "walls": walls}
        rows.append([mode, len(multi), f"{statistics.median(times):.2f}", f"{_p95(times):.2f}",
                     f"{statistics.median(evals):.0f}", f"{statistics.median(walls):.1f}"])
    table(["variant", "monologues (>= 2 sentences)", "median ms/sentence", "p95 ms/sentence",
           "median factor evaluations/monologue", "median ms/monologue"], rows)
    fewer = sum(1 for a, b in zip(per["mdcg"]["evals"], per["dcg"]["evals"]) if a < b)
    MD.append("")
    MD.append(f"MDCG needs fewer factor evaluations than flat DCG on {fewer} of {len(multi)} monologues; "
              f"median ratio {statistics.median(a / b for a, b in zip(per['mdcg']['evals'], per['dcg']['evals'])):.2f}.")
    parse_ms = [s.parse_ms for e in entries[:100] for s in parser.parse(e.text, [x.span for x in e.sentences]).sentences]
    MD.append(f"Parse time per sentence: median {statistics.median(parse_ms):.2f} ms.")
    OUT["speed"] = {"rows": rows, "mdcg_fewer_evaluations": [fewer, len(multi)],
                    "median_parse_ms": statistics.median(parse_ms)}


def _p95(v):
    v = sorted(v)
    return v[min(len(v) - 1, int(round(0.95 * (len(v) - 1))))]


# --------------------------------------------------------------------------- scaling
def with_distractors(e: Entry, n_total: int, seed: int) -> Entry | None:
    w = e.world()
    if len(w.cubes) >= n_total:
        return None
    used = set(w.colours)
    free = [c for c in COLOURS if c not in used]
    rng = random.Random(seed)
    objs = w.to_json()["objects"]
    taken = [tuple(o["position"][:2]) for o in objs]
    grid = [(round(-0.24 + 0.055 * i, 3), round(-0.30 + 0.055 * j, 3)) for i in range(7) for j in range(12)]
    rng.shuffle(grid)
    k = 0
    for x, y in grid:
        if len(objs) - len(w.bins) >= n_total:
            break
        if any(abs(x - a) < 0.05 and abs(y - b) < 0.05 for a, b in taken):
            continue
        objs.append({"id": f"d{k}", "type": "cube", "color": free[k % len(free)], "position": [x, y, 0.02]})
        taken.append((x, y))
        k += 1
    world = parse_world({"id": f"{e.world_id}+{n_total}", "objects": objs})
    aug = Entry(e.id, e.task, e.source, world.to_json(), e.text, e.sentences, e.expected)
    if check_relations(aug, world):
        return None
    # labels that range over all cubes would change meaning: keep only entries without them
    if any("type=cube" in t for s in e.sentences for p in s.phrases for t in p.symbols):
        return None
    # so would a cube described without its colour ("the other one", "the one beside it"): a distractor
    # fits that description as well as the cube meant, so its expected grounding would not be unchanged
    if _colourless_reference(e, w):
        return None
    return aug


#: References that find their cube through the context, whatever else is on the table.
_PRONOUNS = {"it", "them", "they", "that", "this", "those", "these", "that one", "this one"}


def _colourless_reference(e: Entry, world) -> bool:
    """Whether some phrase of ``e`` names a single cube without that cube's colour and is no pronoun."""
    for s in e.sentences:
        for p in s.phrases:
            if len(p.symbols) != 1 or "(" in p.symbols[0] or p.symbols[0] not in world:
                continue
            o = world.get(p.symbols[0])
            text = e.text[p.span[0]:p.span[1]].lower().strip(" ,.!?")
            if o.is_cube and o.color and text not in _PRONOUNS and o.color not in text:
                return True
    return False


def scaling(entries) -> None:
    section("HDCG against DCG with distractor cubes (test split)")
    model = load_model()
    parser = Parser()
    test = split_entries(entries, "test")
    rows, res = [], {}
    sizes = (8, 16, 32)
    sets = {}
    for n in sizes:
        aug = []
        for e in test:
            a = e if n == 8 else with_distractors(e, n, seed=n)
            if a is not None and (n == 8 or a is not None):
                aug.append(a)
        sets[n] = aug
    common = set.intersection(*(set(e.id for e in sets[n]) for n in sizes))
    for mode in ("mdcg", "hmdcg"):
        g = Grounder(model, DEFAULT_BEAM, mode)
        for n in sizes:
            es = [e for e in sets[n] if e.id in common]
            rep = evaluate_entries(g, es, parser, outcomes=False, spacy_segmentation=False)
            res[(mode, n)] = rep
            rows.append([{"mdcg": "DCG (no first pass)", "hmdcg": "HDCG"}[mode], n, len(es),
                         f"{rep.median_ground_ms:.2f}", f"{rep.p95_ground_ms:.2f}", rep.factor_evaluations,
                         pct(rep.sentence_accuracy)])
    table(["variant", "cubes (at most)", "monologues", "median ms/sentence", "p95 ms/sentence",
           "factor evaluations", "sentence exact"], rows)
    ratio = res[("hmdcg", 32)].median_ground_ms / max(1e-9, res[("hmdcg", 8)].median_ground_ms)
    MD.append("")
    MD.append(f"HDCG median time at 32 cubes / at 8 cubes: {ratio:.2f} (target <= 4).")
    OUT["scaling"] = {"rows": rows, "hdcg_32_over_8": ratio}


def training_time(entries) -> None:
    section("Training time")
    t0 = time.perf_counter()
    model = train(entries)
    secs = time.perf_counter() - t0
    table(["corpus", "sentences", "examples", "seconds"],
          [["whole corpus", model.meta["sentences"], model.meta["examples"], f"{secs:.1f}"]])
    OUT["training"] = {"seconds": secs, **{k: model.meta[k] for k in ("sentences", "examples", "timings_ms")}}


def cross_validation(entries, folds: int = 4) -> None:
    """Every world held out once: a fairer estimate than one 250-sentence test split."""
    section(f"Cross-validation by world ({folds} folds, whole corpus)")
    res = fold_evaluation(entries, folds, fold_of=lambda world_id: zlib.crc32(world_id.encode()) % folds)
    rows = [[f["fold"], f["test"], f["sentences"], pct(f["sentence_accuracy"]), pct(f["monologue_accuracy"]),
             f"{f['train_s']:.0f}"] for f in res["folds"]]
    rows.append(["all", sum(f["test"] for f in res["folds"]), sum(f["sentences"] for f in res["folds"]),
                 pct(res["pooled_sentence_accuracy"]), pct(res["pooled_monologue_accuracy"]), ""])
    table(["fold", "monologues", "sentences", "sentence exact", "monologue exact", "training s"], rows)
    OUT["cv"] = {"folds": folds, "sentence_accuracy": res["pooled_sentence_accuracy"],
                 "monologue_accuracy": res["pooled_monologue_accuracy"], "per_fold": res["folds"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="accuracy,segmentation,learned,nonce,speed,scaling,training,cv")
    ap.add_argument("--quick", action="store_true", help="three ablations only")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    ap.add_argument("--merge", action="store_true",
                    help="keep the other sections of an earlier run's results (re-run only --only)")
    args = ap.parse_args(argv)
    entries = load_corpus()
    parts = args.only.split(",")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    steps = {"accuracy": lambda: accuracy(entries, Grounder(load_model())),
             "segmentation": lambda: segmentation(entries),
             "learned": lambda: learned(entries, args.quick), "nonce": lambda: nonce(entries),
             "speed": lambda: speed(entries), "scaling": lambda: scaling(entries),
             "training": lambda: training_time(entries), "cv": lambda: cross_validation(entries)}
    unknown = [p for p in parts if p not in steps]
    if unknown:
        print(f"grounder bench: error: unknown section(s) {', '.join(unknown)}", file=sys.stderr)
        return 2
    sections_md: dict[str, list[str]] = {}
    runs: dict[str, str] = {}
    if args.merge and (out / "grounder.json").exists():
        old = json.loads((out / "grounder.json").read_text())
        sections_md = old.pop("_md", {})
        runs = old.pop("_runs", {})
        OUT.update(old)
    stamp = time.strftime('%Y-%m-%d %H:%M')

    def save() -> None:  # after every section, so an interrupted run keeps what it measured
        OUT["_md"], OUT["_runs"] = sections_md, runs
        atomic_write_json(out / "grounder.json", OUT)
        head = ["# Grounder benchmark", "", f"In one process per run; beam {DEFAULT_BEAM}; {len(entries)} corpus "
                "monologues; a shared 2-core machine. Sections and the time of the run that produced them: "
                + ", ".join(f"{k} ({runs[k]})" for k in steps if k in runs) + "."]
        body = [line for k in steps if k in sections_md for line in sections_md[k]]
        atomic_write_text(out / "grounder.md", "\n".join(head + body) + "\n")

    try:
        for name in steps:
            if name in parts:
                MD.clear()
                steps[name]()
                sections_md[name], runs[name] = list(MD), stamp
                save()
    except KeyboardInterrupt:
        MD.append("\n*Interrupted: this section is incomplete.*")
        sections_md[name], runs[name] = list(MD), stamp
        save()
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
