"""The corpus format: entries, their phrase annotations, and the bracket authoring notation.

Stored form: JSON Lines under ``corpora/`` (one entry per line, see
``corpora/README.md``). Each entry holds its world (by reference to
``corpora/worlds/<id>.json`` or inline), the monologue text, the corpus's
sentence segmentation, every annotated phrase as a character span ``[start,
end)`` into the text with its true groundings (symbol strings of
:mod:`lang2ltl.symbols`), and the expected outcome.

Authoring form: the bracket notation below, converted to the stored form by
:func:`from_bracket` (``lang2ltl corpus add``), so authors never count
characters::

    id: sort-017
    task: sorting
    world: sort-05
    source: hand
    > [VP pick(object=b1,arm=right) Pick up [NP b1 the blue cube] [PP arm(right) with [NP arm(right) your right hand]].]
    > [VP place(object=b1,region=in(right_bin)) Drop [NP b1 it] [PP in(right_bin) in [NP right_bin the right bin]].]
    expect: final_state b1=right_bin

Each ``>`` line is one sentence; the monologue text is the sentences joined by
single spaces. ``[TYPE SYMBOLS words...]`` opens a phrase: SYMBOLS is ``-``
(no grounding) or symbols joined by ``|``, written without spaces. The outer
bracket of a line is the sentence root. ``expect:`` is ``final_state`` with
``cube=support`` pairs (unlisted cubes keep their start), ``unrealizable`` with
sentence indices, or ``missing_object`` with the phrase.
"""
from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator

from lang2ltl.errors import BadInput
from lang2ltl.world import World, load_world, parse_world

CORPUS_DIR = Path(__file__).resolve().parent
WORLDS_DIR = CORPUS_DIR / "worlds"
SPLITS_DIR = CORPUS_DIR / "splits"
TASKS = ("sorting", "stacking")
SOURCES = ("hand", "template")
PHRASE_TYPES = ("S", "VP", "NP", "PP", "ADVP", "ADJP", "NEG", "SBAR", "INTJ", "PRT")


class CorpusFormatError(BadInput):
    """An entry that breaks the corpus format (names the file, line and entry id)."""


@dataclass(frozen=True)
class PhraseAnnotation:
    span: tuple[int, int]
    type: str
    symbols: tuple[str, ...]

    def to_json(self) -> dict[str, Any]:
        return {"span": list(self.span), "type": self.type, "symbols": list(self.symbols)}


@dataclass(frozen=True)
class SentenceAnnotation:
    span: tuple[int, int]
    phrases: tuple[PhraseAnnotation, ...]

    @property
    def root(self) -> PhraseAnnotation:
        """The phrase spanning the whole sentence (the first one by convention)."""
        for p in self.phrases:
            if p.span == self.span:
                return p
        return self.phrases[0]

    def to_json(self) -> dict[str, Any]:
        return {"span": list(self.span), "phrases": [p.to_json() for p in self.phrases]}


@dataclass(frozen=True)
class Expected:
    """One of: a final state, unrealizable with conflicting sentence indices, or a missing object."""

    final_state: dict[str, str] | None = None
    unrealizable: tuple[int, ...] | None = None
    missing_object: str | None = None

    @property
    def kind(self) -> str:
        if self.final_state is not None:
            return "final_state"
        if self.unrealizable is not None:
            return "unrealizable"
        return "missing_object"

    def to_json(self) -> dict[str, Any]:
        if self.final_state is not None:
            return {"final_state": dict(sorted(self.final_state.items()))}
        if self.unrealizable is not None:
            return {"unrealizable": list(self.unrealizable)}
        return {"missing_object": self.missing_object}


