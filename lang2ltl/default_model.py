"""The shipped default model: where it lives, how it is loaded, how it is rebuilt.

The default model is trained on the corpus's train and dev splits only, minus
every entry that uses a word of the lexical holdout (README, "Splits and
models"); the test split and the lexical holdout never train it. Rebuild it
with ``make model`` (``lang2ltl train --default``), which is deterministic.
"""
from __future__ import annotations

import functools
from pathlib import Path

from .errors import BadInput

DEFAULT_MODEL_PATH = Path(__file__).resolve().parent / "models" / "default.json"


@functools.lru_cache(maxsize=4)
def load_model(path: str | None = None):
    from .model import Model
    p = Path(path) if path else DEFAULT_MODEL_PATH
    if not p.exists():
        if path is None:
            raise BadInput(f"the default model {p} is missing; rebuild it with `make model`")
        raise BadInput(f"{p}: no such model file")
    return Model.load(p)


def default_grounder(beam: int | None = None, mode: str = "hmdcg", model: str | None = None):
    """A grounder over the shipped model (or the model file given)."""
    from .infer import DEFAULT_BEAM, Grounder
    return Grounder(load_model(model), beam=beam or DEFAULT_BEAM, mode=mode)


def training_entries(corpus_paths=None):
    """The corpus entries the shipped model is trained on."""
    from corpora.format import load_corpus
    from corpora.splits import training_ids
    entries = load_corpus(corpus_paths)
    ids = set(training_ids(entries))
    return [e for e in entries if e.id in ids]
