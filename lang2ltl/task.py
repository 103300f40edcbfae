"""From active instructions to a concrete task: goals, rules and orderings over world ids.

This is where descriptions are resolved in the world ("the red ones" ->
``r1, r2``), where unspecified choices are made by documented rules, and where
the temporal structure of the words becomes ordering constraints. The compiler
then turns a :class:`Task` into a GR(1) spec.

Rules for what the words leave open (README, "How instructions become goals"):

* **Arm.** A named arm is used. Otherwise a goal continues with the arm that
  holds the cube from the previous goal on it; otherwise the arm that can
  reach both the cube and its destination, preferring the destination's side
  (then the cube's side), and never an arm a ``never(arm(...))`` rule forbids, nor one a lasting
  rule forbids to pick that cube (``never(pick(object=all(colour=red), arm=right))``).
  If neither reaches both, the task needs a handover, which is not supported:
  :class:`HandoverNeeded`.
* **Order.** Goals on the same cube happen in the order they were said; the
  last one is the cube's final placement, the earlier ones are passed through.
  ``then``/``after that`` put a sentence's goals after the previous sentence's,
  ``finally`` after all earlier ones, ``before that``/``but first`` before the
  previous sentence's, ``first`` (in a later sentence) before all earlier ones;
  ``sequence(first, then)`` orders within a sentence. Goals on different cubes
  are otherwise unordered, so both arms can work at once.
* **Sets.** ``all(...)`` ranges over the cubes present at the start;
  ``whenever``/``repeat`` also cover cubes that arrive later (their goals are
  conditional on arrival). ``rest(...)`` means the matching cubes no earlier
  instruction mentioned (a cube an earlier rule leaves alone for good, or one an earlier
  instruction builds on, counts as mentioned).
* **Towers.** Several cubes put on one cube, or ``stack(...)``, make one tower,
  bottom first: an existing stack of those cubes is kept and extended;
  otherwise the bottom is the cube nearest the centre of the group and the
  others follow by distance to it.
* **Sorting.** ``sort`` sends each colour to a bin: colours ranked by the mean
  y of their cubes (leftmost first) go to bins ranked left to right; colours
  beyond the number of bins stay where they are.
* **Unstacking.** ``unstack(X)`` puts X and every cube above it on the table.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, Sequence

from .discourse import Instruction
from .errors import BadInput, Lang2LtlError
from .spatial import select
from .symbols import ACTION, Symbol
from .world import ARMS, TABLE, World, arm_reaches


class MissingObject(BadInput):
    """A definite description of something the world does not have ("the purple cube")."""

    def __init__(self, description: str, phrase: str | None = None):
        self.description = description
        self.phrase = phrase
        what = f"'{phrase}'" if phrase else description
        super().__init__(f"there is no {_describe_missing(description)} in the world (from {what})")


class HandoverNeeded(Lang2LtlError):
    """No single arm reaches both the cube and its destination; handovers are not supported."""

    exit_code = 4


class ArmOutOfReach(HandoverNeeded):
    """The arm the words name cannot reach the cube or where it must go."""


class BadInstruction(BadInput):
    """An instruction that cannot mean anything here (picking up a bin, a cube on itself)."""


def _describe_missing(text: str) -> str:
    sym_text = text.replace("missing(", "").rstrip(")")
    parts = dict(p.split("=") for p in sym_text.split(", ") if "=" in p)
    return " ".join(x for x in (parts.get("colour"), parts.get("type", "object")) if x)


# --------------------------------------------------------------------------- values
@dataclass(frozen=True)
class Goal:
    """A cube must be held (``hold``) or placed at ``target`` (a bin, a cube or ``table``)."""

    id: str
    kind: str
    cube: str
    target: str | None
    arm: str
    label: str
    sentences: tuple[int, ...]
    conditional: bool = False       # the cube arrives later: the goal applies once it has arrived
    persistent: bool = True         # the cube's last goal: must hold at the end
    after: tuple[str, ...] = ()     # goal ids achieved before this one may be
    released_by: str | None = None  # condition id that ends the obligation (until)

    def describe(self, world: World) -> str:
        """Plain words: ``r1 in left_bin``, ``b1 on r1``, ``g1 on the table``, ``r2 held (left arm)``."""
        if self.kind == "hold":
            return f"{self.cube} held ({self.arm} arm)"
        if self.target == TABLE:
            return f"{self.cube} on the table"
        prep = "in" if world.get(self.target).is_bin else "on"
        return f"{self.cube} {prep} {self.target}"


@dataclass(frozen=True)
class Rule:
    """A safety rule: never start the matching action. ``None`` fields match anything."""

    id: str
    action: str                      # "pick", "place" or "any"
    cubes: tuple[str, ...] | None
    targets: tuple[str, ...] | None
    arms: tuple[str, ...] | None
    label: str
    sentences: tuple[int, ...]
    until: str | None = None         # condition id after which the rule no longer applies


@dataclass(frozen=True)
class Condition:
    """A state the words wait for ("until the red cube is in the bin", "until both reds are in
    it": every one of ``cubes`` at ``target`` at once)."""

    id: str
    cubes: tuple[str, ...]
    target: str
    label: str
    sentences: tuple[int, ...]

    def describe(self) -> str:
        return f"{' and '.join(self.cubes)} {'reach' if len(self.cubes) > 1 else 'reaches'} {self.target}"


@dataclass(frozen=True)
class Task:
    """Concrete goals and rules for one world, ready to compile."""

    world: World
    goals: tuple[Goal, ...]
    rules: tuple[Rule, ...] = ()
    conditions: tuple[Condition, ...] = ()
    notes: tuple[str, ...] = ()
    sentences: dict[int, str] = field(default_factory=dict)

    def goals_of(self, cube: str) -> list[Goal]:
        return [g for g in self.goals if g.cube == cube]

    @property
    def cubes(self) -> list[str]:
        """Cubes some goal moves, in goal order."""
        return list(dict.fromkeys(g.cube for g in self.goals))


# --------------------------------------------------------------------------- resolution
class _Builder:
    def __init__(self, world: World, phrases: dict[Symbol, str] | None, protected: Iterable[str] = ()):
        self.world = world
        self.phrases = phrases or {}
        self.goals: list[dict] = []
        self.rules: list[Rule] = []
        self.conditions: list[Condition] = []
        self.notes: list[str] = []
        self.mentioned: list[str] = []
        #: Supports as the goals so far leave them, so "unstack the tower" after "build a tower" sees it.
        self.support: dict[str, str] = {c.id: c.support for c in world.cubes}
        self.groups: list[tuple[int, list[int], frozenset[str]]] = []  # (sentence, goal indices, markers)
        #: Cubes a lasting rule keeps anything from being put on ("nothing may go on the red one"):
        #: a tower whose order is free puts them on top.
        self.protected: frozenset[str] = frozenset(protected)

    # descriptions -------------------------------------------------------------
    def cubes_of(self, sym: Symbol, arriving: bool = False) -> list[str]:
        """Cube ids a description means, in a canonical left-to-right order."""
        w = self.world
        if sym.kind == "missing":
            raise MissingObject(str(sym), self.phrases.get(sym))
        if sym.kind == "object":
            o = w.get(sym.id)
            if not o.is_cube:
                raise BadInstruction(f"'{o.id}' is a {o.type}; only cubes can be moved")
            return [o.id]
        if sym.kind == "table":
            raise BadInstruction("the table cannot be moved")
        if sym.kind in ("all", "rest"):
            pool = [c for c in w.cubes if arriving or c.arrives_at_ms is None]
            if sym.get("type") == "bin":
                raise BadInstruction("bins cannot be moved")
            colour = sym.get("colour")
            if colour is not None:
                pool = [c for c in pool if c.color == colour]
            ids = [c.id for c in pool]
            rel = sym.get("rel")
            if isinstance(rel, Symbol):
                ids = select(w, rel, ids)
            exc = sym.get("except")
            if isinstance(exc, Symbol):
                drop = set(self.cubes_of(exc, arriving=True))
                ids = [i for i in ids if i not in drop]
            if sym.kind == "rest":
                ids = [i for i in ids if i not in self.mentioned]
            return _canonical(w, ids)
        raise BadInstruction(f"'{sym}' does not describe cubes")

    def target_of(self, region: Symbol) -> str:
        ref = region.get("ref")
        if not isinstance(ref, Symbol):
            raise BadInstruction(f"'{region}' has no reference object")
        if ref.kind == "missing":
            raise MissingObject(str(ref), self.phrases.get(ref))
        if ref.kind == "table":
            return TABLE
        o = self.world.get(ref.id)
        if region.kind == "in" and not o.is_bin:
            raise BadInstruction(f"'{o.id}' is not a bin, nothing goes in it")
        if region.kind == "on" and o.is_bin:
            return o.id  # "on the left bin" means into it
        return o.id

    # instructions -----------------------------------------------------------------
    def add(self, ins: Instruction) -> list[int]:
        """Goals (indices into self.goals) for one instruction, rules appended as found."""
        return self._symbol(ins.symbol, ins, arriving=False, released_by=None)

    def _symbol(self, sym: Symbol, ins: Instruction, arriving: bool, released_by: str | None) -> list[int]:
        k = sym.kind
        if k == "sequence":
            first = self._symbol(sym["first"], ins, arriving, released_by)
            then = self._symbol(sym["then"], ins, arriving, released_by)
            for gi in then:
                self.goals[gi]["after"].update(self.goals[j]["id"] for j in first)
            return first + then
        if k == "never":
            self._rule(sym["rule"], ins, None)
            return []
        if k in ("whenever", "repeat"):
            return self._symbol(sym["rule"], ins, True, released_by)
        if k == "until":
            cond = self._condition(sym["state"], ins)
            rule = sym["rule"]
            if rule.kind == "never":
                self._rule(rule["rule"], ins, cond)
                return []
            return self._symbol(rule, ins, arriving, cond)
        if sym.group != ACTION:
            return []
        arm = sym.get("arm")
        objs = self.cubes_of(sym["object"], arriving)
        out: list[int] = []
        region = sym.get("region")
        target = self.target_of(region) if k in ("place", "stack") and isinstance(region, Symbol) else None
        if target not in (None, TABLE) and self.world.get(target).is_cube and target not in self.mentioned:
            # "green on the blue one first, then sort whatever's left": the cube built on is mentioned too
            self.mentioned.append(target)
        if k == "pick":
            for c in objs:
                out.append(self._goal("hold", c, None, arm, ins, released_by))
        elif k == "place":
            if target is None:  # only a rule can leave the destination open ("never let go of it")
                raise BadInstruction(f"'{sym}' does not say where to put the cube")
            if target in objs:
                raise BadInstruction(f"cannot put '{target}' on itself")
            if target != TABLE and self.world.get(target).is_cube and len(objs) > 1:
                base = target
                for c in objs:
                    out.append(self._goal("place", c, base, arm, ins, released_by))
                    base = c
                self.notes.append(f"[s{ins.sentence}] several cubes on '{target}' make one tower: "
                                  + " on ".join(reversed([target] + objs)))
            else:
                for c in objs:
                    out.append(self._goal("place", c, target, arm, ins, released_by))
        elif k == "stack":
            order = self._tower_order(objs)
            if target is not None:
                base = target
                order = [c for c in order if c != base]
            else:
                base, order = order[0], order[1:]
            tower = [base]
            for c in order:
                out.append(self._goal("place", c, base, arm, ins, released_by))
                base = c
                tower.append(c)
            self.notes.append(f"[s{ins.sentence}] tower, bottom first: {', '.join(tower)}")
        elif k == "unstack":
            moved: list[str] = []
            for c in objs:
                if self.world.get(c).arrives_at_ms is not None:
                    continue
                above = self._column_from(c)
                for x in reversed(above):
                    if x not in moved and self.support.get(x) != TABLE:
                        moved.append(x)
            for x in moved:
                out.append(self._goal("place", x, TABLE, arm, ins, released_by))
        elif k == "sort":
            out += self._sort(objs, arm, ins, released_by)
        self.mentioned.extend(objs)
        return out

    def _column_from(self, cube: str) -> list[str]:
        """``cube`` and the cubes resting on it, bottom up, in the supports the goals so far leave."""
        on_top = {v: k for k, v in self.support.items()}
        out = [cube]
        while out[-1] in on_top and len(out) <= len(self.support):
            out.append(on_top[out[-1]])
        return out

    def _goal(self, kind: str, cube: str, target: str | None, arm: str | None, ins: Instruction,
              released_by: str | None) -> int:
        conditional = self.world.get(cube).arrives_at_ms is not None
        if kind == "place" and target is not None:
            self.support[cube] = target
        elif kind == "hold":
            self.support[cube] = "held"
        self.goals.append({"id": f"g{len(self.goals)}", "kind": kind, "cube": cube, "target": target,
                           "arm": arm, "ins": ins, "conditional": conditional, "after": set(),
                           "released_by": released_by})
        return len(self.goals) - 1

    def _rule(self, pattern: Symbol, ins: Instruction, until: str | None) -> None:
        rid = f"r{len(self.rules)}"
        if pattern.kind == "arm":
            self.rules.append(Rule(rid, "any", None, None, (pattern["arm"],), ins.label, ins.sentences, until))
            return
        if pattern.group != ACTION:
            raise BadInstruction(f"never(...) needs an action or an arm, not '{pattern}'")
        obj = pattern.get("object")
        cubes = tuple(self.cubes_of(obj, arriving=True)) if isinstance(obj, Symbol) else None
        region = pattern.get("region")
        arm = pattern.get("arm")
        arms = (arm,) if arm else None
        if pattern.kind == "pick":
            self.rules.append(Rule(rid, "pick", cubes, None, arms, ins.label, ins.sentences, until))
            if cubes and arm is None and until is None:
                # "Don't touch the green one. Sort the other two": cubes left alone for good are
                # mentioned, so "the rest" does not include them.
                self.mentioned.extend(c for c in cubes if c not in self.mentioned)
        elif pattern.kind in ("place", "stack"):
            targets = (self.target_of(region),) if isinstance(region, Symbol) else None
            self.rules.append(Rule(rid, "place", cubes, targets, arms, ins.label, ins.sentences, until))
        else:  # never unstack / sort X: never pick X
            self.rules.append(Rule(rid, "pick", cubes, None, arms, ins.label, ins.sentences, until))

    def _condition(self, state: Symbol, ins: Instruction) -> str:
        if state.kind != "state":
            raise BadInstruction(f"until(...) waits for a state, not '{state}'")
        cubes = self.cubes_of(state["object"], arriving=True)
        target = self.target_of(state["region"])
        cid = f"c{len(self.conditions)}"
        if not cubes:
            raise BadInstruction(f"'{state}' names no cube")
        if target in cubes:
            raise BadInstruction(f"'{state}': a cube cannot be on itself")
        self.conditions.append(Condition(cid, tuple(cubes), target, ins.label, ins.sentences))
        return cid

    def _tower_order(self, cubes: Sequence[str]) -> list[str]:
        w, f = self.world, self.world.facts
        present = [c for c in cubes if w.get(c).arrives_at_ms is None]
        if not present:
            return list(cubes)
        stacks = [f.stack(c) for c in present]
        own = [s for s in stacks if all(x in cubes for x in s) and len(s) > 1]
        if own:
            base = max(own, key=len)
            rest = [c for c in cubes if c not in base]
        else:
            cx = sum(w.get(c).position[0] for c in present) / len(present)
            cy = sum(w.get(c).position[1] for c in present) / len(present)
            bottom = min(present, key=lambda c: (c in self.protected, math.hypot(w.get(c).position[0] - cx,
                                                                              w.get(c).position[1] - cy), c))
            base = [bottom]
            rest = [c for c in cubes if c != bottom]
        b = w.get(base[0]).position
        rest.sort(key=lambda c: (c in self.protected,
                                 math.hypot(w.get(c).position[0] - b[0], w.get(c).position[1] - b[1]), c))
        return list(base) + rest

    def _sort(self, cubes: Sequence[str], arm: str | None, ins: Instruction, released_by: str | None) -> list[int]:
        w = self.world
        bins = sorted(w.bins, key=lambda b: (-b.position[1], b.id))
        if not bins:
            raise BadInstruction("there is no bin to sort into")
        colours: dict[str, list[str]] = {}
        for c in cubes:
            colours.setdefault(w.get(c).color or "", []).append(c)
        ranked = sorted(colours, key=lambda col: (-sum(w.get(c).position[1] for c in colours[col])
                                                  / len(colours[col]), col))
        out = []
        for col, b in zip(ranked, bins):
            for c in colours[col]:
                out.append(self._goal("place", c, b.id, arm, ins, released_by))
            self.notes.append(f"[s{ins.sentence}] sort: {col} cubes go to {b.id}")
        return out


def _protected_cubes(world: World, instructions: Sequence[Instruction]) -> set[str]:
    """Cubes that a ``never(place(..., region=on(X)))`` rule keeps free for good."""
    out = set()
    for ins in instructions:
        sym = ins.symbol
        if sym.kind != "never" or sym["rule"].kind != "place":
            continue
        region = sym["rule"].get("region")
        ref = region.get("ref") if isinstance(region, Symbol) and region.kind == "on" else None
        if isinstance(ref, Symbol) and ref.kind == "object" and ref.id in world and world.get(ref.id).is_cube:
            out.add(ref.id)
    return out


def _canonical(world: World, ids: Iterable[str]) -> list[str]:
    """Left to right (larger y first), then far to near, then id."""
    return sorted(ids, key=lambda i: (-round(world.get(i).position[1], 3), -round(world.get(i).position[0], 3), i))


def build_task(world: World, instructions: Sequence[Instruction], phrases: dict[Symbol, str] | None = None,
               sentences: dict[int, str] | None = None) -> Task:
    """Resolve instructions in ``world`` into goals, rules and orderings.

    ``phrases`` maps symbols to the phrase text that produced them, for messages
    about missing objects.
    """
    b = _Builder(world, phrases, _protected_cubes(world, instructions))
    earlier: list[int] = []
    for ins in instructions:
        gs = b.add(ins)
        if not gs:
            continue
        if b.groups and b.groups[-1][0] == ins.sentence:
            b.groups[-1][1].extend(gs)
            prev = list(b.groups[-2][1]) if len(b.groups) > 1 else []
        else:
            prev = list(b.groups[-1][1]) if b.groups else []
            b.groups.append((ins.sentence, list(gs), ins.markers))
        before_this = [g for g in earlier if b.goals[g]["ins"].sentence != ins.sentence]
        if "then" in ins.markers:
            _order(b, prev, gs)
        if "finally" in ins.markers:
            _order(b, before_this, gs)
        if "before" in ins.markers:
            _order(b, gs, prev)
        if "first" in ins.markers:
            _order(b, gs, before_this)
        earlier += gs
    goals = _finish(b)
    return Task(world, tuple(goals), tuple(b.rules), tuple(b.conditions), tuple(b.notes), dict(sentences or {}))


def _order(b: _Builder, before: Sequence[int], after: Sequence[int]) -> None:
    for gi in after:
        b.goals[gi]["after"].update(b.goals[j]["id"] for j in before if j != gi)


def _effective_order(b: _Builder) -> list[int]:
    """Goals in an order that respects every explicit 'after', text order breaking ties."""
    ids = {g["id"]: i for i, g in enumerate(b.goals)}
    pending = list(range(len(b.goals)))
    done: list[int] = []
    placed: set[str] = set()
    while pending:
        for gi in pending:
            if all(a in placed or a not in ids for a in b.goals[gi]["after"]):
                break
        else:  # a cycle of explicit orders: text order, and the synthesizer will report the conflict
            gi = pending[0]
        pending.remove(gi)
        done.append(gi)
        placed.add(b.goals[gi]["id"])
    return done


def _finish(b: _Builder) -> list[Goal]:
    w = b.world
    order = _effective_order(b)
    last_of: dict[str, int] = {}
    prev_of: dict[int, int] = {}
    for gi in order:
        cube = b.goals[gi]["cube"]
        if cube in last_of:
            prev_of[gi] = last_of[cube]
            b.goals[gi]["after"].add(b.goals[last_of[cube]]["id"])
        last_of[cube] = gi
    # Arms, in effective order, so a goal can continue with the arm holding its cube;
    # an arm the words rule out for good ("don't use your left hand") is never chosen.
    forbidden = {r.arms[0] for r in b.rules if r.action == "any" and r.until is None and r.arms}

    def banned_for(cube: str) -> set[str]:
        """Arms a lasting rule forbids to pick this cube ("keep your right hand off the red ones")."""
        return forbidden | {a for r in b.rules if r.action in ("pick", "any") and r.until is None and r.arms
                            and r.targets is None and (r.cubes is None or cube in r.cubes) for a in r.arms}
    position: dict[str, tuple[float, float, float]] = {c.id: c.position for c in w.cubes}
    for gi in order:
        g = b.goals[gi]
        cube = g["cube"]
        if g["arm"] is None:
            prev = b.goals[prev_of[gi]] if gi in prev_of else None
            if prev is not None and prev["kind"] == "hold":
                g["arm"] = prev["arm"]
            elif w.get(cube).held_by and gi not in prev_of:
                g["arm"] = w.get(cube).held_by
            else:
                g["arm"] = _choose_arm(w, position[cube], _target_position(w, g["target"], position), cube,
                                       g["ins"].label, banned_for(cube))
                b.notes.append(f"{g['ins'].label.split(' ')[0]} {cube}: {g['arm']} arm "
                               f"(reaches {cube} and {g['target'] or 'hold'}, nearer the destination)")
        else:
            prev = b.goals[prev_of[gi]] if gi in prev_of else None
            in_hand = (prev["kind"] == "hold" and prev["arm"] == g["arm"]) if prev is not None \
                else w.get(cube).held_by == g["arm"]
            _check_named_arm(g["arm"], None if in_hand else position[cube], _target_position(w, g["target"], position), cube,
                             g["target"], g["ins"].label)
        if g["target"] is not None:
            position[cube] = _target_position(w, g["target"], position) or position[cube]
    goals = []
    for gi, g in enumerate(b.goals):
        ins: Instruction = g["ins"]
        goals.append(Goal(g["id"], g["kind"], g["cube"], g["target"], g["arm"], ins.label, ins.sentences,
                          g["conditional"], last_of[g["cube"]] == gi, tuple(sorted(g["after"])),
                          g["released_by"]))
    return goals


def _target_position(world: World, target: str | None, position: dict) -> tuple[float, float, float] | None:
    if target is None:
        return None
    if target == TABLE:
        return None
    if target in position:
        return position[target]
    return world.get(target).position


def _check_named_arm(arm: str, at: Sequence[float] | None, dest: Sequence[float] | None, cube: str,
                     target: str | None, label: str) -> None:
    """An arm the speaker named is taken at its word, so it must reach both ends of the move."""
    if at is not None and not arm_reaches(arm, at):
        raise ArmOutOfReach(f"{label}: the {arm} arm cannot reach {cube}")
    if dest is not None and not arm_reaches(arm, dest):
        raise ArmOutOfReach(f"{label}: the {arm} arm cannot reach {target}")


def _choose_arm(world: World, at: Sequence[float], dest: Sequence[float] | None, cube: str, label: str,
                forbidden: set[str] | frozenset[str] = frozenset()) -> str:
    def side(p: Sequence[float]) -> str:
        return "left" if p[1] >= 0 else "right"
    prefs = [side(dest)] if dest is not None else []
    prefs += [side(at)] + list(ARMS)
    prefs = [a for a in prefs if a not in forbidden] + [a for a in prefs if a in forbidden]
    for a in dict.fromkeys(prefs):
        if arm_reaches(a, at) and (dest is None or arm_reaches(a, dest)):
            return a
    raise HandoverNeeded(f"{label}: no arm reaches both {cube} and its destination; "
                         "handing cubes between arms is not supported yet")