@dataclass(frozen=True)
class Entry:
    """One monologue of the corpus."""

    id: str
    task: str
    source: str
    world_ref: str | dict
    text: str
    sentences: tuple[SentenceAnnotation, ...]
    expected: Expected
    file: str = field(default="", compare=False)
    line: int = field(default=0, compare=False)

    @property
    def where(self) -> str:
        return f"{self.file}:{self.line}: {self.id}" if self.file else self.id

    def world(self) -> World:
        return resolve_world(self.world_ref, self.where)

    @property
    def world_id(self) -> str:
        if isinstance(self.world_ref, str):
            return self.world_ref
        return str(self.world_ref.get("id", self.id))

    def sentence_text(self, i: int) -> str:
        s, e = self.sentences[i].span
        return self.text[s:e]

    def phrase_text(self, p: PhraseAnnotation) -> str:
        return self.text[p.span[0]:p.span[1]]

    def to_json(self) -> dict[str, Any]:
        return {"id": self.id, "task": self.task, "source": self.source, "world": self.world_ref,
                "text": self.text, "sentences": [s.to_json() for s in self.sentences],
                "expected": self.expected.to_json()}


_WORLD_CACHE: dict[str, World] = {}


def resolve_world(ref: str | dict, where: str = "") -> World:
    if isinstance(ref, dict):
        return parse_world(ref, where or "<inline world>")
    if ref not in _WORLD_CACHE:
        path = WORLDS_DIR / f"{ref}.json"
        if not path.exists():
            raise CorpusFormatError(f"{where}: world '{ref}' not found in {WORLDS_DIR}")
        _WORLD_CACHE[ref] = load_world(path)
    return _WORLD_CACHE[ref]


# --------------------------------------------------------------------------- stored form
def _req(d: dict, key: str, types, where: str):
    if key not in d:
        raise CorpusFormatError(f"{where}: missing '{key}'")
    if not isinstance(d[key], types):
        raise CorpusFormatError(f"{where}: '{key}' has the wrong type")
    return d[key]


def _span(v: Any, where: str) -> tuple[int, int]:
    if not (isinstance(v, list) and len(v) == 2 and all(isinstance(x, int) and not isinstance(x, bool) for x in v)):
        raise CorpusFormatError(f"{where}: a span is [start, end) in characters")
    return (v[0], v[1])


def entry_from_json(d: Any, file: str = "", line: int = 0) -> Entry:
    where = f"{file}:{line}" if file else "<entry>"
    if not isinstance(d, dict):
        raise CorpusFormatError(f"{where}: an entry is a JSON object")
    eid = _req(d, "id", str, where)
    where = f"{where}: {eid}"
    task = _req(d, "task", str, where)
    if task not in TASKS:
        raise CorpusFormatError(f"{where}: task must be one of {', '.join(TASKS)}")
    source = _req(d, "source", str, where)
    if source not in SOURCES:
        raise CorpusFormatError(f"{where}: source must be one of {', '.join(SOURCES)}")
    world = _req(d, "world", (str, dict), where)
    text = _req(d, "text", str, where)
    sentences = []
    for i, s in enumerate(_req(d, "sentences", list, where)):
        sw = f"{where}: sentence {i}"
        if not isinstance(s, dict):
            raise CorpusFormatError(f"{sw}: each sentence is a JSON object")
        phrases = []
        for j, p in enumerate(_req(s, "phrases", list, sw)):
            pw = f"{sw} phrase {j}"
            if not isinstance(p, dict):
                raise CorpusFormatError(f"{pw}: each phrase is a JSON object")
            syms = _req(p, "symbols", list, pw)
            if not all(isinstance(x, str) for x in syms):
                raise CorpusFormatError(f"{pw}: symbols are strings")
            phrases.append(PhraseAnnotation(_span(p.get("span"), pw), str(p.get("type", "")), tuple(syms)))
        sentences.append(SentenceAnnotation(_span(s.get("span"), sw), tuple(phrases)))
    exp = _req(d, "expected", dict, where)
    if "final_state" in exp and isinstance(exp["final_state"], dict):
        expected = Expected(final_state={str(k): str(v) for k, v in exp["final_state"].items()})
    elif "unrealizable" in exp and isinstance(exp["unrealizable"], list):
        expected = Expected(unrealizable=tuple(int(x) for x in exp["unrealizable"]))
    elif "missing_object" in exp and isinstance(exp["missing_object"], str):
        expected = Expected(missing_object=exp["missing_object"])
    else:
        raise CorpusFormatError(f"{where}: 'expected' needs final_state, unrealizable or missing_object")
    return Entry(eid, task, source, world, text, tuple(sentences), expected, file, line)


