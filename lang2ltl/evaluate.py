"""Scoring a grounder on corpus entries: exact match, outcomes, per phrase and phenomenon, and time.

* **Sentence exact match**: every root grounding of the sentence is right
  (the predicted root symbol set equals the annotated one), with the corpus's
  segmentation; also with the parser's own (the learned segmenter) and with
  spaCy's, where a gold sentence counts only if one predicted sentence covers it
  alone.
* **Monologue exact match**: every sentence of the monologue is right.
* **Final-state match**: the predicted groundings, compiled, synthesized and run
  by the symbolic executor, give the expected outcome (the final state, the
  conflicting sentences, or the missing object); also when the text is
  segmented by the parser itself, as ``lang2ltl plan`` and ``run`` do.
* **Per phrase**: aligned phrases whose symbol set is right.
* **Per phenomenon**: sentence exact match among the sentences that show it.
* **Time**: grounding and parse milliseconds per sentence (median, p95).
"""
from __future__ import annotations

import statistics
import time
from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

from .errors import Lang2LtlError
from .infer import Grounder
from .parse import SPACY, Parser
from .symbols import parse_symbol
from .task import MissingObject


@dataclass
class EvalReport:
    sentence_accuracy: float = 0.0
    sentence_accuracy_spacy: float = 0.0
    sentence_accuracy_segmented: float = 0.0
    final_state_accuracy_segmented: float = 0.0
    monologue_accuracy: float = 0.0
    final_state_accuracy: float = 0.0
    phrase_accuracy: float = 0.0
    phenomena: dict[str, dict[str, float]] = field(default_factory=dict)
    by_task: dict[str, float] = field(default_factory=dict)
    median_ground_ms: float = 0.0
    p95_ground_ms: float = 0.0
    median_parse_ms: float = 0.0
    sentences: int = 0
    monologues: int = 0
    unaligned_spans: int = 0
    factor_evaluations: int = 0
    errors: list[dict[str, Any]] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        return {k: (round(v, 4) if isinstance(v, float) else v) for k, v in self.__dict__.items()}


def _pct(values: Sequence[float], q: float) -> float:
    if not values:
        return 0.0
    v = sorted(values)
    return v[min(len(v) - 1, int(round(q * (len(v) - 1))))]


def outcome_matches(entry, world, roots, texts, gold_index: Sequence[Sequence[int]] | None = None) -> bool:
    """Whether predicted root groundings produce the entry's expected outcome. ``gold_index`` maps
    each predicted sentence to the gold sentences it covers, when the text was segmented
    differently from the corpus (the conflicting sentences are compared as gold indices)."""
    from .pipeline import evaluate as run_pipeline
    exp = entry.expected
    try:
        out = run_pipeline(world, roots, texts, None, find_core=exp.unrealizable is not None, check=False)
    except MissingObject:
        return exp.missing_object is not None
    except Lang2LtlError:
        return False
    if exp.missing_object is not None:
        return False
    if exp.unrealizable is not None:
        if out.realizable is not False:
            return False
        if gold_index is None:
            return sorted(out.core) == sorted(exp.unrealizable)
        return {g for i in out.core for g in gold_index[i]} == set(exp.unrealizable)
    if not out.realizable or out.run is None:
        return False
    got = out.run.final_state
    return all(got.get(k) == v for k, v in exp.final_state.items() if k in got) and \
        set(got) <= set(exp.final_state)


