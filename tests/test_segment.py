"""The learned sentence segmenter: features, training, the shipped model, and the Parser using it."""
from types import SimpleNamespace

import pytest

from lang2ltl.parse import SPACY, Parser, default_segmenter
from lang2ltl.segment import Segmenter, _layout, boundary_scores, gap_features, gaps, train_segmenter


@pytest.fixture(scope="module")
def parser():
    return Parser()


def _entry(*sentences: str):
    text, spans = "", []
    for s in sentences:
        if text:
            text += " "
        spans.append(SimpleNamespace(span=(len(text), len(text) + len(s))))
        text += s
    return SimpleNamespace(text=text, sentences=spans)


def test_gap_features_see_punctuation_spacy_and_crossing_arcs(parser):
    doc = parser.nlp("Pick up the red cube. Put it in the bin")
    i = next(t.i for t in doc if t.text == "Put")
    f = gap_features(doc, i, "P")
    assert "prev_end" in f and "spacy_start" in f and "w=put" in f
    # Inside a noun phrase the determiner's arc crosses the gap: no boundary feature from punctuation.
    j = next(t.i for t in doc if t.text == "red")
    g = gap_features(doc, j, "P")
    assert "prev_end" not in g and any(x.startswith("xr=") for x in g)
    assert _layout(doc).crossing[j] >= 1


def test_gaps_are_word_starts_after_whitespace(parser):
    doc = parser.nlp("dont drop it, ok?")
    words = [doc[i].text for i in gaps(doc)]
    assert "nt" not in words and "," not in words and "?" not in words and words[0] == "drop"


def test_training_learns_run_on_boundaries_from_examples(parser):
    # Unpunctuated monologues where every new instruction starts a sentence; the spaCy
    # baseline keeps each text as one sentence.
    colours = ["red", "blue", "green", "yellow", "white", "black"]
    entries = []
    for k, a in enumerate(colours):
        for b in colours:
            if a != b:
                entries.append(_entry(f"pick up the {a} cube", f"then put it on the {b} one",
                                      "thanks" if k % 2 else "dont touch the others"))
    seg = train_segmenter(entries, parser.nlp)
    doc = parser.nlp("pick up the purple cube then put it on the orange one dont touch the others")
    got = [doc.text[a:b] for a, b in seg.spans(doc)]
    assert got == ["pick up the purple cube", "then put it on the orange one", "dont touch the others"]
    spacy_spans = Parser(parser.nlp, SPACY).segment(doc.text)
    assert len(spacy_spans) < 3


def test_a_punctuation_only_piece_joins_the_sentence_before(parser):
    seg = Segmenter({"bias": -5.0, "w=!": 50.0})
    doc = parser.nlp("put it in the bin !")
    assert [doc.text[a:b] for a, b in seg.spans(doc)] == ["put it in the bin !"]


def test_segmenter_round_trips_through_json(tmp_path):
    seg = Segmenter({"bias": -1.5, "w=then": 2.25}, {"entries": 3})
    path = seg.save(tmp_path / "seg.json")
    back = Segmenter.load(path)
    assert back == seg


def test_shipped_segmenter_splits_run_ons_and_keeps_punctuated_text(parser):
    assert default_segmenter() is not None and parser.segmenter is default_segmenter()
    text = "pick up the red cube on ur left then put it in the left bin dont use ur right hand"
    assert len(parser.parse(text).sentences) >= 2
    text = "Pick up the blue cube with your right hand. Drop it in the right bin."
    assert [s.text for s in parser.parse(text).sentences] == \
        ["Pick up the blue cube with your right hand.", "Drop it in the right bin."]


def test_shipped_segmenter_beats_spacy_on_the_test_split(parser):
    """Regression floor: boundary F1 and exact segmentation on held-out worlds, learned vs spaCy."""
    from corpora.format import load_corpus
    from corpora.splits import load_splits
    test = set(load_splits()["test"])
    entries = [e for e in load_corpus(None) if e.id in test]
    gold = [[tuple(s.span) for s in e.sentences] for e in entries]
    spacy_parser = Parser(parser.nlp, SPACY)
    learned = boundary_scores([parser.segment(e.text) for e in entries], gold)
    spacy = boundary_scores([spacy_parser.segment(e.text) for e in entries], gold)
    assert learned["f1"] >= 0.88 and learned["f1"] > spacy["f1"]
    assert learned["exact"] > spacy["exact"]


def test_caller_given_boundaries_bypass_the_segmenter(parser):
    text = "pick up the red cube then put it in the left bin"
    (s,) = parser.parse(text, [(0, len(text))]).sentences
    assert s.text == text
