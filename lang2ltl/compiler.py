"""The compiler: a :class:`~lang2ltl.task.Task` becomes one GR(1) spec for the robot.

This is the V-DCG step from groundings to a temporal-logic task. The encoding
(README, "From groundings to GR(1)") has three parts.

**Variables.** Environment inputs: per arm ``done_<arm>`` (the requested action
completed) and ``lost_<arm>`` (the grasp slipped), and ``arrived`` (how many of
the declared arriving cubes have been sensed, in arrival order). System
outputs: per arm ``act_<arm>`` (0 = idle, then one value per pick and per
place target), per moving cube ``loc_<cube>`` (its support: table, a bin, a
cube, held by an arm, or absent before it arrives), one memory bit ``m_<goal>``
per goal that must be remembered, and per arm a grasp-loss counter. Domains
are cut to what the task can reach: a cube only ever goes to its goal
targets, to the table, or into an arm that may pick it.

**Action model** (safety, labelled ``[model]``). Completions follow slugs'
fastslow encoding: an action is requested from idle and held until
``done``; a completion persists while its action is held; nothing completes
while idle; every held action eventually completes (an environment
liveness). Effects fire on the completion's rising edge: a pick puts the cube
in the arm, a place puts the held cube on its target, a lost grasp puts it on
the table, an arrival puts a cube on the table; otherwise supports stay. An
arm holds at most one cube, picks only clear cubes, stacks only on clear
cubes, and the arms never work on the same cube at once. The environment may
make each arm lose at most ``max_losses`` grasps, only while carrying. Cubes
that arrive later start absent, arrive one at a time in the declared order,
and every one of them eventually arrives (an environment liveness).

**Instructions** (labelled with their sentences). All goals form one
conjunctive liveness (the final arrangement), so achieving one goal never
licenses undoing another. Goals that are passed through (a cube's earlier
placements, "pick up") and goals others must wait for get memory bits;
ordering gates forbid placing a cube at its target before its predecessors
are done. ``never`` rules forbid starting matching actions (until their
condition, for ``until``). The robot only acts for a goal: it may pick a cube
only while one of that cube's goals is open (or to clear it off a cube that
is in the way), put it only at an open goal's target or on the table, and it
starts nothing once every goal holds.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any, Iterable, Sequence

from ltl.formula import FALSE, TRUE, Add, And, Compare, Formula, Iff, Implies, IntVar, Not, Num, Or, Var, prime_all
from ltl.spec import Conjunct, Spec, Variable

from .task import Goal, Rule, Task
from .world import ARMS, TABLE, World, arm_reaches

ABSENT = "absent"
MODEL = "[model]"


# --------------------------------------------------------------------------- formula helpers
def conj(fs: Iterable[Formula]) -> Formula:
    items = []
    for f in fs:
        if f == FALSE:
            return FALSE
        if f != TRUE:
            items.append(f)
    return And.of(*items) if items else TRUE


def disj(fs: Iterable[Formula]) -> Formula:
    items = []
    for f in fs:
        if f == TRUE:
            return TRUE
        if f != FALSE:
            items.append(f)
    return Or.of(*items) if items else FALSE


def neg(f: Formula) -> Formula:
    if f == TRUE:
        return FALSE
    if f == FALSE:
        return TRUE
    if isinstance(f, Not):
        return f.arg
    return Not(f)


def implies(a: Formula, b: Formula) -> Formula:
    if a == FALSE or b == TRUE:
        return TRUE
    if a == TRUE:
        return b
    if b == FALSE:
        return neg(a)
    return Implies(a, b)


def eq(var: str, value: int, primed: bool = False) -> Compare:
    return Compare("=", IntVar(var, primed), Num(value))


def boolvar(name: str, primed: bool = False) -> Var:
    return Var(name, primed)


def _safe(name: str) -> str:
    s = re.sub(r"[^A-Za-z0-9_]", "_", name)
    return s if s and (s[0].isalpha() or s[0] == "_") else f"x_{s}"


# --------------------------------------------------------------------------- the model tables
@dataclass(frozen=True)
class ArmModel:
    """One arm's action alphabet: value i of ``act_var`` means ``actions[i]``."""

    arm: str
    act_var: str
    done_var: str
    lost_var: str | None
    count_var: str | None
    actions: tuple[tuple[str, str | None], ...]   # ("idle", None) | ("pick", cube) | ("place", target)

    def value(self, kind: str, arg: str | None) -> int | None:
        try:
            return self.actions.index((kind, arg))
        except ValueError:
            return None

    @property
    def place_values(self) -> list[int]:
        return [i for i, (k, _) in enumerate(self.actions) if k == "place"]

    def to_json(self) -> dict[str, Any]:
        return {"arm": self.arm, "act_var": self.act_var, "done_var": self.done_var, "lost_var": self.lost_var,
                "count_var": self.count_var, "actions": [list(a) for a in self.actions]}


