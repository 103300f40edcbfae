"""Corpus statistics and measured diversity.

Diversity is measured on *frames*: each sentence is delexicalized (colour,
type, relation, number and object words become placeholders; case and
punctuation are dropped), so "put the red cube in the left bin" and "put the
blue block in the right bin" share the frame ``put the COL TYPE in the REL
TYPE``. ``max_frame_share`` is the share of sentences in the most common
frame; ``test_frames_unseen`` is the share of the test split's distinct frames
that never occur in train.

The placeholder lexicon below is part of the *measurement*, not of the
grounder: the grounder never sees it.
"""
from __future__ import annotations

import re
from collections import Counter
from typing import Any, Iterable

from lang2ltl.symbols import PHENOMENA, parse_symbol
from lang2ltl.world import COLOURS

from .format import Entry
from .splits import load_splits

COLOUR_WORDS = set(COLOURS) | {"grey", "crimson", "scarlet", "violet", "navy", "azure", "teal", "lime", "maroon",
                               "golden", "gold", "silver", "magenta", "cyan", "beige", "tan", "reddish", "bluish",
                               "greenish", "yellowish", "blu", "bleu", "rde", "gren", "yelow", "purpel", "orang"}
TYPE_WORDS = {"cube", "cubes", "block", "blocks", "box", "boxes", "brick", "bricks", "bin", "bins", "basket",
              "baskets", "crate", "crates", "container", "containers", "bucket", "buckets", "tray", "trays",
              "one", "ones", "thing", "things", "piece", "pieces", "tower", "towers", "stack", "stacks", "pile",
              "piles", "square", "squares", "object", "objects", "item", "items", "cubs", "cueb", "blok", "bloc"}
RELATION_WORDS = {"left", "right", "front", "back", "middle", "center", "centre", "top", "bottom", "near", "nearest",
                  "next", "closest", "leftmost", "rightmost", "frontmost", "under", "below", "beneath", "above",
                  "beside", "behind", "far", "farthest", "furthest", "closer", "lower", "upper", "highest", "lowest"}
NUMBER_WORDS = {"two", "three", "four", "five", "six", "seven", "eight", "both", "single", "first", "second", "third"}
ANAPHORA = re.compile(r"\b(it|them|they|that one|this one|the same|those|these|the other)\b", re.I)
_WORD = re.compile(r"[a-z]+|\d+")


def delexicalize(text: str) -> str:
    out = []
    for w in _WORD.findall(text.lower()):
        if w in COLOUR_WORDS:
            out.append("COL")
        elif w in TYPE_WORDS:
            out.append("TYPE")
        elif w in RELATION_WORDS:
            out.append("REL")
        elif w.isdigit() or w in NUMBER_WORDS:
            out.append("NUM")
        elif re.fullmatch(r"[a-z]\d+|cube\d+|[a-z]+_\d+", w):
            out.append("OBJ")
        else:
            out.append(w)
    return " ".join(out)


def sentence_phenomena(entry: Entry, i: int) -> set[str]:
    """Inventory phenomena a sentence shows, from its labels (and its words, for anaphora)."""
    kinds = set()
    s = entry.sentences[i]
    for p in s.phrases:
        for t in p.symbols:
            try:
                kinds |= {x.kind for x in parse_symbol(t).walk()}
            except Exception:  # noqa: BLE001 - invalid labels are the validator's business
                continue
    out = {name for name, ks in PHENOMENA.items() if kinds & set(ks)}
    text = entry.sentence_text(i)
    # Attributes are usually expressed inside a description grounded to an object ("the blue cube" -> b1),
    # so a grounded noun phrase that names a colour shows the phenomenon too.
    if any(p.type == "NP" and p.symbols and set(_WORD.findall(entry.phrase_text(p).lower())) & COLOUR_WORDS
           for p in s.phrases):
        out.add("attribute")
    np_texts = [entry.phrase_text(p) for p in s.phrases if p.type == "NP" and p.symbols]
    if any(ANAPHORA.search(t) for t in np_texts) or ("it" in text.lower().split() and np_texts):
        out.add("anaphora")
    return out


def lemmas(entries: Iterable[Entry]) -> set[str]:
    """Distinct content-word lemmas (nouns, verbs, adjectives, adverbs) over all sentences."""
    from lang2ltl.parse import load_pipeline
    nlp = load_pipeline()
    texts = [e.sentence_text(i) for e in entries for i in range(len(e.sentences))]
    out = set()
    for doc in nlp.pipe(texts, batch_size=64):
        for t in doc:
            if t.pos_ in ("NOUN", "VERB", "ADJ", "ADV") and t.is_alpha and not t.is_stop:
                out.add(t.lemma_.lower())
    return out


def compute(entries: list[Entry], with_lemmas: bool = True) -> dict[str, Any]:
    splits = load_splits(missing_ok=True)
    split_of = {eid: name for name in ("train", "dev", "test") for eid in splits.get(name, [])}
    n_sent = sum(len(e.sentences) for e in entries)
    by = lambda key: dict(sorted(Counter(key(e) for e in entries).items()))  # noqa: E731
    sent_by_task = Counter()
    phen = Counter()
    frames = Counter()
    frames_by_split: dict[str, set[str]] = {"train": set(), "dev": set(), "test": set()}
    outcome = Counter()
    for e in entries:
        sent_by_task[e.task] += len(e.sentences)
        outcome[e.expected.kind] += 1
        for i in range(len(e.sentences)):
            phen.update(sentence_phenomena(e, i))
            f = delexicalize(e.sentence_text(i))
            frames[f] += 1
            if e.id in split_of:
                frames_by_split[split_of[e.id]].add(f)
    test_frames = frames_by_split["test"]
    unseen = [f for f in test_frames if f not in frames_by_split["train"]]
    out: dict[str, Any] = {
        "monologues": len(entries),
        "sentences": n_sent,
        "worlds": len({e.world_id for e in entries}),
        "hand_fraction": round(sum(1 for e in entries if e.source == "hand") / max(1, len(entries)), 4),
        "monologues_by_task": by(lambda e: e.task),
        "sentences_by_task": dict(sorted(sent_by_task.items())),
        "stacking_sentence_fraction": round(sent_by_task["stacking"] / max(1, n_sent), 4),
        "monologues_by_source": by(lambda e: e.source),
        "monologues_by_split": by(lambda e: split_of.get(e.id, "none")),
        "outcomes": dict(sorted(outcome.items())),
        "phenomena": {k: phen.get(k, 0) for k in list(PHENOMENA) + ["anaphora"]},
        "distinct_frames": len(frames),
        "max_frame_share": round(max(frames.values()) / max(1, n_sent), 4) if frames else 0.0,
        "most_common_frames": frames.most_common(5),
        "test_frames_unseen": round(len(unseen) / max(1, len(test_frames)), 4),
        "cube_counts": by(lambda e: len(e.world().cubes)),
    }
    if with_lemmas:
        lem = lemmas(entries)
        out["lemmas"] = len(lem)
    return out
