"""``lang2ltl run`` end to end: text to groundings to a checked controller, run in the loop on the simulated Baxter.

One :class:`Episode` is one run: it grounds the monologue, compiles and
synthesizes, checks the controller, and drives the simulator with it
(:class:`lang2ltl.robot.ClosedLoop`), re-planning from the scene when the scene
departs from the controller's model. It then judges the run (CONTRACTS,
"Judging a run"): the sim's final state must equal the symbolic prediction for
the cubes that existed in the episode, and the sim's task checks (stacks aligned
within 1.5 cm) must pass. Everything it learns goes to an :class:`Observer` (the
command line prints it) and into the report (``docs/run.md``, "Report").

**Input clock.** Sentences arrive as speech would: sentence ``i`` (0-based) is
complete at ``(i + 1) * pace_ms`` after the start of input (CONTRACTS,
"Streaming measurements", 2 s by default). The clock is virtual and nobody
sleeps: computing (grounding, compiling, synthesizing, checking) advances it by
its measured wall time, and the robot advances it by the *simulated* time its
motions take; while the robot has nothing to do the clock jumps to the next
sentence (the sim idles that long, so arrivals keep their times). The scene is
built before input starts (the robot is switched on before anyone speaks), and
the episode's simulated clock starts with the first controller. Sentence
boundaries are those of the whole text, as pauses in speech would mark them.

* **Whole text** (default): the robot waits for the last sentence, then plans
  everything (:func:`lang2ltl.pipeline.plan_text`) and moves.
* **Streaming** (``stream=True``): each sentence is grounded when it arrives, in
  the context of the earlier ones (:class:`lang2ltl.infer.Monologue`), and the
  robot starts on what is specified so far. A later sentence that changes the
  task rebuilds the spec from the scene as it is (:mod:`lang2ltl.replan`: held
  cubes included, achieved goals kept, executed actions never undone) at the
  next controller step, and a new controller takes over. A sentence that makes
  the task so far contradictory stops the robot until a later sentence resolves
  it; if none does, the run is unrealizable (exit 3).

Exit codes are the CONTRACTS ones (:mod:`lang2ltl.errors`): 0 judged success; 2
bad input; 3 unrealizable (the sentences named); 4 execution failed (the action
or the final check, and the reason); 130 interrupted (the partial video and a
report that says so are kept).
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from . import interrupts
from .errors import (EXIT_BAD_INPUT, EXIT_EXECUTION_FAILED, EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_OK,
                     EXIT_UNREALIZABLE, BadInput, ExecutionFailed, Lang2LtlError, Unrealizable)
from .executor import run_symbolic
from .io import atomic_write_json, atomic_write_text
from .pipeline import DEFAULT_MAX_LOSSES, Outcome, phrase_index, solve_task
from .replan import GoalKey, Rebased, goal_holds, goal_key, rebase
from .report import sentence_in_words, spec_size
from .robot import ActionRecord, ClosedLoop, Diverged, SkillFailed
from .task import HandoverNeeded
from .world import TABLE, World, describe_support

logger = logging.getLogger(__name__)

#: Sentences arrive one every this many ms (CONTRACTS, "Streaming measurements").
DEFAULT_PACE_MS = 2000.0
#: The episode ends at this simulated time at the latest; later arrivals never happen [ms].
DEFAULT_MAX_SIM_MS = 600_000.0
#: Specs rebuilt from the scene (knocks, drops) before the run gives up.
DEFAULT_MAX_REPLANS = 4
REPORT_VERSION = 1


@dataclass(frozen=True)
class RunOptions:
    """Settings of one run.

    Attributes:
        stream: ground and execute sentence by sentence.
        pace_ms: time between sentences of the paced input [ms].
        max_losses: lost grasps per arm the controller must absorb.
        seed: simulator seed (IK restarts, OMPL).
        grasp_retries: skill-level retries of a failed grasp (0 allowed).
        video: a :class:`sim.video.VideoConfig`, or None for no video.
        faults: scripted faults (:mod:`sim.events`).
        max_sim_ms: longest episode in simulated time [ms].
        max_replans: specs rebuilt from the scene after divergences before giving up.
        weld_fallback: allow the simulator's weld grasp fallback.
    """

    stream: bool = False
    pace_ms: float = DEFAULT_PACE_MS
    max_losses: int = DEFAULT_MAX_LOSSES
    seed: int = 0
    grasp_retries: int = 1
    video: Any = None
    faults: tuple = ()
    max_sim_ms: float = DEFAULT_MAX_SIM_MS
    max_replans: int = DEFAULT_MAX_REPLANS
    weld_fallback: bool = False

    def to_json(self) -> dict[str, Any]:
        return {"stream": self.stream, "pace_ms": self.pace_ms, "max_losses": self.max_losses, "seed": self.seed,
                "grasp_retries": self.grasp_retries, "video": self.video.path if self.video else None,
                "faults": [f.to_json() if hasattr(f, "to_json") else f for f in self.faults],
                "max_sim_ms": self.max_sim_ms, "max_replans": self.max_replans,
                "weld_fallback": self.weld_fallback}


class Observer:
    """What an episode tells its audience as it happens (all no-ops here; the CLI prints)."""

    def world(self, world: World, source: str) -> None: ...
    def sentence(self, index: int, text: str, at_ms: float) -> None: ...
    def groundings(self, index: int, words: dict[str, Any]) -> None: ...
    def plan(self, outcome: Outcome, why: str) -> None: ...
    def note(self, text: str) -> None: ...
    def motion(self, at_ms: float, expected_actions: int) -> None: ...
    def action_started(self, record: ActionRecord) -> None: ...
    def action_finished(self, record: ActionRecord) -> None: ...
    def expected_actions(self, total: int) -> None: ...
    def finished(self, report: dict[str, Any]) -> None: ...


@dataclass
class RunResult:
    """The exit code, the one-line message for stderr (empty on success) and the report."""

    exit_code: int
    message: str
    report: dict[str, Any]
    run_dir: Path | None = None


@dataclass
class _Stream:
    """Streaming state: the monologue so far."""

    monologue: Any
    texts: list[str] = field(default_factory=list)
    problem: Exception | str | None = None   # why the robot is waiting: an error, or "unrealizable"


class Episode:
    """One ``lang2ltl run`` (see the module docstring)."""

    def __init__(self, world: World, text: str, options: RunOptions, observer: Observer | None = None,
                 run_dir: Path | None = None, world_source: str = "", grounder: Any = None, parser: Any = None,
                 spans: Sequence[tuple[int, int]] | None = None):
        self.world = world
        self.text = text
        self.options = options
        self.observer = observer or Observer()
        self.run_dir = run_dir
        self.world_source = world_source
        self.grounder = grounder
        self.parser = parser
        self.spans = list(spans) if spans is not None else None   # caller-given sentence boundaries
        self.sim: Any = None
        self.loop: ClosedLoop | None = None
        self.loops: list[ClosedLoop] = []
        self.records: list[ActionRecord] = []
        self.clock_ms = 0.0
        self.first_motion_ms: float | None = None
        self.episode_started = False
        self.achieved: set[GoalKey] = set()
        self.adjust: dict[str, str] = {}
        self.adjust_seen: dict[str, str] = {}
        self.replans: list[dict[str, Any]] = []
        self.task_full: Any = None
        self.whole: Outcome | None = None        # the whole text on the starting world: the prediction
        self.sentences: list[dict[str, Any]] = []
        self.groundings: list[dict[str, Any]] = []
        self.timings: dict[str, float] = {}
        self.controllers: list[dict[str, Any]] = []
        self._divergences = 0
        self._expected_rest = 0
        self.report: dict[str, Any] = {"version": REPORT_VERSION, "command": "lang2ltl run"}

    # ------------------------------------------------------------------ public
    def execute(self) -> RunResult:
        """Run the episode; never raises for user errors (they become the exit code and message)."""
        wall0 = time.perf_counter()
        code, message, status = EXIT_OK, "", "success"
        try:
            self.observer.world(self.world, self.world_source)
            sentences = self._segment()
            if self.options.stream:
                self._open_sim()
                self._run_streaming(sentences)
            else:
                self._run_whole_text(sentences)
            self._finish_robot()
            verdict = self._judge()
            if not verdict["ok"]:
                first = (verdict["mismatches"] + verdict["task_failures"])[0]
                raise ExecutionFailed(f"final check failed: {first}")
        except KeyboardInterrupt:
            interrupts.clear()  # handled here: the report and the partial video get written
            code, status = EXIT_INTERRUPTED, "interrupted"
            message = "interrupted; the partial video and a report saying so are kept"
            if self.sim is not None:
                self.sim.interrupted = True
        except Lang2LtlError as exc:
            code = int(getattr(exc, "exit_code", EXIT_BAD_INPUT))
            message = str(exc)
            status = {EXIT_BAD_INPUT: "bad_input", EXIT_UNREALIZABLE: "unrealizable",
                      EXIT_EXECUTION_FAILED: "execution_failed"}.get(code, "failed")
            if isinstance(exc, SkillFailed):
                self.report["failed_action"] = {"action": exc.action.to_json(), "failure": exc.failure,
                                                "detail": exc.detail}
            if isinstance(exc, Unrealizable):
                self.report["core"] = exc.core
        except Exception as exc:  # noqa: BLE001 - recorded in the report, then re-raised for the CLI
            code, status, message = EXIT_INTERNAL, "internal_error", f"{type(exc).__name__}: {exc}"
            self._close(wall0, code, status, message)
            raise
        self._close(wall0, code, status, message)
        return RunResult(code, message, self.report, self.run_dir)

    # ------------------------------------------------------------------ input
    def _segment(self) -> list[str]:
        from .parse import Parser
        from .pipeline import NothingToDo, check_english
        self.parser = self.parser or Parser()
        t = time.perf_counter()
        parse = self.parser.parse(self.text, self.spans)
        check_english(parse)
        self.timings["segment_ms"] = (time.perf_counter() - t) * 1000
        texts = [s.text for s in parse.sentences]
        if not texts:
            raise NothingToDo("the text has no sentences")
        self.sentences = [{"index": i, "text": s, "delivered_ms": self._due(i)} for i, s in enumerate(texts)]
        return texts

    def _due(self, i: int) -> float:
        return (i + 1) * self.options.pace_ms

    def _grounder(self):
        if self.grounder is None:
            from .default_model import default_grounder
            self.grounder = default_grounder()
        return self.grounder

    # ------------------------------------------------------------------ whole text
    def _run_whole_text(self, texts: Sequence[str]) -> None:
        from .pipeline import plan_text
        grounder = self._grounder()
        self.clock_ms = self._due(len(texts) - 1)  # the robot waits for the last sentence
        for i, s in enumerate(texts):
            self.observer.sentence(i, s, self._due(i))
        t = time.perf_counter()
        plan = plan_text(self.world, self.text, grounder, self.parser, max_losses=self.options.max_losses,
                         sentences=self.spans)
        plan_ms = (time.perf_counter() - t) * 1000
        self.clock_ms += plan_ms
        self.timings.update({k: round(v, 1) for k, v in plan.timings.items()})
        self.timings["plan_ms"] = plan_ms
        for i, sg in enumerate(plan.groundings.sentences):
            words = sentence_in_words(sg, self.world)
            self.groundings.append(words)
            self.observer.groundings(i, words)
            if i < len(self.sentences):
                self.sentences[i]["processed_ms"] = round(self.clock_ms, 1)
        out = plan.outcome
        self.whole = out
        self.task_full = out.task
        self._record_controller(out, "the whole text, on the starting world", canonical=True)
        self.observer.plan(out, "the whole text")
        if out.realizable is False:
            raise Unrealizable(f"unrealizable: {out.core_text}", [f"[s{i}]" for i in out.core])
        self._require_check(out)
        self._open_sim()
        self._start_loop(out, "the whole text")
        self._drive(lambda: None)

    # ------------------------------------------------------------------ streaming
    def _run_streaming(self, texts: Sequence[str]) -> None:
        from .infer import Monologue
        stream = _Stream(Monologue(self.world, self._grounder(), self.parser, compile_spec=False), list(texts))
        i = 0

        def take_input() -> float | None:
            nonlocal i
            while i < len(texts) and self._due(i) <= self.clock_ms + 1e-6:
                self._feed(stream, i)
                i += 1
            return self._due(i) if i < len(texts) else None

        self._drive(take_input)
        if stream.problem == "unrealizable":
            self._raise_conflict(stream)
        if isinstance(stream.problem, Exception):
            raise stream.problem
        self._predict_whole(stream)

    def _feed(self, stream: _Stream, i: int) -> None:
        from .task import build_task
        text = stream.texts[i]
        self.clock_ms = max(self.clock_ms, self._due(i))
        self.observer.sentence(i, text, self._due(i))
        mono = stream.monologue
        t = time.perf_counter()
        before = mono.context.instructions
        fed = mono.feed(text)
        ground_ms = (time.perf_counter() - t) * 1000
        words = sentence_in_words(fed.sentence, self.world)
        self.groundings.append(words)
        self.observer.groundings(i, words)
        self.sentences[i]["ground_ms"] = round(ground_ms, 1)
        if mono.context.instructions != before:
            phrases = phrase_index(mono.groundings())
            why = f"sentence {i + 1}"
            try:
                self.task_full = build_task(self.world, mono.context.instructions, phrases, dict(enumerate(mono.texts)))
            except (BadInput, HandoverNeeded) as exc:
                # The task so far cannot be done (a missing object, a handover); a later sentence may withdraw it.
                self._hold(stream, exc, f"after {why}: {exc}")
            else:
                outcome = self._rebased_outcome(why)
                if outcome.realizable is not False:
                    stream.problem = None
                    self._require_check(outcome)
                    self._start_loop(outcome, why)
                else:
                    from .pipeline import evaluate
                    so_far = evaluate(self.world, mono.roots, mono.texts, phrases,
                                      max_losses=self.options.max_losses, check=False, execute=False,
                                      find_core=False)
                    if so_far.realizable is not False:
                        raise ExecutionFailed(f"after {why}, the task cannot be carried out from the scene as it "
                                              "is now (executed actions are not undone)")
                    self._hold(stream, "unrealizable", "the sentences so far cannot all be done")
        self.clock_ms += (time.perf_counter() - t) * 1000
        self.sentences[i]["processed_ms"] = round(self.clock_ms, 1)

    def _hold(self, stream: _Stream, problem: Exception | str, words: str) -> None:
        """Stop the robot until a later sentence makes the task doable again; at the end, ``problem`` is the verdict."""
        stream.problem = problem
        if self.loop is not None:
            self.achieved |= achieved_keys(self.loop)
        self.loop = None
        self.observer.note(f"{words}; the robot waits for more input")

    def _raise_conflict(self, stream: _Stream) -> None:
        from .pipeline import evaluate
        mono = stream.monologue
        out = evaluate(self.world, mono.roots, mono.texts, phrase_index(mono.groundings()),
                       max_losses=self.options.max_losses, check=False, execute=False)
        raise Unrealizable(f"unrealizable: {out.core_text}", [f"[s{i}]" for i in out.core])

    def _predict_whole(self, stream: _Stream) -> None:
        """The whole text on the starting world: what the run is judged against."""
        from .pipeline import NothingToDo, evaluate
        mono = stream.monologue
        if not any(mono.roots):
            raise NothingToDo("nothing in the text could be understood as an instruction for the robot")
        t = time.perf_counter()
        out = evaluate(self.world, mono.roots, mono.texts, phrase_index(mono.groundings()),
                       max_losses=self.options.max_losses)
        self.timings["whole_text_plan_ms"] = (time.perf_counter() - t) * 1000
        self.whole = out
        self._record_controller(out, "the whole text, on the starting world (the prediction)", canonical=True)
        if out.realizable is False:
            raise Unrealizable(f"unrealizable: {out.core_text}", [f"[s{i}]" for i in out.core])

    # ------------------------------------------------------------------ plans and loops
    def _rebased_outcome(self, why: str) -> Outcome:
        """The whole task so far, on the scene as it is now."""
        if self.loop is not None:
            self.achieved |= achieved_keys(self.loop)
        scene = self.sim.export_world() if self.episode_started else self.world
        rebased = rebase(self.task_full, scene, self.achieved)
        self._track_adjustments(rebased)
        out = solve_task(rebased.task, max_losses=self.options.max_losses)
        kept = [f"{c} stays {describe_support(w, self.world)}: that goal was achieved before it was withdrawn (executed "
                "actions are not undone)" for c, w in rebased.frozen.items() if self.adjust_seen.get(c) != w]
        self.adjust_seen.update(rebased.frozen)
        for line in kept + rebased.dropped + [f"{c}: put back {describe_support(w, self.world)} (its instruction was "
                                              "withdrawn while it was held)" for c, w in rebased.put_down.items()]:
            self.observer.note(line)
        self._record_controller(out, why, canonical=False, rebased=rebased)
        self.observer.plan(out, why)
        return out

    def _track_adjustments(self, rebased: Rebased) -> None:
        for cube, support in rebased.frozen.items():
            self.adjust[cube] = support
        for cube, where in rebased.put_down.items():
            self.adjust[cube] = where
        for g in rebased.task.goals:
            if g.sentences and g.cube in self.adjust and g.cube not in rebased.frozen:
                self.adjust.pop(g.cube, None)

    def _require_check(self, out: Outcome) -> None:
        if out.check_ok is False:
            raise ExecutionFailed(f"the controller failed the independent check ({out.check_reason}); "
                                  "it is not run on the robot")

    def _start_loop(self, out: Outcome, why: str) -> None:
        assert out.compiled is not None and out.controller is not None
        first = self.loop.step_no + 1 if self.loop is not None else (self.loops[-1].step_no + 1 if self.loops else 0)
        loop = ClosedLoop(self.sim, out.compiled, out.controller, first_step=first, index=len(self.loops),
                          on_dispatch=self._on_dispatch, on_result=self._on_result)
        self.loop = loop
        self.loops.append(loop)
        self.episode_started = True
        try:
            loop.start()
        except Diverged as exc:
            raise ExecutionFailed(f"the new controller ({why}) does not fit the scene: {exc}") from None
        self._expected_rest = len(out.run.actions) if out.run is not None else 0
        self.observer.expected_actions(len(self.records) + self._expected_rest)

    def _replan(self, reason: Diverged) -> None:
        self._divergences += 1
        entry = {"at_step": self.loop.step_no if self.loop else None, "at_sim_ms": round(self.sim.time_ms, 1),
                 "reason": str(reason)}
        self.replans.append(entry)
        self.observer.note(f"re-planning from the scene: {reason}")
        if self._divergences > self.options.max_replans:
            raise ExecutionFailed(f"gave up after {self.options.max_replans} re-plans: {reason}")
        out = self._rebased_outcome(f"re-plan {self._divergences}: {reason.reason}")
        if out.realizable is False:
            raise ExecutionFailed(f"after {reason.reason}, the task cannot be carried out from the scene as it is "
                                  "now (the rebuilt spec is unrealizable)")
        self._require_check(out)
        entry["controller"] = len(self.loops)
        self._start_loop(out, "the re-plan")

    def _on_dispatch(self, rec: ActionRecord) -> None:
        if self.first_motion_ms is None:
            self.first_motion_ms = self.clock_ms
            self.observer.motion(self.clock_ms, len(self.records) + self._expected_rest)
        self.observer.action_started(rec)

    def _on_result(self, rec: ActionRecord) -> None:
        self.records.append(rec)
        self._expected_rest = max(0, self._expected_rest - 1)
        self.observer.action_finished(rec)

    # ------------------------------------------------------------------ the robot
    def _open_sim(self) -> None:
        import sim  # noqa: F401  (sets the GL backend default before MuJoCo loads)
        from sim.session import SimConfig, SimSession
        t = time.perf_counter()
        config = SimConfig(seed=self.options.seed, video=self.options.video, grasp_retries=self.options.grasp_retries,
                           weld_fallback=self.options.weld_fallback)
        self.sim = SimSession(self.world, config, self.options.faults)
        self.timings["sim_setup_ms"] = (time.perf_counter() - t) * 1000

    def _advance(self, ms: float) -> None:
        """Let ``ms`` of episode time pass with the arms still (arrivals and faults go on)."""
        if ms <= 0:
            return
        if self.episode_started:
            self.sim.idle(ms)
        self.clock_ms += ms

    def _drive(self, take_input) -> None:
        """Run the robot; ``take_input()`` feeds due sentences and returns when the next one is due (or None)."""
        while True:
            next_due = take_input()
            loop = self.loop
            if loop is not None and not loop.at_bound and self.sim.time_ms < self.options.max_sim_ms:
                arrival = loop.next_arrival_ms()
                if loop.unsensed() or not (loop.settled or (loop.waiting and arrival is not None)):
                    self._step(loop)
                    continue
                if arrival is not None and arrival <= self.options.max_sim_ms:
                    wait = arrival - self.sim.time_ms + 50.0
                    if next_due is not None:
                        wait = min(wait, next_due - self.clock_ms)
                    self._advance(max(wait, 0.0))
                    continue
            if next_due is None:
                return
            self._advance(next_due - self.clock_ms)

    def _step(self, loop: ClosedLoop) -> None:
        t = self.sim.time_ms
        losses = len(loop.losses_seen)
        try:
            rec = loop.step()
        except Diverged as exc:
            self.clock_ms += self.sim.time_ms - t
            self._replan(exc)
            return
        self.clock_ms += self.sim.time_ms - t
        for event in rec.events:
            if not event.startswith("grasp_lost"):
                self.observer.note(event)
        for loss in loop.losses_seen[losses:]:
            self.observer.note(f"grasp lost: the {loss['arm']} arm dropped {loss['object']} ({loss['detail']}); "
                               f"the controller sees lost_{loss['arm']} and picks it again")

    def _finish_robot(self) -> None:
        if self.loop is None:
            return
        self.report["stopped"] = ("goals" if self.loop.settled else "bound" if self.loop.at_bound
                                  else "time limit")

    # ------------------------------------------------------------------ judging
    def _judge(self) -> dict[str, Any]:
        assert self.whole is not None and self.whole.compiled is not None
        state = self.sim.state()
        model = self.whole.compiled.model
        arrived = 0
        for c in model.arrivals:
            if c not in state:
                break
            arrived += 1
        predicted = run_symbolic(self.whole.compiled, self.whole.controller, arrivals=arrived)
        expected = dict(predicted.final_state)
        for cube in state:  # an arriving cube no goal moves is not tracked by the spec: it stays where it arrives
            if cube not in expected and self.world.get(cube).arrives_at_ms is not None and cube not in model.arrivals:
                expected[cube] = TABLE
        for cube, support in self.adjust.items():
            expected[cube] = support
        expected = {c: s for c, s in expected.items() if c in state}
        mismatches = [f"{c}: predicted {describe_support(expected.get(c), self.world)}, "
                      f"the scene has {describe_support(s, self.world)}"
                      for c, s in sorted(state.items()) if expected.get(c) != s]
        task_failures = [p for p in self.sim.check_tasks(expected) if not any(p.startswith(f"{c}:") for c in state
                                                                              if expected.get(c) != state[c])]
        verdict = {"ok": not mismatches and not task_failures, "compared": sorted(expected),
                   "expected": expected, "mismatches": mismatches, "task_failures": task_failures,
                   "adjusted": dict(self.adjust)}
        self.report["prediction"] = {"actions": [a.to_json() for a in predicted.actions],
                                     "final_state": dict(predicted.final_state), "stopped": predicted.stopped,
                                     "arrivals_used": arrived}
        self.report["judgement"] = verdict
        return verdict

    # ------------------------------------------------------------------ outputs
    def _record_controller(self, out: Outcome, why: str, canonical: bool, rebased: Rebased | None = None) -> None:
        entry: dict[str, Any] = {"why": why, "realizable": out.realizable,
                                 "controller_states": getattr(out.controller, "num_states", None),
                                 "check": ({"ok": out.check_ok, "reason": out.check_reason}
                                           if out.check_ok is not None else None),
                                 "timings": {k: round(v, 1) for k, v in out.timings.items()}}
        if out.compiled is not None:
            entry["spec"] = spec_size(out.compiled.spec)
        if out.task is not None:
            entry["goals"] = [g.describe(out.task.world) for g in out.task.goals]
        if rebased is not None:
            entry["dropped"] = list(rebased.dropped)
            entry["kept_where_they_are"] = dict(rebased.frozen)
            entry["put_down"] = dict(rebased.put_down)
        if self.run_dir is not None and out.compiled is not None:
            if canonical:
                names = ("spec.structuredslugs", "controller.json", "controller.dot")
            else:
                k = len([c for c in self.controllers if not c.get("canonical")]) + 1
                (self.run_dir / "controllers").mkdir(exist_ok=True)
                names = (f"controllers/{k}.structuredslugs", f"controllers/{k}.controller.json", None)
            atomic_write_text(self.run_dir / names[0], out.spec_text)
            entry["files"] = {"spec": names[0]}
            if out.controller is not None and hasattr(out.controller, "to_json"):
                atomic_write_json(self.run_dir / names[1], out.controller.to_json(), indent=None)
                entry["files"]["controller"] = names[1]
                if names[2]:
                    atomic_write_text(self.run_dir / names[2], out.controller.to_dot())
                    entry["files"]["dot"] = names[2]
        entry["canonical"] = canonical
        self.controllers.append(entry)

    def _close(self, wall0: float, code: int, status: str, message: str) -> None:
        sim_report = None
        if self.sim is not None:
            try:
                sim_report = self.sim.report()
            finally:
                self.sim.close()
        extra = self.report
        rep: dict[str, Any] = {
            "version": REPORT_VERSION, "command": "lang2ltl run", "status": status, "exit_code": code,
            "ok": code == EXIT_OK, "message": message, "interrupted": code == EXIT_INTERRUPTED,
            "mode": "stream" if self.options.stream else "whole_text",
            "world_source": self.world_source, "world": self.world.to_json(), "options": self.options.to_json(),
            "text": self.text, "sentences": self.sentences, "groundings": self.groundings,
            "input": self._input_timing(), "controllers": self.controllers,
            "prediction": extra.get("prediction"),
            "actions": [r.to_json() for r in self.records],
            "losses": [x for lp in self.loops for x in lp.losses_seen],
            "replans": self.replans,
            "final_state": None, "not_arrived": [],
            "judgement": extra.get("judgement"), "stopped": extra.get("stopped"),
            "failed_action": extra.get("failed_action"), "core": extra.get("core", []),
        }
        if sim_report is not None:
            present = sim_report["final_state"]
            rep["final_state"] = {c.id: present.get(c.id, "lost") for c in self.world.cubes}
            rep["not_arrived"] = list(sim_report["not_arrived"])
        if self.options.video is not None and sim_report is not None:
            recorder = getattr(self.sim, "video", None)
            rep["video"] = {"path": self.options.video.path,
                            "frames": recorder.frames if recorder is not None else 0,
                            "render_every": self.options.video.render_every, "fps": self.options.video.fps}
        self.timings["wall_ms"] = (time.perf_counter() - wall0) * 1000
        rep["timings"] = {k: round(v, 1) for k, v in self.timings.items()}
        rep["controller_steps"] = [s.to_json() for lp in self.loops for s in lp.steps]
        if sim_report is not None:
            rep["sim"] = {k: sim_report[k] for k in ("events", "arrivals", "faults", "holding", "positions",
                                                     "weld_fallback_uses", "grasp_retries", "timings", "config")}
        self.report = rep
        if self.run_dir is not None:
            atomic_write_json(self.run_dir / "report.json", rep)
        self.observer.finished(rep)

    def _input_timing(self) -> dict[str, Any]:
        n = len(self.sentences)
        out: dict[str, Any] = {"pace_ms": self.options.pace_ms, "sentences": n,
                               "input_ms": self._due(n - 1) if n else 0.0,
                               "first_motion_ms": None if self.first_motion_ms is None else round(self.first_motion_ms, 1)}
        if self.options.stream:
            whole = self.timings.get("whole_text_plan_ms")
            ground = sum(s.get("ground_ms", 0.0) for s in self.sentences)
            out["streaming_first_motion_ms"] = out["first_motion_ms"]
            # Waiting for the whole text: all input, then grounding every sentence and planning the whole task.
            out["whole_text_first_motion_ms"] = (round(self._due(n - 1) + ground + whole, 1)
                                                 if n and whole is not None else None)
        else:
            out["whole_text_first_motion_ms"] = out["first_motion_ms"]
        return out


def achieved_keys(loop: ClosedLoop) -> set[GoalKey]:
    """Goals of ``loop``'s task achieved so far: remembered by the controller, or holding now."""
    state = loop.believed_state()
    memory = dict(loop.model.memory)
    out: set[GoalKey] = set()
    for g in loop.compiled.task.goals:
        if g.id in memory:
            if loop.goal_met(g.id):
                out.add(goal_key(g))
        elif goal_holds(g, state):
            out.add(goal_key(g))
    return out


# --------------------------------------------------------------------------- run directories
def fresh_run_dir(path: str | Path | None, label: str, root: str | Path = "runs") -> Path:
    """A new, empty run directory: ``path`` (or ``root/<timestamp>-<label>``), with ``-2``, ``-3``... when taken."""
    base = Path(path) if path else Path(root) / f"{time.strftime('%Y%m%d-%H%M%S')}-{label}"
    candidate = base
    k = 1
    while True:
        try:
            candidate.mkdir(parents=True, exist_ok=False)
            return candidate
        except FileExistsError:
            if candidate.is_dir() and not any(candidate.iterdir()):
                return candidate
            k += 1
            candidate = base.with_name(f"{base.name}-{k}")
        except OSError as exc:
            raise BadInput(f"{candidate}: cannot create the run directory: {exc.strerror}") from None