@dataclass(frozen=True)
class CubeModel:
    """One cube's support: value i of ``var`` means ``values[i]`` (None var: the cube never moves)."""

    cube: str
    var: str | None
    values: tuple[str, ...]

    def index(self, support: str) -> int | None:
        try:
            return self.values.index(support)
        except ValueError:
            return None

    def to_json(self) -> dict[str, Any]:
        return {"cube": self.cube, "var": self.var, "values": list(self.values)}


@dataclass(frozen=True)
class RobotModel:
    """How the spec's variables map back to the world: what the executor needs to read a controller."""

    cubes: tuple[CubeModel, ...]
    arms: tuple[ArmModel, ...]
    arrived_var: str | None
    arrivals: tuple[str, ...]
    memory: tuple[tuple[str, str], ...]          # (goal id, variable)
    max_losses: int
    goal_labels: tuple[tuple[str, str], ...] = ()  # (goal id, label)

    def cube(self, cube_id: str) -> CubeModel:
        for c in self.cubes:
            if c.cube == cube_id:
                return c
        raise KeyError(cube_id)

    def arm(self, arm: str) -> ArmModel | None:
        for a in self.arms:
            if a.arm == arm:
                return a
        return None

    def to_json(self) -> dict[str, Any]:
        return {"cubes": [c.to_json() for c in self.cubes], "arms": [a.to_json() for a in self.arms],
                "arrived_var": self.arrived_var, "arrivals": list(self.arrivals),
                "memory": [list(m) for m in self.memory], "max_losses": self.max_losses,
                "goal_labels": [list(g) for g in self.goal_labels]}

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> "RobotModel":
        return cls(tuple(CubeModel(c["cube"], c["var"], tuple(c["values"])) for c in d["cubes"]),
                   tuple(ArmModel(a["arm"], a["act_var"], a["done_var"], a["lost_var"], a["count_var"],
                                  tuple((k, v) for k, v in a["actions"])) for a in d["arms"]),
                   d.get("arrived_var"), tuple(d.get("arrivals", ())), tuple(tuple(m) for m in d.get("memory", ())),
                   int(d.get("max_losses", 0)), tuple(tuple(g) for g in d.get("goal_labels", ())))