def evaluate_entries(grounder: Grounder, entries: Sequence, parser: Parser | None = None, outcomes: bool = True,
                     spacy_segmentation: bool = True, progress: Callable[[], None] | None = None,
                     lexical_words: Sequence[str] | None = None) -> EvalReport:
    """Score ``grounder`` on ``entries``. With ``lexical_words``, sentence accuracy counts only the
    sentences that use one of them (the lexical holdout); the rest still feed monologue scores."""
    from corpora.stats import sentence_phenomena
    from .train import align
    parser = parser or Parser()
    rep = EvalReport()
    import re as _re
    held = {w.lower() for w in lexical_words} if lexical_words else None
    sent_ok = mono_ok = fs_ok = 0
    ph_ok = ph_n = 0
    spacy_ok = own_ok = own_fs = 0
    spacy_parser = Parser(parser.nlp, SPACY) if spacy_segmentation else None
    ground_ms, parse_ms = [], []
    phen: dict[str, list[int]] = defaultdict(list)
    task_ok: dict[str, list[int]] = defaultdict(list)
    for e in entries:
        world = e.world()
        parse = parser.parse(e.text, [s.span for s in e.sentences])
        groundings, results = grounder.ground(parse, world)
        all_ok = True
        counted = [held is None or bool(set(_re.findall(r"[a-z]+", e.sentence_text(i).lower())) & held)
                   for i in range(len(e.sentences))]
        for i, (r, ann) in enumerate(zip(results, e.sentences)):
            gold_root = frozenset(parse_symbol(t, world) for t in ann.root.symbols)
            ok = r.root == gold_root
            all_ok &= ok
            if not counted[i]:
                continue
            sent_ok += ok
            task_ok[e.task].append(int(ok))
            ground_ms.append(r.ground_ms)
            parse_ms.append(r.sentence.parse_ms)
            rep.factor_evaluations += r.factor_evaluations
            for name in sentence_phenomena(e, i):
                phen[name].append(int(ok))
            annotated = [(p.span, tuple(parse_symbol(t, world) for t in p.symbols)) for p in ann.phrases]
            gold, unmatched = align(e.text, r.sentence, annotated, ann.span)
            rep.unaligned_spans += unmatched
            for pid, syms in gold.items():
                ph_n += 1
                ph_ok += r.phrases.get(pid, frozenset()) == syms
            if not ok and len(rep.errors) < 400:
                rep.errors.append({"id": e.id, "sentence": i, "text": e.sentence_text(i),
                                   "gold": sorted(map(str, gold_root)), "predicted": sorted(map(str, r.root))})
            rep.sentences += 1
        mono_ok += all_ok
        if outcomes:
            texts = [e.sentence_text(i) for i in range(len(e.sentences))]
            fs_ok += outcome_matches(e, world, [r.root for r in results], texts)
        if spacy_segmentation:
            spacy_ok += self_segmented(grounder, spacy_parser, e, world, counted, False)[0]
            ok, fs = self_segmented(grounder, parser, e, world, counted, outcomes)
            own_ok += ok
            own_fs += fs
        rep.monologues += 1
        if progress is not None:
            progress()
    n = max(1, rep.sentences)
    rep.sentence_accuracy = sent_ok / n
    rep.sentence_accuracy_spacy = spacy_ok / n if spacy_segmentation else 0.0
    rep.sentence_accuracy_segmented = own_ok / n if spacy_segmentation else 0.0
    rep.final_state_accuracy_segmented = own_fs / max(1, rep.monologues) if spacy_segmentation and outcomes else 0.0
    rep.monologue_accuracy = mono_ok / max(1, rep.monologues)
    rep.final_state_accuracy = fs_ok / max(1, rep.monologues) if outcomes else 0.0
    rep.phrase_accuracy = ph_ok / max(1, ph_n)
    rep.phenomena = {k: {"sentences": len(v), "accuracy": round(sum(v) / len(v), 4)} for k, v in sorted(phen.items())}
    rep.by_task = {k: round(sum(v) / len(v), 4) for k, v in sorted(task_ok.items())}
    rep.median_ground_ms = statistics.median(ground_ms) if ground_ms else 0.0
    rep.p95_ground_ms = _pct(ground_ms, 0.95)
    rep.median_parse_ms = statistics.median(parse_ms) if parse_ms else 0.0
    return rep


def self_segmented(grounder: Grounder, parser: Parser, entry, world, counted: Sequence[bool],
                    outcomes: bool) -> tuple[int, bool]:
    """Sentences right when ``parser`` segments the text itself (a gold sentence must map to one
    predicted one; only the gold sentences marked in ``counted`` are scored), and whether the
    outcome is right (with ``outcomes``)."""
    parse = parser.parse(entry.text)
    _, results = grounder.ground(parse, world)
    ok = 0
    for ann, use in zip(entry.sentences, counted):
        if not use:
            continue
        gold_root = frozenset(parse_symbol(t, world) for t in ann.root.symbols)
        a0, a1 = ann.span
        match = [r for r in results if r.sentence.span[0] <= a0 + 1 and r.sentence.span[1] >= a1 - 1
                 and (r.sentence.span[1] - r.sentence.span[0]) <= (a1 - a0) + 2]
        if len(match) == 1 and match[0].root == gold_root:
            ok += 1
    if not outcomes:
        return ok, False
    gold_index = [[g for g, ann in enumerate(entry.sentences)
                   if ann.span[0] < r.sentence.span[1] and r.sentence.span[0] < ann.span[1]] for r in results]
    fs = outcome_matches(entry, world, [r.root for r in results], [s.text for s in parse.sentences], gold_index)
    return ok, fs


