"""Splits: train, dev and test by world, and the lexical holdout by word.

The world-to-split map in ``splits/worlds.json`` is the source of truth (every
world not listed there is in train). ``train.txt``, ``dev.txt`` and
``test.txt`` list entry ids and are derived from it deterministically by
:func:`write_splits`. The lexical holdout (``splits/lexical.json``) names
held-out content words; its test part is every entry with a sentence that uses
one of them in a grounded phrase, and its train part is every train or dev
entry that uses none of them anywhere, so the words never occur in training.
"""
from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Iterable

from lang2ltl.io import atomic_write_json, atomic_write_text

from .format import SPLITS_DIR, Entry

SPLITS = ("train", "dev", "test")


def world_splits() -> dict[str, str]:
    data = json.loads((SPLITS_DIR / "worlds.json").read_text())
    return {w: name for name in ("dev", "test") for w in data.get(name, [])}


def split_of_world(world_id: str) -> str:
    return world_splits().get(world_id, "train")


def load_splits(missing_ok: bool = False) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for name in SPLITS:
        path = SPLITS_DIR / f"{name}.txt"
        if not path.exists():
            if missing_ok:
                continue
            raise FileNotFoundError(path)
        out[name] = [line.strip() for line in path.read_text().splitlines() if line.strip()]
    lex = SPLITS_DIR / "lexical.json"
    if lex.exists():
        data = json.loads(lex.read_text())
        out["lexical"] = list(data.get("test", []))
        out["lexical_train"] = list(data.get("train", []))
        out["lexical_words"] = list(data.get("words", []))
    return out


def _words(text: str) -> set[str]:
    return set(re.findall(r"[a-z]+", text.lower()))


def lexical_words() -> list[str]:
    path = SPLITS_DIR / "lexical.json"
    return list(json.loads(path.read_text()).get("words", [])) if path.exists() else []


def uses_word_in_grounded_phrase(entry: Entry, words: set[str]) -> bool:
    for s in entry.sentences:
        for p in s.phrases:
            if p.symbols and p.span != s.span and _words(entry.phrase_text(p)) & words:
                return True
        if s.root.symbols and _words(entry.text[s.span[0]:s.span[1]]) & words:
            return True
    return False


def write_splits(entries: Iterable[Entry], words: list[str] | None = None) -> dict[str, list[str]]:
    """Derive and write the entry-id lists; returns them."""
    entries = list(entries)
    by = {name: [] for name in SPLITS}
    for e in sorted(entries, key=lambda e: e.id):
        by[split_of_world(e.world_id)].append(e.id)
    for name, ids in by.items():
        atomic_write_text(SPLITS_DIR / f"{name}.txt", "".join(f"{i}\n" for i in ids))
    words = words if words is not None else lexical_words()
    if words:
        wset = set(words)
        test = [e.id for e in sorted(entries, key=lambda e: e.id)
                if split_of_world(e.world_id) != "test" and uses_word_in_grounded_phrase(e, wset)]
        train = [e.id for e in sorted(entries, key=lambda e: e.id)
                 if split_of_world(e.world_id) != "test" and not (_words(e.text) & wset)]
        atomic_write_json(SPLITS_DIR / "lexical.json", {
            "_doc": "Lexical holdout: 'test' entries use a held-out word in a grounded phrase; 'train' entries "
                    "(train and dev worlds) never use any held-out word. Shipped models train on 'train' only.",
            "words": sorted(words), "test": test, "train": train})
        by["lexical"], by["lexical_train"] = test, train
    return by


def training_ids(entries: Iterable[Entry]) -> list[str]:
    """Entries a shipped model may train on: train and dev, minus anything using a held-out word."""
    splits = load_splits(missing_ok=True)
    allowed = set(splits.get("train", [])) | set(splits.get("dev", []))
    if "lexical_train" in splits:
        allowed &= set(splits["lexical_train"])
    return [e.id for e in entries if e.id in allowed]