@dataclass(frozen=True)
class CompiledTask:
    """The spec plus the tables that read it back, and the task it came from."""

    spec: Spec
    model: RobotModel
    task: Task
    goal: Formula = field(default=TRUE, compare=False)

    def spec_text(self) -> str:
        """The spec in structuredslugs, with a comment per integer saying what its values mean."""
        from ltl.slugs import write_structuredslugs
        meaning: dict[str, str] = {}
        for c in self.model.cubes:
            if c.var:
                meaning[c.var] = f"support of {c.cube}: " + ", ".join(f"{i}={v}" for i, v in enumerate(c.values))
        for a in self.model.arms:
            meaning[a.act_var] = f"{a.arm} arm request: " + ", ".join(
                f"{i}={k}" + (f" {x}" if x else "") for i, (k, x) in enumerate(a.actions))
        if self.model.arrived_var:
            meaning[self.model.arrived_var] = "cubes arrived so far, in order: " + ", ".join(self.model.arrivals)
        lines = []
        for line in write_structuredslugs(self.spec).split("\n"):
            name = line.split(":")[0].strip()
            if name in meaning and not line.startswith("#"):
                lines.append(f"# {meaning[name]}")
            lines.append(line)
        header = ["# lang2ltl task spec: labels [sN] name the sentence a line comes from; [model] lines are",
                  "# the robot's action model (README, \"From groundings to GR(1)\").", ""]
        return "\n".join(header + lines)


