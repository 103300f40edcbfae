"""Scripted arrivals and faults, and the events a session reports.

Arrivals come from the world file: a cube with ``arrives_at_ms`` waits parked
outside the workspace (:data:`sim.scene.PARK_ORIGIN`) and is set down at its
``position`` at that simulated time (at the first control step boundary at or
after it). If its spot is occupied then, it goes to the nearest free spot by
:func:`sim.layout.default_table_position` and the event says so.

Faults JSON (``--faults FILE``) is a list of objects:

``{"at_ms": 4000, "kind": "release", "arm": "left"}``
    At 4 s, force the left gripper open: a held cube drops. Without ``at_ms``,
    or with ``"trigger": "transit"``, the release happens halfway through the
    next planned transit the arm makes while holding a cube (after ``at_ms``
    when both are given), which does not depend on timing.
``{"at_ms": 9000, "kind": "knock", "object": "r2"}``
    At 9 s, knock cube r2: its velocity is set to ``velocity`` [m/s], by default
    0.6 m/s horizontally away from the table centre line plus 0.4 m/s up, which
    moves it about 5 cm. A large ``velocity`` such as ``[0, 3, 2]`` throws it
    off the table, and the cube becomes ``lost``.

Events (:class:`Event`) are what happened, in order: ``arrival``, ``fault``,
``grasp_lost``, ``cube_lost`` and ``assist`` (an idle arm moved home to make room). ``SimSession.drain_events`` returns those since
the last call; the report lists them all.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from lang2ltl.errors import BadInput
from lang2ltl.io import load_json_file
from lang2ltl.world import ARMS, UnknownObject, World

FAULT_KINDS = ("release", "knock")
EVENT_KINDS = ("arrival", "fault", "grasp_lost", "cube_lost", "assist")
#: Default knock: horizontal speed away from the centre line and upward speed [m/s].
KNOCK_SPEED = (0.6, 0.4)


class BadFaults(BadInput):
    """A malformed faults file (exit code 2)."""


@dataclass(frozen=True)
class Fault:
    """One scripted fault. ``at_ms`` None with ``trigger="transit"`` means the next holding transit."""

    kind: str
    at_ms: float | None = None
    arm: str | None = None
    object: str | None = None
    trigger: str = "time"                   # "time" or "transit"
    velocity: tuple[float, float, float] | None = None

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"kind": self.kind}
        if self.at_ms is not None:
            out["at_ms"] = self.at_ms
        if self.arm:
            out["arm"] = self.arm
        if self.object:
            out["object"] = self.object
        if self.trigger != "time":
            out["trigger"] = self.trigger
        if self.velocity is not None:
            out["velocity"] = list(self.velocity)
        return out


@dataclass(frozen=True)
class Event:
    """Something that happened in the episode at simulated time ``at_ms``."""

    kind: str
    at_ms: float
    object: str | None = None
    arm: str | None = None
    detail: str = ""
    fault: Fault | None = field(default=None, compare=False)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"kind": self.kind, "at_ms": round(self.at_ms, 1)}
        if self.object:
            out["object"] = self.object
        if self.arm:
            out["arm"] = self.arm
        if self.fault is not None:
            out["fault"] = self.fault.to_json()
        if self.detail:
            out["detail"] = self.detail
        return out


def parse_faults(raw: Any, world: World | None = None, source: str = "<faults>") -> list[Fault]:
    """Validate a faults list (see the module docstring); errors are one-line :class:`BadFaults`."""
    if not isinstance(raw, list):
        raise BadFaults(f"{source}: faults are a JSON list of objects")
    out = []
    for i, f in enumerate(raw):
        where = f"{source}: fault {i}"
        if not isinstance(f, dict):
            raise BadFaults(f"{where}: each fault is a JSON object")
        extra = set(f) - {"kind", "at_ms", "arm", "object", "trigger", "velocity"}
        if extra:
            raise BadFaults(f"{where}: unknown field '{sorted(extra)[0]}'")
        kind = f.get("kind")
        if kind not in FAULT_KINDS:
            raise BadFaults(f"{where}: 'kind' must be one of {', '.join(FAULT_KINDS)}, not {kind!r}")
        at = f.get("at_ms")
        if at is not None and (not isinstance(at, (int, float)) or isinstance(at, bool)
                               or not math.isfinite(at) or at < 0):
            raise BadFaults(f"{where}: 'at_ms' must be a non-negative time in ms")
        trigger = f.get("trigger", "time" if at is not None else "transit")
        if trigger not in ("time", "transit"):
            raise BadFaults(f"{where}: 'trigger' must be 'time' or 'transit'")
        if kind == "release":
            arm = f.get("arm")
            if arm not in ARMS:
                raise BadFaults(f"{where}: a release needs 'arm' left or right, not {arm!r}")
            if "object" in f or "velocity" in f:
                raise BadFaults(f"{where}: a release takes 'arm' only")
            out.append(Fault("release", None if at is None else float(at), arm=arm, trigger=trigger))
        else:
            obj = f.get("object")
            if not isinstance(obj, str):
                raise BadFaults(f"{where}: a knock needs an 'object' cube id")
            if world is not None:
                if obj not in world:
                    raise UnknownObject(obj, known=[c.id for c in world.cubes], where=where)
                if not world.get(obj).is_cube:
                    raise BadFaults(f"{where}: '{obj}' is not a cube")
            if trigger != "time" or at is None:
                raise BadFaults(f"{where}: a knock needs 'at_ms'")
            vel = f.get("velocity")
            if vel is not None:
                if (not isinstance(vel, list) or len(vel) != 3
                        or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in vel)):
                    raise BadFaults(f"{where}: 'velocity' must be three numbers [vx, vy, vz] in m/s")
                vel = (float(vel[0]), float(vel[1]), float(vel[2]))
            if "arm" in f:
                raise BadFaults(f"{where}: a knock takes 'object', not 'arm'")
            out.append(Fault("knock", float(at), object=obj, velocity=vel))
    return out


def load_faults(path: str, world: World | None = None) -> list[Fault]:
    """Load and validate a faults file."""
    return parse_faults(load_json_file(path, what="faults file"), world, str(path))


def knock_velocity(fault: Fault, position: tuple[float, float, float] | list[float]) -> tuple[float, float, float]:
    """The velocity [m/s] a knock gives a cube at ``position`` (CONTRACTS frame)."""
    if fault.velocity is not None:
        return fault.velocity
    side = 1.0 if position[1] >= 0 else -1.0
    return (0.0, side * KNOCK_SPEED[0], KNOCK_SPEED[1])