def fold_evaluation(entries: Sequence, folds: int, beam: int | None = None, mode: str = "hmdcg",
                    outcomes: bool = False, fold_of: Callable[[str], int] | None = None) -> dict[str, Any]:
    """K-fold cross-validation within the given entries; folds are fixed by world id: ``fold_of(world_id)``,
    by default round robin over the sorted world ids. ``sentence_accuracy`` is the mean over folds,
    ``pooled_*`` count every held-out sentence (monologue) once."""
    from .infer import DEFAULT_BEAM
    from .train import train
    if fold_of is None:
        order = {w: i % folds for i, w in enumerate(sorted({e.world_id for e in entries}))}
        fold_of = order.__getitem__
    scores, right, right_mono = [], 0.0, 0.0
    for k in range(folds):
        tr = [e for e in entries if fold_of(e.world_id) != k]
        te = [e for e in entries if fold_of(e.world_id) == k]
        t0 = time.perf_counter()
        model = train(tr)
        train_s = time.perf_counter() - t0
        rep = evaluate_entries(Grounder(model, beam or DEFAULT_BEAM, mode), te, outcomes=outcomes,
                               spacy_segmentation=False)
        right += rep.sentences * rep.sentence_accuracy
        right_mono += len(te) * rep.monologue_accuracy
        scores.append({"fold": k, "train": len(tr), "test": len(te), "sentences": rep.sentences,
                       "sentence_accuracy": round(rep.sentence_accuracy, 4),
                       "monologue_accuracy": round(rep.monologue_accuracy, 4), "train_s": round(train_s, 1)})
    mean = sum(s["sentence_accuracy"] for s in scores) / len(scores)
    return {"folds": scores, "sentence_accuracy": round(mean, 4),
            "pooled_sentence_accuracy": right / max(1, sum(s["sentences"] for s in scores)),
            "pooled_monologue_accuracy": right_mono / max(1, sum(s["test"] for s in scores))}


def learning_curve(train_entries: Sequence, test_entries: Sequence, path: str, beam: int | None = None,
                   mode: str = "hmdcg", fractions: Sequence[float] = (0.125, 0.25, 0.5, 0.75, 1.0)) -> list:
    """Train on growing prefixes (by world, fixed order), score on the test entries, plot to a PNG."""
    from .infer import DEFAULT_BEAM
    from .train import train
    worlds = sorted({e.world_id for e in train_entries})
    points = []
    for f in fractions:
        keep = set(worlds[:max(1, int(round(f * len(worlds))))])
        tr = [e for e in train_entries if e.world_id in keep]
        model = train(tr)
        rep = evaluate_entries(Grounder(model, beam or DEFAULT_BEAM, mode), test_entries, outcomes=False,
                               spacy_segmentation=False)
        points.append((sum(len(e.sentences) for e in tr), rep.sentence_accuracy))
    plot_curve(points, path)
    return points


def plot_curve(points: Sequence[tuple[int, float]], path: str) -> None:
    """A small line plot of (training sentences, accuracy), drawn with Pillow."""
    import io as _io

    from PIL import Image, ImageDraw
    from .io import atomic_write_bytes
    W, H, m = 640, 400, 50
    img = Image.new("RGB", (W, H), "white")
    d = ImageDraw.Draw(img)
    d.line([(m, H - m), (W - m, H - m)], fill="black")
    d.line([(m, m), (m, H - m)], fill="black")
    xmax = max(p[0] for p in points) or 1
    xy = [(m + (W - 2 * m) * x / xmax, H - m - (H - 2 * m) * y) for x, y in points]
    d.line(xy, fill="blue", width=3)
    for (x, y), (px, py) in zip(xy, points):
        d.ellipse([x - 4, y - 4, x + 4, y + 4], fill="blue")
        d.text((x - 10, y - 18), f"{py:.2f}", fill="black")
    for frac in (0.0, 0.5, 1.0):
        y = H - m - (H - 2 * m) * frac
        d.text((10, y - 6), f"{frac:.1f}", fill="black")
    d.text((W // 2 - 80, H - 30), "training sentences", fill="black")
    d.text((m, 15), "sentence exact match on the test split", fill="black")
    for x, (px, _) in zip(xy, points):
        d.text((x[0] - 10, H - m + 5), str(px), fill="black")
    buf = _io.BytesIO()
    img.save(buf, format="PNG")
    atomic_write_bytes(path, buf.getvalue())