# --------------------------------------------------------------------------- compilation
class _Compiler:
    def __init__(self, task: Task, max_losses: int):
        self.task = task
        self.world: World = task.world
        self.max_losses = max_losses
        self.env_vars: list[Variable] = []
        self.sys_vars: list[Variable] = []
        self.sections: dict[str, list[Conjunct]] = {s: [] for s in (
            "env_init", "sys_init", "env_trans", "sys_trans", "env_liveness", "sys_liveness")}
        self._names: set[str] = set()

    def name(self, base: str) -> str:
        n = _safe(base)
        k = 1
        out = n
        while out in self._names:
            k += 1
            out = f"{n}_{k}"
        self._names.add(out)
        return out

    def add(self, section: str, formula: Formula, label: str) -> None:
        if formula == TRUE:
            return
        self.sections[section].append(Conjunct(_tree(formula), label))

    # ------------------------------------------------------------------ domains
    def analyse(self) -> None:
        w, t = self.world, self.task
        goals = t.goals
        goal_cubes = {g.cube for g in goals}
        targets = {g.target for g in goals if g.target and g.target != TABLE}
        f = w.facts
        # Blockers: cubes resting (directly or higher up) on a goal cube or a goal's target cube.
        self.blockers: set[str] = set()
        for c in list(goal_cubes | {x for x in targets if w.get(x).is_cube}):
            if w.get(c).arrives_at_ms is not None or w.get(c).held_by:
                continue
            st = f.stack(c)
            self.blockers.update(x for x in st[st.index(c) + 1:] if x not in goal_cubes)
        # Cubes whose support can change: goal cubes, blockers, held cubes, and arriving cubes that are targets
        # (their arrival is tracked, so nothing is put on them before they are there).
        self.moving = [c.id for c in w.cubes if c.id in goal_cubes or c.id in self.blockers or c.held_by
                       or (c.arrives_at_ms is not None and c.id in targets)]
        # Which arm may pick which cube.
        self.pickers: dict[str, list[str]] = {c: [] for c in self.moving}
        for g in goals:
            if g.arm not in self.pickers[g.cube]:
                self.pickers[g.cube].append(g.arm)
        for b in self.blockers:
            pos = w.get(b).position
            self.pickers[b] = [a for a in ARMS if arm_reaches(a, pos)] or list(ARMS)
        for c in goal_cubes:  # a goal cube resting on a moving cube may have to step aside first
            o = w.get(c)
            if o.arrives_at_ms is None and not o.held_by and o.on in goal_cubes | targets:
                self.pickers[c] += [a for a in ARMS if arm_reaches(a, o.position) and a not in self.pickers[c]]
        for c in self.moving:
            held = w.get(c).held_by
            if held and held not in self.pickers[c]:
                self.pickers[c].append(held)
        # Supports each moving cube can have.
        self.domain: dict[str, list[str]] = {}
        for c in self.moving:
            o = w.get(c)
            vals: list[str] = []
            if o.arrives_at_ms is not None:
                vals.append(ABSENT)
            vals.append(o.support)
            vals.append(TABLE)
            vals += [f"held:{a}" for a in ARMS if a in self.pickers[c]]
            vals += [g.target for g in goals if g.cube == c and g.target]
            self.domain[c] = list(dict.fromkeys(vals))
        # Arm alphabets.
        self.alphabet: dict[str, list[tuple[str, str | None]]] = {}
        for a in ARMS:
            acts: list[tuple[str, str | None]] = [("idle", None)]
            cubes = [c for c in self.moving if a in self.pickers[c]]
            acts += [("pick", c) for c in cubes if w.get(c).held_by != a or len(t.goals_of(c)) > 0]
            tgts: list[str] = []
            for c in cubes:
                tgts += [g.target for g in t.goals_of(c) if g.target] + [TABLE]
            acts += [("place", x) for x in dict.fromkeys(tgts)]
            if len(acts) > 1:
                self.alphabet[a] = acts
        # Memory: transient goals, goals others wait for, and conditions.
        waited = {p for g in goals for p in g.after}
        self.needs_memory = {g.id for g in goals if not g.persistent or g.id in waited}

    # ------------------------------------------------------------------ declarations
    def declare(self) -> RobotModel:
        w = self.world
        cubes = []
        self.loc: dict[str, CubeModel] = {}
        for c in w.cubes:
            if c.id in self.domain and len(self.domain[c.id]) > 1:
                var = self.name(f"loc_{c.id}")
                self.sys_vars.append(Variable.integer(var, 0, len(self.domain[c.id]) - 1))
                cm = CubeModel(c.id, var, tuple(self.domain[c.id]))
            else:
                cm = CubeModel(c.id, None, (c.support,))
            cubes.append(cm)
            self.loc[c.id] = cm
        arms = []
        self.arm: dict[str, ArmModel] = {}
        for a, acts in self.alphabet.items():
            act = self.name(f"act_{a}")
            done = self.name(f"done_{a}")
            lost = self.name(f"lost_{a}") if self.max_losses > 0 else None
            count = self.name(f"losses_{a}") if self.max_losses > 0 else None
            self.sys_vars.append(Variable.integer(act, 0, len(acts) - 1))
            self.env_vars.append(Variable(done))
            if lost:
                self.env_vars.append(Variable(lost))
                self.sys_vars.append(Variable.integer(count, 0, self.max_losses))
            am = ArmModel(a, act, done, lost, count, tuple(acts))
            arms.append(am)
            self.arm[a] = am
        arrivals = tuple(c.id for c in w.arriving_cubes if c.id in self.domain)
        self.arrivals = arrivals
        self.arrived = None
        if arrivals:
            self.arrived = self.name("arrived")
            self.env_vars.append(Variable.integer(self.arrived, 0, len(arrivals)))
        self.mem: dict[str, str] = {}
        for g in self.task.goals:
            if g.id in self.needs_memory:
                self.mem[g.id] = self.name(f"m_{g.id}_{g.cube}")
                self.sys_vars.append(Variable(self.mem[g.id]))
        self.cond: dict[str, str] = {}
        for c in self.task.conditions:
            self.cond[c.id] = self.name(f"m_{c.id}_{'_'.join(c.cubes)}")
            self.sys_vars.append(Variable(self.cond[c.id]))
        return RobotModel(tuple(cubes), tuple(arms), self.arrived, arrivals, tuple(self.mem.items()),
                          self.max_losses, tuple((g.id, g.label) for g in self.task.goals))

    # ------------------------------------------------------------------ atoms
    def at(self, cube: str, support: str, primed: bool = False) -> Formula:
        cm = self.loc[cube]
        if cm.var is None:
            return TRUE if cm.values[0] == support else FALSE
        i = cm.index(support)
        return FALSE if i is None else eq(cm.var, i, primed)

    def act(self, arm: str, kind: str, arg: str | None, primed: bool = False) -> Formula:
        am = self.arm.get(arm)
        if am is None:
            return TRUE if kind == "idle" else FALSE
        v = am.value(kind, arg)
        return FALSE if v is None else eq(am.act_var, v, primed)

    def idle(self, arm: str, primed: bool = False) -> Formula:
        return self.act(arm, "idle", None, primed)

    def holding(self, arm: str, primed: bool = False) -> Formula:
        return disj(self.at(c, f"held:{arm}", primed) for c in self.moving)

    def on(self, cube: str, primed: bool = False) -> list[str]:
        """Cubes that can ever rest on ``cube``."""
        return [c for c in self.loc if cube in self.loc[c].values and c != cube]

    def clear(self, cube: str, primed: bool = True) -> Formula:
        return conj(neg(self.at(c, cube, primed)) for c in self.on(cube))

    def fresh(self, arm: str) -> Formula:
        am = self.arm[arm]
        return conj([boolvar(am.done_var, True), neg(boolvar(am.done_var))])

    def new(self, arm: str, kind: str, arg: str | None) -> Formula:
        return conj([self.idle(arm), self.act(arm, kind, arg, True)])

    def condition(self, g: Goal, primed: bool = False) -> Formula:
        if g.kind == "hold":
            return self.at(g.cube, f"held:{g.arm}", primed)
        return self.at(g.cube, g.target, primed)

    def mem_or_true(self, goal_id: str, primed: bool = False) -> Formula:
        v = self.mem.get(goal_id)
        return TRUE if v is None else boolvar(v, primed)

    def released(self, g: Goal, primed: bool = False) -> Formula:
        return boolvar(self.cond[g.released_by], primed) if g.released_by else FALSE

    def done(self, g: Goal, primed: bool = False) -> Formula:
        """Whether ``g`` needs no more work: remembered (passed-through goals) or holding now."""
        if g.persistent:
            return disj([self.condition(g, primed), self.released(g, primed)])
        return disj([boolvar(self.mem[g.id], primed), self.released(g, primed)])

    # ------------------------------------------------------------------ sections
    def initial(self) -> None:
        self.add("sys_init", conj(self.at(c, ABSENT if self.world.get(c).arrives_at_ms is not None
                                          else self.world.get(c).support) for c in self.moving),
                 f"{MODEL} cubes start where the world says (arriving ones absent)")
        for a, am in self.arm.items():
            self.add("sys_init", eq(am.act_var, 0), f"{MODEL} the {a} arm starts idle")
            self.add("env_init", neg(boolvar(am.done_var)), f"{MODEL} nothing has completed at the start")
            if am.lost_var:
                self.add("env_init", neg(boolvar(am.lost_var)), f"{MODEL} no grasp is lost at the start")
                self.add("sys_init", eq(am.count_var, 0), f"{MODEL} no grasp lost yet")
        if self.arrived:
            self.add("env_init", eq(self.arrived, 0), f"{MODEL} no cube has arrived at the start")
        for gid, var in self.mem.items():
            self.add("sys_init", neg(boolvar(var)), self._goal(gid).label)
        for cid, var in self.cond.items():
            self.add("sys_init", neg(boolvar(var)), self._cond(cid).label)

    def environment(self) -> None:
        for a, am in self.arm.items():
            done, done_n = boolvar(am.done_var), boolvar(am.done_var, True)
            self.add("env_trans", implies(self.idle(a), neg(done_n)),
                     f"{MODEL} the {a} arm completes nothing while idle")
            self.add("env_trans", implies(conj([neg(self.idle(a)), done]), done_n),
                     f"{MODEL} a completion of the {a} arm persists while its action is held")
            self.add("env_liveness", disj([self.idle(a), done]),
                     f"{MODEL} every action the {a} arm holds eventually completes")
            if am.lost_var:
                placing = disj(eq(am.act_var, v) for v in am.place_values)
                self.add("env_trans", implies(boolvar(am.lost_var, True),
                                              conj([placing, self.holding(a), neg(done_n),
                                                    Compare("<", IntVar(am.count_var), Num(self.max_losses))])),
                         f"{MODEL} the {a} arm loses a grasp only while carrying, at most "
                         f"{self.max_losses} time(s)")
        if self.arrived:
            arr, arr_n = IntVar(self.arrived), IntVar(self.arrived, True)
            self.add("env_trans", disj([Compare("=", arr_n, arr), Compare("=", arr_n, Add(arr, Num(1)))]),
                     f"{MODEL} cubes arrive one at a time, in the declared order ({', '.join(self.arrivals)})")
            self.add("env_liveness", Compare("=", arr, Num(len(self.arrivals))),
                     f"{MODEL} every declared arriving cube eventually arrives")

    def effects(self) -> None:
        for c in self.moving:
            cm = self.loc[c]
            if cm.var is None:
                continue
            triggers: list[Formula] = []
            for a in self.arm:
                pick = conj([self.act(a, "pick", c), self.fresh(a)])
                if pick != FALSE:
                    self.add("sys_trans", implies(pick, self.at(c, f"held:{a}", True)),
                             f"{MODEL} {c}: a completed pick by the {a} arm puts it in that gripper")
                    triggers.append(pick)
                held = self.at(c, f"held:{a}")
                if held == FALSE:
                    continue
                for kind, tgt in self.arm[a].actions:
                    if kind != "place" or tgt == c:
                        continue
                    place = conj([self.act(a, "place", tgt), self.fresh(a), held])
                    dest = self.at(c, tgt, True)
                    if place == FALSE:
                        continue
                    self.add("sys_trans", implies(place, dest),
                             f"{MODEL} {c}: a completed place by the {a} arm puts it on {tgt}")
                    triggers.append(place)
                am = self.arm[a]
                if am.lost_var:
                    lost = conj([boolvar(am.lost_var, True), held])
                    self.add("sys_trans", implies(lost, self.at(c, TABLE, True)),
                             f"{MODEL} {c}: a lost grasp puts it back on the table")
                    triggers.append(lost)
            if c in self.arrivals:
                idx = self.arrivals.index(c)
                arrive = conj([self.at(c, ABSENT), Compare(">", IntVar(self.arrived, True), Num(idx))])
                self.add("sys_trans", implies(arrive, self.at(c, TABLE, True)),
                         f"{MODEL} {c}: it appears on the table when it arrives")
                triggers.append(arrive)
            self.add("sys_trans", implies(neg(disj(triggers)), Compare("=", IntVar(cm.var, True), IntVar(cm.var))),
                     f"{MODEL} {c}: it stays where it is unless an action or an arrival moves it")
        for a, am in self.arm.items():
            holds = [self.at(c, f"held:{a}", True) for c in self.moving if self.at(c, f"held:{a}", True) != FALSE]
            for i in range(len(holds)):
                for j in range(i + 1, len(holds)):
                    self.add("sys_trans", neg(conj([holds[i], holds[j]])),
                             f"{MODEL} the {a} arm holds at most one cube")
            if am.count_var:
                lost_n = boolvar(am.lost_var, True)
                cnt, cnt_n = IntVar(am.count_var), IntVar(am.count_var, True)
                self.add("sys_trans", implies(lost_n, Compare("=", cnt_n, Add(cnt, Num(1)))),
                         f"{MODEL} count the {a} arm's lost grasps")
                self.add("sys_trans", implies(neg(lost_n), Compare("=", cnt_n, cnt)),
                         f"{MODEL} count the {a} arm's lost grasps")

    def protocol(self) -> None:
        for a, am in self.arm.items():
            act, act_n = IntVar(am.act_var), IntVar(am.act_var, True)
            same = Compare("=", act_n, act)
            done_n = boolvar(am.done_var, True)
            lost_n = boolvar(am.lost_var, True) if am.lost_var else FALSE
            self.add("sys_trans", implies(conj([neg(self.idle(a)), neg(done_n), neg(lost_n)]), same),
                     f"{MODEL} the {a} arm keeps its request until it completes")
            self.add("sys_trans", implies(done_n, disj([same, self.idle(a, True)])),
                     f"{MODEL} after a completion the {a} arm holds or goes idle")
            if am.lost_var:
                self.add("sys_trans", implies(lost_n, self.idle(a, True)),
                         f"{MODEL} a lost grasp ends the {a} arm's action")

    def preconditions(self) -> None:
        other = {"left": "right", "right": "left"}
        for a, am in self.arm.items():
            b = other[a]
            for kind, x in am.actions:
                if kind == "idle":
                    continue
                start = self.new(a, kind, x)
                if kind == "pick":
                    busy = disj([self.act(b, "pick", x, True), self.act(b, "place", x, True)])
                    ok = conj([neg(self.holding(a, True)), self.clear(x),
                               neg(self.at(x, ABSENT, True)), neg(self.at(x, "held:left", True)),
                               neg(self.at(x, "held:right", True)), neg(busy)])
                    self.add("sys_trans", implies(start, ok),
                             f"{MODEL} the {a} arm picks {x} only empty-handed, when {x} is clear and free")
                    self.add("sys_trans", implies(start, self.may_pick(x, a)),
                             f"{MODEL} the {a} arm picks {x} only while a goal needs it")
                else:
                    ok = [self.holding(a, True)]
                    if x != TABLE and self.world.get(x).is_cube:
                        busy = disj([self.act(b, "pick", x, True), self.act(b, "place", x, True)])
                        ok += [self.clear(x), neg(self.at(x, ABSENT, True)), neg(self.at(x, "held:left", True)),
                               neg(self.at(x, "held:right", True)), neg(busy)]
                    self.add("sys_trans", implies(start, conj(ok)),
                             f"{MODEL} the {a} arm places on {x} only while holding a cube, onto a clear free target")
                    for c in self.moving:
                        held = self.at(c, f"held:{a}", True)
                        if held == FALSE:
                            continue
                        allowed = self.may_place(c, x, a)
                        self.add("sys_trans", implies(conj([start, held]), allowed),
                                 f"{MODEL} {c} goes on {x} only for a goal or to the table")

    def may_pick(self, cube: str, arm: str) -> Formula:
        """A cube is picked only for one of its open goals, or to clear a cube some goal needs.

        The second case covers a cube whose own goal already holds but which sits on
        a cube that must move ("move the one under the blue cube"); its goal stays in
        the final arrangement, so it is put back.
        """
        goals = [g for g in self.task.goals_of(cube) if g.arm == arm]
        options = [neg(self.done(g, True)) for g in goals]
        if cube in self.blockers or not self.task.goals_of(cube):
            under = {v for v in self.loc[cube].values if v in self.world and self.world.get(v).is_cube}
        else:
            involved = {g.cube for g in self.task.goals} | {g.target for g in self.task.goals if g.target}
            under = {v for v in self.loc[cube].values if v in involved and v in self.world
                     and self.world.get(v).is_cube}
        options.append(disj(self.at(cube, v, True) for v in sorted(under)))
        return disj(options)

    def may_place(self, cube: str, target: str, arm: str) -> Formula:
        if target == TABLE and not any(g.target == TABLE for g in self.task.goals_of(cube)):
            return TRUE
        options = []
        for g in self.task.goals_of(cube):
            if g.target != target:
                continue
            ready = conj(self.mem_or_true(p, True) for p in g.after)
            options.append(conj([neg(self.done(g, True)) if not g.persistent else TRUE, ready,
                                 neg(self.released(g, True))]))
        if target == TABLE:
            options.append(TRUE)
        return disj(options) if options else FALSE

    def instructions(self) -> None:
        for g in self.task.goals:
            if g.id in self.mem:
                m, m_n = boolvar(self.mem[g.id]), boolvar(self.mem[g.id], True)
                reach = conj([self.condition(g, True)] + [self.mem_or_true(p, True) for p in g.after])
                self.add("sys_trans", Iff(m_n, disj([m, reach])), f"{g.label} (remember {g.describe(self.world)})")
        for c in self.task.conditions:
            m, m_n = boolvar(self.cond[c.id]), boolvar(self.cond[c.id], True)
            self.add("sys_trans", Iff(m_n, disj([m, conj([self.at(x, c.target, True) for x in c.cubes])])),
                     f"{c.label} (remember {c.describe()})")
        for r in self.task.rules:
            self.rule(r)
        parts = []
        labels: list[str] = []
        for g in self.task.goals:
            if g.persistent:
                ok = conj([self.condition(g), self.mem_or_true(g.id)])
            else:
                ok = boolvar(self.mem[g.id])
            ok = disj([ok, self.released(g)])
            if g.conditional:
                ok = disj([ok, self.at(g.cube, ABSENT)])
            parts.append(ok)
            labels += [s for s in _tags(g.label) if s not in labels]
        self.goal = conj(parts)
        if self.task.goals:
            words = "; ".join(g.describe(self.world) for g in self.task.goals if g.persistent)
            self.add("sys_liveness", self.goal, f"{''.join(labels)} reach the final arrangement: {words}")
            goal_n = _prime(self.goal)
            for a in self.arm:
                self.add("sys_trans", implies(conj([goal_n, self.idle(a)]), self.idle(a, True)),
                         f"{MODEL} once every goal holds the {a} arm starts nothing new")
        else:
            for a in self.arm:
                self.add("sys_trans", self.idle(a, True), f"{MODEL} with no goals the {a} arm stays idle")

    def rule(self, r: Rule) -> None:
        until = boolvar(self.cond[r.until], True) if r.until else FALSE
        arms = r.arms or tuple(self.arm)
        for a in arms:
            if a not in self.arm:
                continue
            am = self.arm[a]
            for kind, x in am.actions:
                if kind == "idle":
                    continue
                start = self.new(a, kind, x)
                if r.action == "any":
                    self.add("sys_trans", implies(start, until), r.label)
                elif r.action == "pick" and kind == "pick" and (r.cubes is None or x in r.cubes):
                    self.add("sys_trans", implies(start, until), r.label)
                elif r.action == "place" and kind == "place" and (r.targets is None or x in r.targets):
                    cubes = r.cubes if r.cubes is not None else self.moving
                    held = disj(self.at(c, f"held:{a}", True) for c in cubes if c in self.loc)
                    self.add("sys_trans", implies(conj([start, held]), until), r.label)

    def build(self) -> CompiledTask:
        self.analyse()
        model = self.declare()
        self.initial()
        self.environment()
        self.effects()
        self.protocol()
        self.preconditions()
        self.instructions()
        spec = Spec(tuple(self.env_vars), tuple(self.sys_vars), **{k: tuple(v) for k, v in self.sections.items()},
                    source="<compiled>")
        return CompiledTask(spec, model, self.task, self.goal)

    def _goal(self, gid: str) -> Goal:
        return next(g for g in self.task.goals if g.id == gid)

    def _cond(self, cid: str):
        return next(c for c in self.task.conditions if c.id == cid)


def _tree(f: Formula) -> Formula:
    """A copy without shared inner nodes: building reuses sub-formulas, but a spec line is a tree."""
    kids = f.children()
    if not kids:
        return f
    new = tuple(_tree(k) for k in kids)
    if isinstance(f, Compare):
        return Compare(f.op, new[0], new[1])
    return type(f)(*new)


def _tags(label: str) -> list[str]:
    return re.findall(r"\[s\d+\]", label)


def _prime(f: Formula) -> Formula:
    return prime_all(f)


def compile_task(task: Task, max_losses: int = 1) -> CompiledTask:
    """Compile ``task`` into a spec; ``max_losses`` bounds lost grasps per arm the controller must handle."""
    return _Compiler(task, max_losses).build()
