"""The semantic half of the pipeline: root groundings -> task -> spec -> controller -> check -> symbolic run.

Used by ``lang2ltl compile`` (hand-written groundings), ``lang2ltl plan`` (the
grounder's groundings), corpus validation, and ``lang2ltl run`` (which then
executes the controller on the simulated robot). Each stage's output is a
typed value; :class:`Outcome` collects them with their timings.

When the spec is unrealizable, the conflicting *sentences* are found by
delta debugging over sentences: drop a sentence's instructions, recompile,
resynthesize. The result is a minimal set of sentences that cannot all hold,
named in plain words.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field, replace
from typing import Any, Sequence

from ltl.check import check_controller
from ltl.synthesis import synthesize

from .compiler import CompiledTask, compile_task
from .discourse import Context, Instruction, run as run_discourse
from .errors import BadInput, Unrealizable
from .executor import SymbolicRun, run_symbolic
from .groundings import Groundings
from .symbols import Symbol
from .task import Task, build_task
from .world import World

logger = logging.getLogger(__name__)

#: Lost grasps per arm the controller must recover from (the environment may cause up to this many).
DEFAULT_MAX_LOSSES = 1
#: Above this many reachable states a controller stays symbolic (never for the robot: see README).
EXPLICIT_LIMIT = 200_000


@dataclass
class Outcome:
    """Everything the semantic pipeline produced for one monologue."""

    world: World
    instructions: tuple[Instruction, ...]
    task: Task | None = None
    compiled: CompiledTask | None = None
    realizable: bool | None = None
    controller: Any = None
    check_ok: bool | None = None
    check_reason: str = ""
    run: SymbolicRun | None = None
    core: list[int] = field(default_factory=list)          # conflicting sentence indices
    core_text: str = ""
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def spec_text(self) -> str:
        return self.compiled.spec_text() if self.compiled else ""

    def to_json(self, sentences: Sequence[str] | None = None) -> dict[str, Any]:
        out: dict[str, Any] = {
            "spec": self.spec_text,
            "realizable": self.realizable,
            "core": [f"[s{i}]" for i in self.core],
            "core_sentences": [{"index": i, "text": (sentences[i] if sentences else "")} for i in self.core],
            "actions": [a.to_json() for a in self.run.actions] if self.run else [],
            "final_state": dict(self.run.final_state) if self.run else None,
            "check": {"ok": self.check_ok, "reason": self.check_reason} if self.check_ok is not None else None,
            "controller_states": getattr(self.controller, "num_states", None),
            "notes": list(self.task.notes) if self.task else [],
            "timings": {k: round(v, 3) for k, v in self.timings.items()},
        }
        if self.run:
            out["steps"] = self.run.steps
            out["stopped"] = self.run.stopped
        return out


def instructions_of(roots: Sequence[frozenset[Symbol]], texts: Sequence[str]) -> tuple[Instruction, ...]:
    """The active instructions after applying the discourse function G to every sentence."""
    return run_discourse(roots, texts)[-1].instructions


def unresolved_notes(ctx: Context, texts: Sequence[str]) -> list[str]:
    """A line per correction or cancellation that found nothing to act on, so the speaker sees
    that "I meant on the blue one" changed nothing rather than guessing what it did."""
    return [f"[s{i}] ignored: \"{texts[i] if i < len(texts) else ''}\" corrects or cancels nothing said before it"
            for i in ctx.unresolved]


def phrase_index(groundings: Groundings) -> dict[Symbol, str]:
    """Symbol -> the text of the smallest phrase grounded to it (for messages about missing objects)."""
    out: dict[Symbol, str] = {}
    for s in groundings.sentences:
        for p in sorted(s.phrases, key=lambda p: p.span[1] - p.span[0]):
            for sym in p.symbols:
                out.setdefault(sym, p.text)
    return out


def _timed(timings: dict[str, float], key: str, t0: float) -> float:
    now = time.perf_counter()
    timings[key] = timings.get(key, 0.0) + (now - t0) * 1000
    return now


def evaluate(world: World, roots: Sequence[frozenset[Symbol]], texts: Sequence[str],
             phrases: dict[Symbol, str] | None = None, *, max_losses: int = DEFAULT_MAX_LOSSES,
             check: bool = True, execute: bool = True, find_core: bool = True) -> Outcome:
    """Compile, synthesize, check and symbolically execute one monologue's root groundings.

    Raises the named bad-input errors (missing objects, impossible instructions)
    and :class:`~lang2ltl.task.HandoverNeeded`; an unrealizable spec is reported
    in the outcome (``realizable=False`` with the conflicting sentences).
    """
    t = time.perf_counter()
    final = run_discourse(roots, texts)[-1]
    instructions = final.instructions
    task = build_task(world, instructions, phrases, dict(enumerate(texts)))
    if final.unresolved:
        task = replace(task, notes=task.notes + tuple(unresolved_notes(final, texts)))
    compile_ms = (time.perf_counter() - t) * 1000
    out = solve_task(task, max_losses=max_losses, check=check, execute=execute, instructions=instructions)
    out.timings["compile_ms"] = out.timings.get("compile_ms", 0.0) + compile_ms
    if out.realizable is False and find_core:
        t = time.perf_counter()
        out.core = sentence_core(world, roots, texts, phrases, max_losses)
        _timed(out.timings, "core_ms", t)
        out.core_text = describe_core(out.core, texts)
    return out


def solve_task(task: Task, *, max_losses: int = DEFAULT_MAX_LOSSES, check: bool = True, execute: bool = True,
               instructions: Sequence[Instruction] = ()) -> Outcome:
    """Compile, synthesize, check and symbolically run an already resolved task.

    ``lang2ltl run`` uses this for specs rebuilt from the current scene
    (:mod:`lang2ltl.replan`). An unrealizable spec is reported in the outcome
    (``realizable=False``), without a sentence core.
    """
    timings: dict[str, float] = {}
    t = time.perf_counter()
    compiled = compile_task(task, max_losses)
    t = _timed(timings, "compile_ms", t)
    out = Outcome(task.world, tuple(instructions), task, compiled, timings=timings)
    result = synthesize(compiled.spec, explicit_limit=EXPLICIT_LIMIT, want_core=False)
    t = _timed(timings, "synth_ms", t)
    out.realizable = bool(result.realizable)
    if not result.realizable:
        return out
    out.controller = result.controller
    if check:
        verdict = check_controller(compiled.spec, result.controller)
        out.check_ok, out.check_reason = bool(verdict.ok), verdict.reason
        t = _timed(timings, "check_ms", t)
    if execute:
        out.run = run_symbolic(compiled, result.controller)
        _timed(timings, "execute_ms", t)
    return out


def _realizable(world: World, roots: Sequence[frozenset[Symbol]], texts: Sequence[str], keep: Sequence[int],
                phrases: dict[Symbol, str] | None, max_losses: int) -> bool:
    kept_roots = [roots[i] if i in keep else frozenset() for i in range(len(roots))]
    task = build_task(world, instructions_of(kept_roots, texts), phrases, dict(enumerate(texts)))
    spec = compile_task(task, max_losses).spec
    return bool(synthesize(spec, want_strategy=False, want_core=False).realizable)


def sentence_core(world: World, roots: Sequence[frozenset[Symbol]], texts: Sequence[str],
                  phrases: dict[Symbol, str] | None = None, max_losses: int = DEFAULT_MAX_LOSSES) -> list[int]:
    """A minimal set of sentences whose instructions cannot all be carried out (delta debugging).

    Sentences without instructions are never in the core. Discourse is kept
    intact: a dropped sentence leaves an empty root, so cancellations and
    corrections still apply to the sentences they refer to.
    """
    candidates = [i for i, r in enumerate(roots) if r]
    core = list(candidates)
    # Shrink: try dropping chunks, then single sentences (ddmin), keeping the set unrealizable.
    n = 2
    while len(core) >= 2:
        chunk = max(1, len(core) // n)
        reduced = False
        for start in range(0, len(core), chunk):
            trial = core[:start] + core[start + chunk:]
            if trial and not _realizable(world, roots, texts, trial, phrases, max_losses):
                core = trial
                n = max(n - 1, 2)
                reduced = True
                break
        if not reduced:
            if chunk == 1:
                break
            n = min(len(core), n * 2)
    return core


def describe_core(core: Sequence[int], texts: Sequence[str]) -> str:
    """Plain words: 'sentence 1 ("put it in the left bin") and sentence 2 (...) cannot both be done'."""
    parts = [f'sentence {i + 1} ("{texts[i].strip()}")' for i in core]
    if len(parts) == 1:
        return f"{parts[0]} cannot be carried out in this world"
    both = "both" if len(parts) == 2 else "all"
    return f"{', '.join(parts[:-1])} and {parts[-1]} cannot {both} be done"


def raise_if_unrealizable(outcome: Outcome) -> None:
    if outcome.realizable is False:
        raise Unrealizable(outcome.core_text or "the instructions cannot be carried out",
                           [f"[s{i}]" for i in outcome.core])


# --------------------------------------------------------------------------- from text
class NothingToDo(BadInput):
    """A text in which no sentence grounds to an instruction."""


@dataclass
class Plan:
    """What ``lang2ltl plan`` computes: the parse, the groundings, and the semantic outcome."""

    parse: Any
    groundings: Groundings
    results: list
    outcome: Outcome
    timings: dict[str, float]

    @property
    def sentences(self) -> list[str]:
        return [s.text for s in self.parse.sentences]


def check_english(parse) -> None:
    """Reject text that is not English: too few of its words are English words WordNet or spaCy know,
    or, in five words or more, neither an English function word ("the", "in", "it", ...) nor 80 % known words."""
    from .lexicon import load_lexicon
    from .parse import load_pipeline
    lex = load_lexicon()
    stop = load_pipeline().Defaults.stop_words
    words = [t.lower for s in parse.sentences for t in s.tokens if t.text.isalpha()]
    if not words:
        raise NothingToDo("the text has no words")
    known = sum(1 for w in words if w in stop or (lex.wordnet is not None and lex.wordnet.synsets(w))
                or (lex.wordnet is None))
    function_words = sum(1 for w in words if w in stop)
    if (len(words) >= 3 and known / len(words) < 0.5) or (len(words) >= 5 and function_words == 0
                                                          and known / len(words) < 0.8):
        raise NothingToDo(f"the text does not look like English ({known} of {len(words)} words are English "
                          "words); lang2ltl understands English instructions")


def plan_text(world: World, text: str, grounder=None, parser=None, *, max_losses: int = DEFAULT_MAX_LOSSES,
              sentences=None, execute: bool = True) -> Plan:
    """Parse, ground (HMDCG), compile, synthesize, check and run one monologue symbolically."""
    from .default_model import default_grounder
    from .parse import Parser
    parser = parser or Parser()
    grounder = grounder or default_grounder()
    t0 = time.perf_counter()
    parse = parser.parse(text, sentences)
    t1 = time.perf_counter()
    check_english(parse)
    groundings, results = grounder.ground(parse, world)
    t2 = time.perf_counter()
    roots = [r.root for r in results]
    if not any(r for r in roots):
        raise NothingToDo("nothing in the text could be understood as an instruction for the robot")
    texts = [s.text for s in parse.sentences]
    outcome = evaluate(world, roots, texts, phrase_index(groundings), max_losses=max_losses, execute=execute)
    timings = {"parse_ms": (t1 - t0) * 1000, "ground_ms": (t2 - t1) * 1000, **outcome.timings}
    return Plan(parse, groundings, results, outcome, timings)
