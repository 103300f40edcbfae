"""The closed loop: a synthesized controller drives the simulated Baxter, one controller step at a time.

The simulator takes the place of the symbolic environment of :mod:`lang2ltl.executor`,
with the same reading of the controller's variables (the tables of
:class:`~lang2ltl.compiler.RobotModel`):

**Outputs to skills.** An arm whose ``act_<arm>`` holds a request the simulator has
not carried out yet gets that request as an ACTIONS entry: ``pick`` of the cube, or
for a place value the cube the model says the arm holds, ``place_in`` a bin,
``place_on`` a cube, or ``place_on_table`` (the simulator picks the spot by the
contracts' rule, :func:`sim.layout.default_table_position`, from the cubes where they
are now). The requests of one controller step are run together by
:meth:`sim.session.SimSession.execute_step` (both arms at once when the sim allows,
left arm first otherwise), so every request completes, or fails, within its step.

**Simulator to inputs**, at the next controller step:

* ``done_<arm>``: the arm's skill succeeded; it stays true while the controller
  keeps that request, as the action model requires;
* ``lost_<arm>``: a place skill ended in ``grasp_lost`` (a slip, or a forced
  release), while the spec still allows a loss (``losses_<arm> < max_losses``);
  the model puts the cube on the table and ends the request, and the controller's
  next moves pick it again;
* ``arrived``: one more of the declared arriving cubes (in their declared order),
  at most one per step, while fewer have been sensed than have arrived in the sim.

**What the spec does not model.** A skill failure such as ``planning_failed`` or
``unreachable`` raises :class:`SkillFailed` (exit 4, naming the action and the
reason). A ``grasp_lost`` during a pick's lift leaves the request pending and the
pick is run again (the environment has simply not completed it yet), a bounded
number of times. After every step the symbolic state the controller believes is
compared with the state read from physics (cubes that arrived but are not yet
sensed aside); a difference -- a knocked cube, a cube that landed somewhere else
than the table after a drop, one loss more than the spec allows, a failure right
after a fault -- raises :class:`Diverged`, and the caller rebuilds the spec from the
current scene (:mod:`lang2ltl.replan`) and continues with a new controller.

**When it stops** is decided as in the symbolic executor: every system goal has
been met since the last change of any cube's support, and one more full round of
goals changes nothing (:attr:`ClosedLoop.settled`), or 20 controller steps per cube
have passed (:attr:`ClosedLoop.at_bound`). Letting time pass until the next arrival
(when settled, or when the controller has done nothing for a few steps,
:attr:`ClosedLoop.waiting`) is the caller's decision (:meth:`ClosedLoop.next_arrival_ms`).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

from ltl.errors import LtlError
from ltl.formula import evaluate

from . import interrupts
from .actions import Action
from .compiler import ABSENT, CompiledTask, RobotModel
from .errors import ExecutionFailed
from .executor import STEPS_PER_CUBE
from .world import TABLE, World

logger = logging.getLogger(__name__)

#: Failures that may follow from an outside event (a knock, a drop) rather than from the skill.
DISTURBED_FAILURES = ("place_failed", "object_missing", "grasp_failed", "target_blocked", "not_holding",
                      "hand_full", "ik_failed", "planning_failed")
#: Simulated time to let dropped or knocked cubes come to rest before reading the state [ms].
SETTLE_MS = 800.0
#: Controller steps without a request or a change after which the loop waits for the next arrival.
QUIET_STEPS = 3


class SkillFailed(ExecutionFailed):
    """A skill failed in a way the spec does not model (exit 4); names the action and the reason."""

    def __init__(self, action: Action, failure: str, detail: str):
        self.action = action
        self.failure = failure
        self.detail = detail
        super().__init__(f"action failed: {action.describe()}: {failure}: {detail}")


class Diverged(Exception):
    """The scene is no longer what the controller believes; the caller re-plans from the scene."""

    def __init__(self, reason: str, differences: Sequence[str] = ()):
        self.reason = reason
        self.differences = list(differences)
        super().__init__(reason + (f" ({'; '.join(differences)})" if differences else ""))


@dataclass
class ActionRecord:
    """One dispatched action and what became of it."""

    step: int
    action: Action
    ok: bool | None = None
    failure: str | None = None
    detail: str = ""
    started_ms: float = 0.0
    sim_ms: float = 0.0
    wall_ms: float = 0.0
    retries: int = 0
    controller: int = 0          # which controller (0 = the first, then one per re-plan)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"step": self.step, "action": self.action.to_json(), "ok": self.ok,
                               "detail": self.detail, "started_ms": round(self.started_ms, 1),
                               "sim_ms": round(self.sim_ms, 1), "wall_ms": round(self.wall_ms, 1),
                               "controller": self.controller}
        if self.failure:
            out["failure"] = self.failure
        if self.retries:
            out["grasp_retries"] = self.retries
        return out


@dataclass
class StepRecord:
    """One controller step: the inputs it saw, the requests it made, and the actions run before it."""

    step: int
    inputs: dict[str, bool | int]
    outputs: dict[str, bool | int]
    dispatched: list[ActionRecord] = field(default_factory=list)
    events: list[str] = field(default_factory=list)
    sim_ms: float = 0.0
    controller: int = 0

    def to_json(self) -> dict[str, Any]:
        return {"step": self.step, "controller": self.controller,
                "inputs": {k: _plain(v) for k, v in self.inputs.items()},
                "outputs": {k: _plain(v) for k, v in self.outputs.items()},
                "actions": [r.action.to_json() for r in self.dispatched], "events": list(self.events),
                "sim_ms": round(self.sim_ms, 1)}


def _plain(v: bool | int) -> bool | int:
    return bool(v) if isinstance(v, bool) else int(v)


def model_state(model: RobotModel, world: World, val: Mapping[str, bool | int]) -> dict[str, str | None]:
    """The support the controller believes for every cube (None: not arrived yet)."""
    out: dict[str, str | None] = {}
    for cm in model.cubes:
        if cm.var is None:
            out[cm.cube] = None if world.get(cm.cube).arrives_at_ms is not None else cm.values[0]
            continue
        value = cm.values[int(val[cm.var])]
        out[cm.cube] = None if value == ABSENT else value
    return out


class ClosedLoop:
    """Run one controller on an open :class:`~sim.session.SimSession` (see the module docstring).

    Args:
        sim: the running episode.
        compiled: the compiled task whose spec the controller implements; its world must
            describe the scene as it is when :meth:`start` is called.
        controller: the synthesized explicit controller (``reset``/``step``).
        first_step: number of the first controller step (steps are numbered across re-plans).
        index: which controller this is (0 = the first, 1 after the first re-plan, ...).
        pick_retries: how often a pick whose cube slipped out while lifting is run again.
        on_dispatch: called with each :class:`ActionRecord` before its step runs.
        on_result: called with each :class:`ActionRecord` when its skill has finished.
    """

    def __init__(self, sim: Any, compiled: CompiledTask, controller: Any, *, first_step: int = 0, index: int = 0,
                 pick_retries: int = 2,
                 on_dispatch: Callable[[ActionRecord], None] | None = None,
                 on_result: Callable[[ActionRecord], None] | None = None):
        self.sim = sim
        self.compiled = compiled
        self.model = compiled.model
        self.world = compiled.task.world
        self.controller = controller
        self.index = index
        self.step_no = first_step
        self.first_step = first_step
        self.pick_retries = pick_retries
        self.on_dispatch = on_dispatch
        self.on_result = on_result
        self.goals = [c.formula for c in compiled.spec.sys_liveness]
        self.bound = STEPS_PER_CUBE * max(1, len(self.world.cubes))
        self.val: dict[str, bool | int] = {}
        self.carried: dict[str, bool] = {}        # arm -> its current request has been carried out
        self.retries: dict[str, int] = {}
        self.sensed = 0
        self.steps: list[StepRecord] = []
        self.records: list[ActionRecord] = []
        self.losses_seen: list[dict[str, Any]] = []
        self._met: set[int] = set()
        self._rounds_clean = 0
        self._quiet = 0                           # consecutive steps with nothing dispatched and nothing changed
        self._state: dict[str, str | None] = {}

    # ------------------------------------------------------------------ start
    def start(self) -> StepRecord:
        inputs: dict[str, bool | int] = {}
        for am in self.model.arms:
            inputs[am.done_var] = False
            if am.lost_var:
                inputs[am.lost_var] = False
            self.carried[am.arm] = False
            self.retries[am.arm] = 0
        if self.model.arrived_var:
            inputs[self.model.arrived_var] = 0
        try:
            outputs = self.controller.reset(dict(inputs))
        except LtlError as exc:
            raise Diverged(f"the controller has no initial state for the scene: {exc}") from None
        self.val = {**inputs, **outputs}
        self._state = model_state(self.model, self.world, self.val)
        rec = StepRecord(self.step_no, dict(inputs), dict(outputs), controller=self.index)
        self.steps.append(rec)
        self._check_consistent("at the start")
        return rec

    # ------------------------------------------------------------------ queries
    def act(self, arm: str) -> int:
        am = self.model.arm(arm)
        return 0 if am is None else int(self.val[am.act_var])

    @property
    def settled(self) -> bool:
        """Every goal met twice over with no change of support in between, and no request left to carry out."""
        return self._rounds_clean >= 2 and not self._pending()

    @property
    def waiting(self) -> bool:
        """The controller has been doing nothing for a few steps: only an outside event (an arrival) can help."""
        return self._quiet >= QUIET_STEPS and not self._pending()

    @property
    def at_bound(self) -> bool:
        return self.step_no - self.first_step >= self.bound

    def pending_arrivals(self) -> list[str]:
        """Declared arriving cubes of this model the sim has not set down yet."""
        present = set(self.sim.state())
        return [c for c in self.model.arrivals if c not in present]

    def next_arrival_ms(self) -> float | None:
        """Simulated time of the next arrival this controller waits for (None: none)."""
        pending = self.pending_arrivals()
        if not pending:
            return None
        return min(float(self.world.get(c).arrives_at_ms or 0.0) for c in pending)

    def unsensed(self) -> bool:
        """Whether a declared arrival is on the table in the sim but not sensed by the controller yet."""
        present = set(self.sim.state())
        arrived = 0
        for c in self.model.arrivals:
            if c not in present:
                break
            arrived += 1
        return arrived > self.sensed

    def believed_state(self) -> dict[str, str | None]:
        return model_state(self.model, self.world, self.val)

    def goal_met(self, goal_id: str) -> bool:
        """Whether the controller's memory says a (passed-through) goal has been achieved."""
        var = dict(self.model.memory).get(goal_id)
        return bool(var and self.val.get(var))

    # ------------------------------------------------------------------ one step
    def _pending(self) -> list[str]:
        return [am.arm for am in sorted(self.model.arms, key=lambda a: a.arm != "left")
                if self.act(am.arm) != 0 and not self.carried[am.arm]]

    def _action_for(self, arm: str) -> Action:
        am = self.model.arm(arm)
        assert am is not None
        kind, arg = am.actions[self.act(arm)]
        if kind == "pick":
            return Action("pick", arm, arg, step=self.step_no)
        held = next((c for c, s in self._state.items() if s == f"held:{arm}"), None)
        if held is None:
            held = self.sim.holding().get(arm)
        if arg == TABLE:
            return Action("place_on_table", arm, held, step=self.step_no)
        if self.world.get(arg).is_bin:
            return Action("place_in", arm, held, target=arg, step=self.step_no)
        return Action("place_on", arm, held, target=arg, step=self.step_no)

    def _controller_step(self, inputs: dict[str, bool | int]) -> dict[str, bool | int]:
        prev = self.val
        try:
            outputs = self.controller.step(dict(inputs))
        except LtlError as exc:
            raise Diverged(f"the controller cannot follow the scene: {exc}") from None
        self.step_no += 1
        self.val = {**inputs, **outputs}
        for am in self.model.arms:
            if int(self.val[am.act_var]) != int(prev[am.act_var]):
                self.carried[am.arm] = False
                self.retries[am.arm] = 0
        new_state = model_state(self.model, self.world, self.val)
        self._quiet += 1
        if new_state != self._state:
            self._rounds_clean = 0
            self._met = set()
            self._quiet = 0
        self._state = new_state
        self._met |= {i for i, g in enumerate(self.goals) if evaluate(g, lambda v: self.val[v.name])}
        if self.goals and len(self._met) == len(self.goals) or not self.goals:
            self._rounds_clean += 1
            self._met = set()
        self.steps.append(StepRecord(self.step_no, dict(inputs), dict(outputs), controller=self.index))
        return outputs

    def _quiet_inputs(self) -> dict[str, bool | int]:
        """Inputs for a controller step in which nothing new happened."""
        nxt: dict[str, bool | int] = {}
        for am in self.model.arms:
            nxt[am.done_var] = self.act(am.arm) != 0 and self.carried[am.arm]
            if am.lost_var:
                nxt[am.lost_var] = False
        if self.model.arrived_var:
            nxt[self.model.arrived_var] = self.sensed
        return nxt

    def step(self) -> StepRecord:
        """Dispatch the pending requests, run them in the sim, and step the controller once."""
        pending = self._pending()
        t_sim = self.sim.time_ms
        records = [ActionRecord(self.step_no, self._action_for(arm), controller=self.index) for arm in pending]
        for r in records:
            if self.on_dispatch is not None:
                self.on_dispatch(r)
        results = self.sim.execute_step([r.action for r in records]) if records else []
        events = self.sim.drain_events()
        disturbed = any(e.kind in ("fault", "grasp_lost", "cube_lost") for e in events)
        inputs = self._quiet_inputs()
        retry_pick: list[str] = []
        for rec, res in zip(records, results):
            rec.ok, rec.failure, rec.detail = res.ok, res.failure, res.detail
            rec.started_ms, rec.sim_ms, rec.wall_ms, rec.retries = res.started_ms, res.sim_ms, res.wall_ms, res.retries
            if res.ok and rec.action.action == "place_on_table" and rec.action.object:
                pos = self.sim.positions().get(rec.action.object)
                if pos is not None:
                    rec.action = Action(rec.action.action, rec.action.arm, rec.action.object,
                                        position=(pos[0], pos[1], pos[2]), step=rec.action.step)
            self.records.append(rec)
            if self.on_result is not None:
                self.on_result(rec)
        if disturbed:
            self.sim.idle(SETTLE_MS)
            events += self.sim.drain_events()
        for rec in records:
            arm = rec.action.arm
            am = self.model.arm(arm)
            assert am is not None
            if rec.ok:
                self.carried[arm] = True
                inputs[am.done_var] = True
                continue
            if rec.failure == "grasp_lost" and rec.action.action != "pick":
                count = int(self.val[am.count_var]) if am.count_var else 0
                if am.lost_var and count < self.model.max_losses:
                    inputs[am.lost_var] = True
                    self.losses_seen.append({"step": self.step_no + 1, "arm": arm, "object": rec.action.object,
                                             "detail": rec.detail})
                    continue
                raise Diverged(f"the {arm} arm lost its grasp of {rec.action.object} more often than the spec "
                               f"allows ({self.model.max_losses})")
            if rec.failure == "grasp_lost" and rec.action.action == "pick":
                self.retries[arm] += 1
                if self.retries[arm] > self.pick_retries:
                    raise SkillFailed(rec.action, rec.failure, f"{rec.detail} ({self.retries[arm]} times)")
                retry_pick.append(arm)
                continue
            if disturbed and rec.failure in DISTURBED_FAILURES:
                raise Diverged(f"{rec.action.describe()} failed ({rec.failure}: {rec.detail}) after "
                               + "; ".join(f"{e.kind} {e.object or e.arm or ''}: {e.detail}"
                                           for e in events if e.kind != "arrival"))
            raise SkillFailed(rec.action, rec.failure or "failed", rec.detail)
        present = self.sim.state()
        if self.model.arrived_var:
            arrived = 0
            for c in self.model.arrivals:
                if c not in present:
                    break
                arrived += 1
            if self.sensed < arrived:
                self.sensed += 1
                inputs[self.model.arrived_var] = self.sensed
        self._controller_step(inputs)
        if records:
            self._quiet = 0
        rec = self.steps[-1]
        rec.dispatched = records
        rec.events = [f"{e.kind} {e.object or ''} {e.arm or ''}: {e.detail}".replace("  ", " ") for e in events]
        rec.sim_ms = self.sim.time_ms - t_sim
        for arm in retry_pick:  # the pick is still requested and not done: run it again next step
            self.carried[arm] = False
        self._check_consistent(f"after step {self.step_no}")
        return rec

    def _check_consistent(self, when: str) -> None:
        actual = self.sim.state()
        believed = self.believed_state()
        diffs = []
        for cube, want in believed.items():
            got = actual.get(cube)
            if want is None:
                continue  # not sensed yet (it may have arrived in the sim already)
            if got != want:
                diffs.append(f"{cube}: controller believes {want}, scene has {got or 'nothing'}")
        if diffs:
            raise Diverged(f"the scene differs from the controller's model {when}", diffs)

    def run(self, should_pause: Callable[[], bool] | None = None) -> str:
        """Step until settled (``"goals"``), the bound (``"bound"``) or ``should_pause()`` (``"paused"``)."""
        while True:
            if self.settled:
                return "goals"
            if self.at_bound:
                return "bound"
            if should_pause is not None and should_pause():
                return "paused"
            interrupts.check()
            self.step()
