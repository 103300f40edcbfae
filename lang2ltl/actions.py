"""ACTIONS: the robot-level action list shared by ``plan`` output and ``simulate`` input.

JSON form (README, "ACTIONS")::

    [{"action": "pick", "object": "r1", "arm": "left", "step": 0},
     {"action": "place_in", "object": "r1", "target": "left_bin", "arm": "left", "step": 1},
     {"action": "place_on", "object": "b1", "target": "r2", "arm": "right"},
     {"action": "place_on_table", "object": "b1", "position": [0.0, 0.0, 0.02], "arm": "right"},
     {"action": "home", "arm": "left"}]

Actions of one controller step carry the same ``step`` and are listed left arm first.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable

from .errors import BadInput
from .world import ARMS, UnknownObject, World

ACTION_KINDS = ("pick", "place_in", "place_on", "place_on_table", "home")


class BadAction(BadInput):
    """An ACTIONS entry that is malformed or names something the world lacks."""


@dataclass(frozen=True)
class Action:
    """One skill invocation for one arm."""

    action: str
    arm: str
    object: str | None = None
    target: str | None = None
    position: tuple[float, float, float] | None = None
    step: int | None = None

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"action": self.action}
        if self.object is not None:
            out["object"] = self.object
        if self.target is not None:
            out["target"] = self.target
        if self.position is not None:
            out["position"] = [round(v, 6) for v in self.position]
        out["arm"] = self.arm
        if self.step is not None:
            out["step"] = self.step
        return out

    def describe(self) -> str:
        """Short human text: ``left arm: place_in r1 -> left_bin``."""
        what = self.action
        if self.object:
            what += f" {self.object}"
        if self.target:
            what += f" -> {self.target}"
        elif self.position is not None:
            what += " -> table ({:.2f}, {:.2f})".format(*self.position[:2])
        return f"{self.arm} arm: {what}"


def parse_action(raw: Any, index: int = 0, world: World | None = None, source: str = "<actions>") -> Action:
    """Validate one ACTIONS entry; with a world, check that the ids exist and have the right type."""
    where = f"{source}: action {index}"
    if not isinstance(raw, dict):
        raise BadAction(f"{where}: each action is a JSON object")
    allowed = {"action", "object", "target", "position", "arm", "step"}
    extra = set(raw) - allowed
    if extra:
        raise BadAction(f"{where}: unknown field '{sorted(extra)[0]}'")
    kind = raw.get("action")
    if kind not in ACTION_KINDS:
        raise BadAction(f"{where}: 'action' must be one of {', '.join(ACTION_KINDS)}, not {kind!r}")
    arm = raw.get("arm")
    if arm not in ARMS:
        raise BadAction(f"{where}: 'arm' must be 'left' or 'right', not {arm!r}")
    obj = raw.get("object")
    target = raw.get("target")
    pos = raw.get("position")
    step = raw.get("step")
    if kind != "home" and not isinstance(obj, str):
        raise BadAction(f"{where}: {kind} needs an 'object' id")
    if kind in ("place_in", "place_on") and not isinstance(target, str):
        raise BadAction(f"{where}: {kind} needs a 'target' id")
    if pos is not None:
        if kind != "place_on_table":
            raise BadAction(f"{where}: only place_on_table takes a 'position'")
        if (not isinstance(pos, list) or len(pos) != 3
                or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in pos)):
            raise BadAction(f"{where}: 'position' must be three numbers [x, y, z] in meters")
        pos = (float(pos[0]), float(pos[1]), float(pos[2]))
    if step is not None and (not isinstance(step, int) or isinstance(step, bool) or step < 0):
        raise BadAction(f"{where}: 'step' must be a non-negative integer")
    if world is not None:
        if obj is not None:
            if obj not in world:
                raise UnknownObject(obj, known=[c.id for c in world.cubes], where=where)
            if not world.get(obj).is_cube:
                raise BadAction(f"{where}: '{obj}' is a {world.get(obj).type}, not a cube")
        if target is not None:
            if target not in world:
                raise UnknownObject(target, known=world.ids, where=where)
            want = "bin" if kind == "place_in" else "cube"
            if world.get(target).type != want:
                raise BadAction(f"{where}: {kind} target '{target}' is not a {want}")
            if target == obj:
                raise BadAction(f"{where}: cannot place '{obj}' on itself")
    return Action(kind, arm, obj, target, pos, step)


def parse_actions(raw: Any, world: World | None = None, source: str = "<actions>") -> list[Action]:
    """Validate an ACTIONS list."""
    if not isinstance(raw, list):
        raise BadAction(f"{source}: ACTIONS is a JSON list of actions")
    return [parse_action(a, i, world, source) for i, a in enumerate(raw)]


def actions_to_json(actions: Iterable[Action]) -> list[dict[str, Any]]:
    return [a.to_json() for a in actions]
