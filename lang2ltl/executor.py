"""The symbolic executor: run a controller against the symbolic environment of the contracts.

The symbolic environment (README, "The symbolic environment") is deterministic
and fair: every action the controller requests completes at the next step,
nothing fails, cubes present at the start are there from the first step, and
arriving cubes are sensed in the order of their ``arrives_at_ms``, one per step
once no arm has a pending action (a request not completed yet; a completed
request the arm still holds is not pending). The run stops at the first point where every
system goal has been met since the last change of any cube's support and one
more full round of goals changes nothing, or after 20 steps per cube.

It yields the ACTIONS list (new requests, one controller step = one ``step``,
left arm first) and the final state. ``place_on_table`` without a position gets
one by the contracts' rule (the cube's start if free, else the nearest free spot
on a 6 cm grid on the arm's side).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Protocol

from ltl.formula import evaluate

from .actions import Action
from .compiler import ABSENT, CompiledTask, RobotModel
from .world import TABLE, World

#: Steps allowed per cube before the run is cut off (covers "keep doing" instructions).
STEPS_PER_CUBE = 20


class Controller(Protocol):
    def reset(self, inputs: Mapping[str, bool | int]) -> dict[str, bool | int]: ...
    def step(self, inputs: Mapping[str, bool | int]) -> dict[str, bool | int]: ...


@dataclass(frozen=True)
class SymbolicRun:
    """What the symbolic environment predicts."""

    actions: tuple[Action, ...]
    final_state: dict[str, str]
    steps: int
    stopped: str                     # "goals" or "bound"
    trace: tuple[dict[str, bool | int], ...] = field(default=(), repr=False)

    def to_json(self) -> dict[str, Any]:
        return {"actions": [a.to_json() for a in self.actions], "final_state": dict(self.final_state),
                "steps": self.steps, "stopped": self.stopped}


def supports(model: RobotModel, world: World, valuation: Mapping[str, bool | int]) -> dict[str, str]:
    """Final-state mapping of the cubes that exist in ``valuation`` (absent ones left out)."""
    out = {}
    for cm in model.cubes:
        if cm.var is None:
            if world.get(cm.cube).arrives_at_ms is None:
                out[cm.cube] = cm.values[0]
            continue
        value = cm.values[int(valuation[cm.var])]
        if value != ABSENT:
            out[cm.cube] = value
    return out


class _Positions:
    """Table-top positions as the symbolic run moves cubes, for the place_on_table rule."""

    def __init__(self, world: World):
        self.world = world
        self.pos = {c.id: c.position for c in world.cubes}

    def table_spot(self, cube: str, arm: str, state: Mapping[str, str]) -> tuple[float, float, float]:
        from sim.layout import default_table_position  # pure geometry, shared with the simulator
        occupied = [self.pos[c][:2] for c, s in state.items() if s == TABLE and c != cube]
        return default_table_position(self.world, cube, arm, occupied)

    def moved(self, cube: str, support: str, spot: tuple[float, float, float] | None) -> None:
        if spot is not None:
            self.pos[cube] = spot
        elif support not in (TABLE,) and not support.startswith("held:") and support in self.pos:
            x, y, z = self.pos[support]
            self.pos[cube] = (x, y, z + self.world.get(cube).size)
        elif support in self.world and self.world.get(support).is_bin:
            self.pos[cube] = self.world.get(support).position


def run_symbolic(compiled: CompiledTask, controller: Controller, max_steps: int | None = None,
                 arrivals: int | None = None) -> SymbolicRun:
    """Drive ``controller`` with the symbolic environment until the goals settle.

    ``arrivals`` caps how many of the declared arriving cubes arrive (in their
    order); ``lang2ltl run`` predicts with the number that arrived in the episode.
    """
    model, world, spec = compiled.model, compiled.task.world, compiled.spec
    n_cubes = max(1, len(world.cubes))
    bound = max_steps if max_steps is not None else STEPS_PER_CUBE * n_cubes
    goals = [c.formula for c in spec.sys_liveness]

    inputs: dict[str, bool | int] = {}
    for am in model.arms:
        inputs[am.done_var] = False
        if am.lost_var:
            inputs[am.lost_var] = False
    if model.arrived_var:
        inputs[model.arrived_var] = 0
    outputs = controller.reset(dict(inputs))
    val: dict[str, bool | int] = {**inputs, **outputs}
    trace = [dict(val)]
    actions: list[Action] = []
    positions = _Positions(world)
    state = supports(model, world, val)
    _record(model, val, {am.act_var: 0 for am in model.arms}, 0, state, positions, actions)

    met: set[int] = set()
    rounds_clean = 0
    stopped = "bound"
    step = 0
    while step < bound:
        met |= {i for i, g in enumerate(goals) if evaluate(g, lambda v: _value(val, v))}
        if len(met) == len(goals):
            rounds_clean += 1
            met = set()
            if rounds_clean >= 2:
                stopped = "goals"
                break
        step += 1
        nxt: dict[str, bool | int] = {}
        idle = True
        for am in model.arms:
            busy = int(val[am.act_var]) != 0
            idle &= not busy or bool(val[am.done_var])  # a completed request the arm still holds is not pending
            nxt[am.done_var] = busy
            if am.lost_var:
                nxt[am.lost_var] = False
        if model.arrived_var:
            arrived = int(val[model.arrived_var])
            limit = len(model.arrivals) if arrivals is None else min(arrivals, len(model.arrivals))
            nxt[model.arrived_var] = arrived + 1 if idle and arrived < limit else arrived
        prev = val
        outputs = controller.step(dict(nxt))
        val = {**nxt, **outputs}
        trace.append(dict(val))
        new_state = supports(model, world, val)
        if new_state != state:
            rounds_clean = 0
            met = set()
        for cube, support in new_state.items():
            if state.get(cube) != support:
                positions.moved(cube, support, None if support != TABLE else positions.pos.get(cube))
        state = new_state
        _record(model, val, prev, step, state, positions, actions)
    return SymbolicRun(tuple(actions), supports(model, world, val), step, stopped, tuple(trace))


def _value(val: Mapping[str, bool | int], node) -> bool | int:
    name = getattr(node, "name")
    if getattr(node, "primed", False):
        raise ValueError("liveness with primed variables is not evaluated by the symbolic executor")
    return val[name]


def _record(model: RobotModel, val: Mapping[str, bool | int], prev: Mapping[str, bool | int], step: int,
            state: Mapping[str, str], positions: _Positions, actions: list[Action]) -> None:
    """Append the actions newly requested at ``step`` (an arm going from idle to an action)."""
    for am in sorted(model.arms, key=lambda a: a.arm != "left"):
        now, before = int(val[am.act_var]), int(prev[am.act_var])
        if now == 0 or before != 0:
            continue
        kind, arg = am.actions[now]
        if kind == "pick":
            actions.append(Action("pick", am.arm, arg, step=step))
            continue
        held = next((c for c, s in state.items() if s == f"held:{am.arm}"), None)
        if held is None:
            held = next((c for c, s in supports(model, positions.world, prev).items() if s == f"held:{am.arm}"), None)
        if arg == TABLE:
            spot = positions.table_spot(held, am.arm, state)
            positions.pos[held] = spot
            actions.append(Action("place_on_table", am.arm, held, position=spot, step=step))
        elif positions.world.get(arg).is_bin:
            actions.append(Action("place_in", am.arm, held, target=arg, step=step))
        else:
            actions.append(Action("place_on", am.arm, held, target=arg, step=step))