def read_jsonl(path: str | Path) -> list[Entry]:
    path = Path(path)
    out = []
    with open(path, encoding="utf-8") as fh:
        for n, line in enumerate(fh, 1):
            if not line.strip():
                continue
            try:
                data = json.loads(line)
            except json.JSONDecodeError as exc:
                raise CorpusFormatError(f"{path}:{n}: malformed JSON: {exc.msg}") from None
            out.append(entry_from_json(data, str(path), n))
    return out


def corpus_files(paths: Iterable[str | Path] | None = None) -> list[Path]:
    """The JSONL files under the given paths (default: the shipped corpus)."""
    roots = [Path(p) for p in (paths or [CORPUS_DIR])]
    files: list[Path] = []
    for r in roots:
        if r.is_dir():
            files += sorted(p for p in r.glob("*.jsonl"))
        elif r.exists():
            files.append(r)
        else:
            raise CorpusFormatError(f"{r}: no such corpus file or directory")
    return files


def load_corpus(paths: Iterable[str | Path] | None = None) -> list[Entry]:
    entries: list[Entry] = []
    for f in corpus_files(paths):
        entries += read_jsonl(f)
    return entries


def write_jsonl(path: str | Path, entries: Iterable[Entry]) -> None:
    from lang2ltl.io import atomic_write_text
    atomic_write_text(path, "".join(json.dumps(e.to_json(), ensure_ascii=False) + "\n" for e in entries))


# --------------------------------------------------------------------------- bracket notation
_OPEN = re.compile(r"\[([A-Z]+) (\S+) ?")


def parse_bracket_sentence(line: str, offset: int, where: str) -> tuple[str, SentenceAnnotation]:
    """One ``>`` line: returns its plain text and its annotation (spans shifted by ``offset``)."""
    text: list[str] = []
    stack: list[tuple[str, tuple[str, ...], int]] = []
    phrases: list[PhraseAnnotation] = []
    i = 0
    pos = 0
    while i < len(line):
        ch = line[i]
        if ch == "[":
            m = _OPEN.match(line, i)
            if not m:
                raise CorpusFormatError(f"{where}: expected '[TYPE SYMBOLS ' at column {i + 1}")
            ptype, syms = m.group(1), m.group(2)
            if ptype not in PHRASE_TYPES:
                raise CorpusFormatError(f"{where}: unknown phrase type '{ptype}' (use {', '.join(PHRASE_TYPES)})")
            symbols = () if syms == "-" else tuple(syms.split("|"))
            stack.append((ptype, symbols, pos))
            i = m.end()
            continue
        if ch == "]":
            if not stack:
                raise CorpusFormatError(f"{where}: unmatched ']' at column {i + 1}")
            ptype, symbols, start = stack.pop()
            s, e = start, pos
            joined = "".join(text)
            while s < e and joined[s].isspace():
                s += 1
            while e > s and joined[e - 1].isspace():
                e -= 1
            if e <= s:
                raise CorpusFormatError(f"{where}: empty phrase [{ptype} ...]")
            phrases.append(PhraseAnnotation((offset + s, offset + e), ptype, symbols))
            i += 1
            continue
        text.append(ch)
        pos += 1
        i += 1
    if stack:
        raise CorpusFormatError(f"{where}: {len(stack)} unclosed '['")
    plain = "".join(text)
    stripped = plain.strip()
    lead = len(plain) - len(plain.lstrip())
    if lead:
        phrases = [PhraseAnnotation((p.span[0] - lead, p.span[1] - lead), p.type, p.symbols) for p in phrases]
    span = (offset, offset + len(stripped))
    phrases.sort(key=lambda p: (p.span[0], -p.span[1]))
    return stripped, SentenceAnnotation(span, tuple(phrases))


