"""Groundings: which symbols each phrase of each sentence means.

The value the grounder produces and the compiler reads. For every sentence it
holds the phrase groundings (phrase id, type, character span, symbol set) and
the sentence's *root* groundings: the instructions, ordering markers and
discourse symbols that the compiler turns into a spec.

JSON form (README, "Groundings")::

    {"text": "Pick up the blue cube. Drop it in the right bin.",
     "sentences": [
       {"index": 0, "span": [0, 22], "text": "Pick up the blue cube.",
        "root": ["pick(object=b1)"], "probability": 0.97,
        "phrases": [{"id": "s0.p2", "type": "NP", "span": [8, 21], "text": "the blue cube",
                     "symbols": ["b1"], "probability": 0.99}, ...]},
       ...]}

Only ``sentences[*].root`` (and ``text`` for messages) is required when a
groundings file is written by hand for ``lang2ltl compile``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable

from .errors import BadInput
from .symbols import BadSymbol, Symbol, parse_symbol
from .world import World


@dataclass(frozen=True)
class PhraseGrounding:
    """The symbols one phrase is grounded to."""

    id: str
    type: str
    span: tuple[int, int]
    text: str
    symbols: frozenset[Symbol]
    probability: float | None = None

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"id": self.id, "type": self.type, "span": list(self.span), "text": self.text,
                               "symbols": sorted(str(s) for s in self.symbols)}
        if self.probability is not None:
            out["probability"] = round(self.probability, 6)
        return out


@dataclass(frozen=True)
class SentenceGroundings:
    """One sentence: its root groundings (what the compiler reads) and its phrases."""

    index: int
    text: str
    root: frozenset[Symbol]
    span: tuple[int, int] | None = None
    phrases: tuple[PhraseGrounding, ...] = ()
    probability: float | None = None

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"index": self.index}
        if self.span is not None:
            out["span"] = list(self.span)
        out["text"] = self.text
        out["root"] = sorted(str(s) for s in self.root)
        if self.probability is not None:
            out["probability"] = round(self.probability, 6)
        if self.phrases:
            out["phrases"] = [p.to_json() for p in self.phrases]
        return out


@dataclass(frozen=True)
class Groundings:
    """Groundings of a whole monologue, one entry per sentence in order."""

    text: str
    sentences: tuple[SentenceGroundings, ...]
    meta: dict[str, Any] = field(default_factory=dict, compare=False)

    @property
    def roots(self) -> list[frozenset[Symbol]]:
        return [s.root for s in self.sentences]

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"text": self.text, "sentences": [s.to_json() for s in self.sentences]}
        if self.meta:
            out["meta"] = self.meta
        return out

    @classmethod
    def from_json(cls, data: Any, world: World | None = None, source: str = "<groundings>") -> "Groundings":
        """Read the JSON form; symbols are parsed and (with a world) checked against it."""
        if not isinstance(data, dict) or not isinstance(data.get("sentences"), list):
            raise BadInput(f"{source}: groundings are a JSON object with a 'sentences' list")
        if not data["sentences"]:
            raise BadInput(f"{source}: 'sentences' is empty")
        sentences = []
        for i, raw in enumerate(data["sentences"]):
            where = f"{source}: sentence {i}"
            if not isinstance(raw, dict):
                raise BadInput(f"{where}: each sentence is a JSON object")
            root = _symbols(raw.get("root", []), world, f"{where} root")
            phrases = []
            for j, p in enumerate(raw.get("phrases", []) or []):
                if not isinstance(p, dict) or "symbols" not in p:
                    raise BadInput(f"{where}: phrase {j} needs 'symbols'")
                span = p.get("span") or [0, 0]
                phrases.append(PhraseGrounding(str(p.get("id", f"s{i}.p{j}")), str(p.get("type", "")),
                                               (int(span[0]), int(span[1])), str(p.get("text", "")),
                                               _symbols(p["symbols"], world, f"{where} phrase {j}"),
                                               p.get("probability")))
            span = raw.get("span")
            sentences.append(SentenceGroundings(int(raw.get("index", i)), str(raw.get("text", "")), root,
                                                (int(span[0]), int(span[1])) if span else None,
                                                tuple(phrases), raw.get("probability")))
        text = data.get("text")
        if not isinstance(text, str):
            text = " ".join(s.text for s in sentences)
        return cls(text, tuple(sentences), dict(data.get("meta", {}) or {}))


def _symbols(texts: Any, world: World | None, where: str) -> frozenset[Symbol]:
    if not isinstance(texts, list) or not all(isinstance(t, str) for t in texts):
        raise BadInput(f"{where}: symbols are a list of strings such as \"place(object=r1, region=in(left_bin))\"")
    out = []
    for t in texts:
        try:
            out.append(parse_symbol(t, world))
        except BadSymbol as exc:
            raise BadInput(f"{where}: {exc}") from None
    return frozenset(out)


def sentence(index: int, text: str, root: Iterable[Symbol | str], world: World | None = None) -> SentenceGroundings:
    """A root-only sentence grounding (hand-grounded tests and examples)."""
    syms = frozenset(s if isinstance(s, Symbol) else parse_symbol(s, world) for s in root)
    return SentenceGroundings(index, text, syms)