def _expected(value: str, world: World, where: str) -> Expected:
    kind, _, rest = value.strip().partition(" ")
    if kind == "final_state":
        state = world.initial_state()
        for arrived in world.arriving_cubes:
            state[arrived.id] = "table"
        for pair in rest.split():
            if "=" not in pair:
                raise CorpusFormatError(f"{where}: final_state takes cube=support pairs, not '{pair}'")
            k, v = pair.split("=", 1)
            state[k] = v
        return Expected(final_state=state)
    if kind == "unrealizable":
        try:
            return Expected(unrealizable=tuple(int(x) for x in rest.split()))
        except ValueError:
            raise CorpusFormatError(f"{where}: unrealizable takes sentence indices") from None
    if kind == "missing_object":
        return Expected(missing_object=rest.strip())
    raise CorpusFormatError(f"{where}: expect is final_state, unrealizable or missing_object")


def from_bracket(text: str, file: str = "<bracket>") -> list[Entry]:
    """Convert authoring blocks (separated by blank lines) into entries."""
    entries = []
    for block, first_line in _blocks(text):
        where = f"{file}:{first_line}"
        fields: dict[str, str] = {}
        lines: list[tuple[int, str]] = []
        for n, raw in block:
            if raw.startswith(">"):
                lines.append((n, raw[1:].strip()))
            elif ":" in raw and not raw.startswith("#"):
                k, _, v = raw.partition(":")
                fields[k.strip()] = v.strip()
        for key in ("id", "task", "world", "expect"):
            if key not in fields:
                raise CorpusFormatError(f"{where}: block needs '{key}:'")
        where = f"{file}:{first_line}: {fields['id']}"
        world = resolve_world(fields["world"], where)
        texts, sents = [], []
        offset = 0
        for n, line in lines:
            plain, ann = parse_bracket_sentence(line, offset, f"{file}:{n}")
            texts.append(plain)
            sents.append(ann)
            offset += len(plain) + 1
        if not sents:
            raise CorpusFormatError(f"{where}: no '>' sentence lines")
        entries.append(Entry(fields["id"], fields["task"], fields.get("source", "hand"), fields["world"],
                             " ".join(texts), tuple(sents), _expected(fields["expect"], world, where),
                             file, first_line))
    return entries


def _blocks(text: str) -> Iterator[tuple[list[tuple[int, str]], int]]:
    block: list[tuple[int, str]] = []
    for n, line in enumerate(text.splitlines(), 1):
        if line.strip() == "":
            if block:
                yield block, block[0][0]
                block = []
            continue
        if line.lstrip().startswith("#"):
            continue
        block.append((n, line.rstrip()))
    if block:
        yield block, block[0][0]


def to_bracket(entry: Entry) -> str:
    """The authoring form of an entry (for review and correction)."""
    lines = [f"id: {entry.id}", f"task: {entry.task}",
             f"world: {entry.world_ref if isinstance(entry.world_ref, str) else entry.world_id}",
             f"source: {entry.source}"]
    for s in entry.sentences:
        events: list[tuple[int, int, str]] = []
        for k, p in enumerate(s.phrases):
            syms = "|".join(x.replace(" ", "") for x in p.symbols) or "-"
            events.append((p.span[0], 0 - (p.span[1] - p.span[0]), f"[{p.type} {syms} "))
            events.append((p.span[1], 1, "]"))
        out, pos = [], s.span[0]
        for at, order, tok in sorted(events, key=lambda e: (e[0], 0 if e[2] == "]" else 1, e[1])):
            out.append(entry.text[pos:at])
            out.append(tok)
            pos = at
        out.append(entry.text[pos:s.span[1]])
        lines.append("> " + "".join(out))
    e = entry.expected
    if e.final_state is not None:
        w = entry.world()
        start = w.initial_state()
        moved = {k: v for k, v in e.final_state.items() if start.get(k) != v}
        lines.append("expect: final_state " + " ".join(f"{k}={v}" for k, v in sorted(moved.items())))
    elif e.unrealizable is not None:
        lines.append("expect: unrealizable " + " ".join(str(i) for i in e.unrealizable))
    else:
        lines.append(f"expect: missing_object {e.missing_object}")
    return "\n".join(lines)
