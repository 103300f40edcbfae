"""Skills: pick, place_in, place_on, place_on_table and home, on the real simulated arms.

Each skill is a generator over a :class:`sim.context.SkillContext`: it computes
IK and plans, sets its arm's joint targets and gripper, and ``yield``\\ s once per
control step while the session advances the physics. It *returns* (through
``StopIteration``) an :class:`Outcome`; the session wraps it in a
:class:`SkillResult` with timings. Ordinary failures are outcomes, never
exceptions.

Motion of a pick::

    transit (OMPL) -> pre-grasp 10 cm above -> open -> descend (straight) ->
    close -> verify both finger pads touch the cube -> lift (straight)

and of a place: transit to 10 cm above the release pose, descend, open,
retreat straight up, verify where the cube came to rest. A failed grasp
reopens, backs off and retries up to ``grasp_retries`` times. Only when
``weld_fallback`` is enabled does a grasp that friction could not make fall back
on a weld constraint; each use is counted in the report.

Failures (``SkillResult.failure``):

=================  ==============================================================
planning_failed    start or goal in collision, or the planner gave up
planning_timeout   no collision-free path within the planning time limit
ik_failed          no collision-free top-down IK solution for a grasp/place pose
unreachable        the position is outside the arm's reachable region
target_blocked     a cube on top of the one to pick, an occupied spot, a straight
                   approach that would collide
grasp_failed       the pads do not both touch the cube after all retries
grasp_lost         the cube left the gripper while moving (slip, forced release)
object_missing     the cube has not arrived, or is lost
object_held        the other arm holds the cube
hand_full          the arm already holds a cube
not_holding        a place for a cube the arm does not hold
target_held        placing onto a cube that an arm holds
place_failed       the cube did not come to rest where it was put
=================  ==============================================================
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any, Generator

import numpy as np

from lang2ltl.actions import Action
from lang2ltl.world import ARMS

from .context import CLOSE, NOMINAL, NOMINAL_YAW, OPEN, SkillContext
from .geometry import REACH, can_reach, inside_footprint
from .ik import IkResult, grasp_yaws
from .layout import default_table_position
from .planning import HeldCube, straight_segment, time_parameterize
from .geometry import BIN_FLOOR_THICKNESS
from .scene import from_sim, to_sim

logger = logging.getLogger(__name__)

FAILURES = ("planning_failed", "planning_timeout", "ik_failed", "unreachable", "target_blocked",
            "grasp_failed", "grasp_lost", "object_missing", "object_held", "hand_full", "not_holding",
            "target_held", "place_failed", "interrupted")

#: Grip site above the cube centre at the grasp [m]: the pads then span the upper 2.8 cm of a
#: 4 cm cube and the fingertips stay 8 mm above the table.
GRASP_DZ = 0.002
#: Lowest grip site above the cube's support at a grasp [m]: the fingertips reach 14 mm
#: below the site, so this keeps them 8 mm off the table for any cube size.
MIN_GRASP_HEIGHT = 0.022
#: Height of the approach above a grasp or release pose [m].
APPROACH = 0.10
#: Gap between a placed cube's bottom and its support at release [m].
RELEASE_GAP = {"cube": 0.004, "table": 0.004, "bin": 0.012}
#: Speed fraction for straight segments (descend/lift) and for transits.
STRAIGHT_SPEED = 0.35
TRANSIT_SPEED = 1.0
#: Control steps to close / open the gripper.
CLOSE_STEPS = 14
OPEN_STEPS = 8
#: A held cube that strays this far from its grasp pose has been lost [m].
LOST_DISTANCE = 0.02
#: Joint error that counts as arrived [rad] and the longest wait for it [steps].
SETTLE_TOL = 0.012
SETTLE_STEPS = 30

Steps = Generator[None, None, Any]


@dataclass(frozen=True)
class SkillResult:
    """The result of one action.

    Attributes:
        action: the action executed.
        ok: True on success.
        failure: a name from :data:`FAILURES` when not ``ok``.
        detail: one line for people.
        wall_ms: wall-clock time of the skill [ms].
        sim_ms: simulated time of the skill [ms].
        planning_ms: OMPL time of its transit motions (straight segments excluded) [ms].
        ik_ms: IK time [ms].
        retries: grasp retries used.
        weld: whether the weld fallback was used.
        started_ms: simulated time at the start [ms].
        transit_planning_ms: OMPL time of each transit motion [ms].
    """

    action: Action
    ok: bool
    failure: str | None = None
    detail: str = ""
    wall_ms: float = 0.0
    sim_ms: float = 0.0
    planning_ms: float = 0.0
    ik_ms: float = 0.0
    retries: int = 0
    weld: bool = False
    started_ms: float = 0.0
    transit_planning_ms: tuple[float, ...] = ()

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"action": self.action.to_json(), "ok": self.ok}
        if self.failure:
            out["failure"] = self.failure
        if self.detail:
            out["detail"] = self.detail
        out.update({"started_ms": round(self.started_ms, 1), "sim_ms": round(self.sim_ms, 1),
                    "wall_ms": round(self.wall_ms, 1), "planning_ms": round(self.planning_ms, 2),
                    "ik_ms": round(self.ik_ms, 2)})
        if self.retries:
            out["retries"] = self.retries
        if self.weld:
            out["weld"] = True
        return out


@dataclass
class Outcome:
    """What a skill generator returns; timings are accumulated while it runs."""

    ok: bool = True
    failure: str | None = None
    detail: str = ""
    planning_ms: float = 0.0
    transit_planning_ms: list[float] = field(default_factory=list)
    ik_ms: float = 0.0
    retries: int = 0
    weld: bool = False

    def fail(self, failure: str, detail: str) -> "Outcome":
        self.ok, self.failure, self.detail = False, failure, detail
        return self


@dataclass(frozen=True)
class SkillConfig:
    """Skill parameters that a session passes through."""

    grasp_retries: int = 1
    weld_fallback: bool = False
    planning_timeout_s: float = 1.0


# ----------------------------------------------------------------------------- motion primitives
def _other(arm: str) -> str:
    return "right" if arm == "left" else "left"


def follow(ctx: SkillContext, arm: str, traj: np.ndarray, transit: bool = False) -> Steps:
    """Stream joint targets (N, 7) one per control step; returns False if a held cube was lost.

    A "release during the next transit while holding" fault fires halfway through
    a transit (``transit=True``) made while holding.
    """
    n = len(traj)
    holding = ctx.holding[arm] is not None
    for k, q in enumerate(traj):
        if transit and holding and ctx.release_on_transit[arm] and k >= n // 2:
            ctx.fire_transit_release(arm)
        ctx.command(arm, q)
        yield
        if holding and ctx.holding[arm] is None:  # the session's grasp monitor saw it go
            ctx.command(arm, ctx.arm_q(arm))
            return False
    return True


def settle(ctx: SkillContext, arm: str, tol: float = SETTLE_TOL, max_steps: int = SETTLE_STEPS) -> Steps:
    """Wait until the arm is within ``tol`` [rad] of its target (at most ``max_steps``)."""
    target = ctx.commands[arm].q
    for _ in range(max_steps):
        if float(np.max(np.abs(ctx.arm_q(arm) - target))) < tol:
            return True
        yield
    return False


def grip(ctx: SkillContext, arm: str, command: float, steps: int) -> Steps:
    """Command the gripper and wait ``steps`` control steps."""
    ctx.command(arm, gripper=command)
    for _ in range(steps):
        yield
    return None


def _transit(ctx: SkillContext, arm: str, q_goal: np.ndarray, out: Outcome, cfg: SkillConfig) -> Steps:
    """Plan with OMPL and follow; returns True on arrival (``out`` records failures)."""
    held = ctx.held[arm]
    res = ctx.planner.plan(arm, ctx.arm_q(arm), q_goal, ctx.base_qpos(), held=held,
                           timeout_s=cfg.planning_timeout_s)
    out.planning_ms += res.planning_ms
    out.transit_planning_ms.append(res.planning_ms)
    ctx.counters.planning_ms.append(res.planning_ms)
    if not res.ok:
        out.fail(res.failure or "planning_failed", res.detail)
        return False
    traj = time_parameterize(res.path, ctx.dt, TRANSIT_SPEED)
    kept = yield from follow(ctx, arm, traj, transit=True)
    if not kept:
        out.fail("grasp_lost", f"{held.cube if held else 'the cube'} dropped during the transit")
        return False
    yield from settle(ctx, arm)
    return True


def _straight(ctx: SkillContext, arm: str, waypoints: np.ndarray, speed: float = STRAIGHT_SPEED) -> Steps:
    traj = time_parameterize(waypoints, ctx.dt, speed)
    kept = yield from follow(ctx, arm, traj)
    return kept


# ----------------------------------------------------------------------------- pose search
@dataclass(frozen=True)
class Approach:
    """Joint waypoints from the pose 10 cm above down to the pose itself."""

    yaw: float
    pre_q: np.ndarray
    waypoints: np.ndarray


def _approach(ctx: SkillContext, arm: str, p_final: np.ndarray, yaws: list[float], out: Outcome,
              held: HeldCube | None, allowed_pairs: list[tuple[int, int]], allowed_geoms: list[int],
              rel_pos: np.ndarray | None = None) -> tuple[Approach | None, str, str]:
    """Find a collision-free pre-pose and straight descent to ``p_final`` (site or cube centre).

    With ``rel_pos`` (a held cube's offset in the site frame), ``p_final`` is where
    the *cube* must go and the site target is derived per yaw.
    Returns (approach, failure, detail); approach is None on failure.
    """
    from .ik import top_down_rotation
    checker = ctx.checker
    base = ctx.base_qpos()
    failure, detail = "ik_failed", "no collision-free top-down IK solution"
    for yaw in yaws:
        p_site = p_final if rel_pos is None else p_final - top_down_rotation(yaw) @ rel_pos
        p_pre = p_site + np.array([0.0, 0.0, APPROACH])
        checker.configure(arm, base, held)
        pre = ctx.solve_ik(arm, p_pre, yaw, seeds=[ctx.arm_q(arm), NOMINAL[arm]], is_valid=checker.is_valid)
        out.ik_ms += pre.elapsed_ms
        if not pre.ok:
            detail = f"pre-pose: {pre.reason}"
            continue
        checker.configure(arm, base, held, allowed_pairs=allowed_pairs, allowed_geoms=allowed_geoms)

        def solve(p: np.ndarray, seed: np.ndarray, yaw: float = yaw) -> IkResult:
            return ctx.solve_ik(arm, p, yaw, seeds=[seed], restarts=0)

        seg = straight_segment(solve, pre.q, p_pre, p_site, is_valid=checker.is_valid, describe=checker.describe)
        out.ik_ms += seg.ik_ms
        if seg.ok:
            return Approach(yaw, pre.q, seg.waypoints), "", ""
        failure, detail = seg.failure or "ik_failed", seg.detail
    return None, failure, detail


# ----------------------------------------------------------------------------- skills
def pick(ctx: SkillContext, arm: str, cube: str, cfg: SkillConfig) -> Steps:
    """Pick ``cube`` with ``arm`` by a top-down friction grasp."""
    out = Outcome()
    if cube in ctx.lost:
        return out.fail("object_missing", f"{cube} is lost (off the table)")
    if cube not in ctx.present:
        return out.fail("object_missing", f"{cube} has not arrived yet")
    if ctx.holding[arm] is not None:
        return out.fail("hand_full", f"the {arm} arm already holds {ctx.holding[arm]}")
    if ctx.holding[_other(arm)] == cube:
        return out.fail("object_held", f"the {_other(arm)} arm holds {cube}")
    top = ctx.cube_on_top_of(cube)
    if top is not None:
        return out.fail("target_blocked", f"{top} is on top of {cube}")
    pos_w = ctx.cube_world(cube)
    if not can_reach(arm, pos_w, margin=0.02):
        return out.fail("unreachable", f"{cube} at ({pos_w[0]:.2f}, {pos_w[1]:.2f}) is outside the reach of the "
                                       f"{REACH[arm].describe()}")
    attempts = 0
    while True:
        p_cube, _ = ctx.cube_pose(cube)
        size = ctx.index.cube_size[cube]
        bottom = p_cube[2] - size / 2
        p_grasp = p_cube + np.array([0.0, 0.0, max(GRASP_DZ, bottom + MIN_GRASP_HEIGHT - p_cube[2])])
        finger_pairs = [(f, g) for f in ctx.index.arms[arm].geom_ids for g in ctx.index.cube_geoms[cube]]
        yaws = grasp_yaws(ctx.cube_yaw(cube), NOMINAL_YAW[arm])
        app, failure, detail = _approach(ctx, arm, p_grasp, yaws, out, None, finger_pairs, [])
        if app is None and failure == "target_blocked":
            app = _off_centre_approach(ctx, arm, cube, p_grasp, yaws, out, finger_pairs)
        if app is None:
            return out.fail(failure, f"grasp of {cube}: {detail}")
        ctx.command(arm, gripper=OPEN)
        if attempts == 0 or float(np.max(np.abs(ctx.arm_q(arm) - app.pre_q))) > 0.05:
            arrived = yield from _transit(ctx, arm, app.pre_q, out, cfg)
            if not arrived:
                return out
        if ctx.finger_opening(arm) < 0.035:
            yield from grip(ctx, arm, OPEN, OPEN_STEPS)
        yield from _straight(ctx, arm, app.waypoints)
        yield from settle(ctx, arm)
        yield from grip(ctx, arm, CLOSE, CLOSE_STEPS)
        if ctx.pads_touch(arm, cube):
            break
        if attempts >= cfg.grasp_retries:
            if cfg.weld_fallback and _near_grip(ctx, arm, cube):
                ctx.attach_weld(arm, cube)
                out.weld = True
                ctx.counters.weld_fallback_uses += 1
                break
            yield from grip(ctx, arm, OPEN, OPEN_STEPS)
            yield from _straight(ctx, arm, app.waypoints[::-1])
            return out.fail("grasp_failed", f"the finger pads did not both touch {cube} after "
                                            f"{attempts + 1} attempt(s)")
        attempts += 1
        out.retries = attempts
        ctx.counters.grasp_retries += 1
        yield from grip(ctx, arm, OPEN, OPEN_STEPS)
        yield from _straight(ctx, arm, app.waypoints[::-1])
    ctx.holding[arm] = cube
    ctx.held[arm] = ctx.held_relative(arm, cube)
    kept = yield from _straight(ctx, arm, app.waypoints[::-1])
    if not kept:
        return out.fail("grasp_lost", f"{cube} slipped out while lifting")
    out.detail = f"picked {cube}" + (" (weld fallback)" if out.weld else "")
    return out


#: Shifts of the grasp centre along the closing axis [m] tried when a finger cannot get down beside a cube
#: (a cube near a bin wall or in its corner leaves a centimetre or two, and an open finger needs more).
OFF_CENTRE_SHIFTS = (0.010, 0.015)


def _off_centre_approach(ctx: SkillContext, arm: str, cube: str, p_grasp: np.ndarray, yaws: list[float],
                         out: Outcome, finger_pairs: list[tuple[int, int]]) -> Approach | None:
    """A grasp whose centre is shifted along the closing axis, away from what blocked a centred one: the far
    finger touches first and slides the cube toward the near one, which has come down in the narrow gap. A
    cube in a bin is shifted toward the bin's centre first. As in a centred descent the fingers may brush the
    cube. Whether the grasp then holds is physics, checked by the pads as always (README, known limitations:
    near a bin's corner it often does not)."""
    toward = None
    c = ctx.cube_world(cube)   # the CONTRACTS frame shares x and y with MuJoCo's
    for b in ctx.world.objects:
        if b.is_bin and inside_footprint(c, b):
            toward = np.array([b.position[0] - c[0], b.position[1] - c[1]])
    for shift in OFF_CENTRE_SHIFTS:
        for yaw in yaws:
            axis = np.array([math.cos(yaw), math.sin(yaw)])
            signs = (1.0, -1.0) if toward is None or float(axis @ toward) >= 0 else (-1.0, 1.0)
            for sign in signs:
                p = p_grasp + np.array([*(sign * shift * axis), 0.0])
                app, _, _ = _approach(ctx, arm, p, [yaw], out, None, finger_pairs, [])
                if app is not None:
                    return app
    return None


def _near_grip(ctx: SkillContext, arm: str, cube: str) -> bool:
    sp, _ = ctx.site_pose(arm)
    return float(np.linalg.norm(ctx.cube_pose(cube)[0] - sp)) < 0.03


def _release_and_retreat(ctx: SkillContext, arm: str, app: Approach) -> Steps:
    yield from settle(ctx, arm)
    yield from grip(ctx, arm, OPEN, OPEN_STEPS)
    cube = ctx.holding[arm]
    ctx.holding[arm] = None
    ctx.held[arm] = None
    ctx.release_weld(arm)
    yield from _straight(ctx, arm, app.waypoints[::-1], speed=STRAIGHT_SPEED * 1.5)
    for _ in range(4):  # let the cube come to rest
        yield
    return cube


def _place_yaws(ctx: SkillContext, arm: str, held: HeldCube, cube_yaw_target: float | None) -> list[float]:
    """Site yaws for a release; with ``cube_yaw_target`` the held cube's faces line up with it."""
    sp, sr = ctx.site_pose(arm)
    site_yaw = math.atan2(sr[1, 0], sr[0, 0])
    if cube_yaw_target is None:
        base = site_yaw
    else:
        rel_yaw = math.atan2(held.rel_rot[1, 0], held.rel_rot[0, 0])
        base = cube_yaw_target - rel_yaw
    return grasp_yaws(base, site_yaw)


def _place(ctx: SkillContext, arm: str, cube: str, p_cube: np.ndarray, kind: str,
           cube_yaw_target: float | None, allowed_geoms: list[int], cfg: SkillConfig,
           out: Outcome) -> Steps:
    """Carry the held ``cube`` so its centre ends at ``p_cube`` (MuJoCo frame), release, retreat."""
    held = ctx.held[arm]
    assert held is not None
    pos_w = from_sim(p_cube)
    if not can_reach(arm, pos_w, margin=0.02):
        return out.fail("unreachable", f"({pos_w[0]:.2f}, {pos_w[1]:.2f}, {pos_w[2]:.2f}) is outside the reach "
                                       f"of the {REACH[arm].describe()}")
    yaws = _place_yaws(ctx, arm, held, cube_yaw_target)
    cube_geoms = list(ctx.index.cube_geoms[cube])
    allowed_pairs = [(c, g) for c in cube_geoms for g in allowed_geoms]
    app, failure, detail = _approach(ctx, arm, p_cube, yaws, out, held, allowed_pairs, [], rel_pos=held.rel_pos)
    if app is None:
        return out.fail(failure, f"release of {cube}: {detail}")
    arrived = yield from _transit(ctx, arm, app.pre_q, out, cfg)
    if not arrived:
        return out
    kept = yield from _straight(ctx, arm, app.waypoints)
    if not kept:
        return out.fail("grasp_lost", f"{cube} slipped out while descending")
    yield from _release_and_retreat(ctx, arm, app)
    return out


def place_in(ctx: SkillContext, arm: str, cube: str, bin_id: str, cfg: SkillConfig) -> Steps:
    """Put the held ``cube`` into bin ``bin_id``, on a free cell of a 2x2 grid on its floor."""
    out = Outcome()
    if ctx.holding[arm] != cube:
        return out.fail("not_holding", f"the {arm} arm does not hold {cube}")
    b = ctx.world.get(bin_id)
    size = ctx.index.cube_size[cube]
    cell = _free_bin_cell(ctx, bin_id, cube)
    p = to_sim((cell[0], cell[1], b.position[2] + BIN_FLOOR_THICKNESS + size / 2 + RELEASE_GAP["bin"]))
    yield from _place(ctx, arm, cube, p, "bin", None, list(ctx.index.bin_geoms[bin_id]), cfg, out)
    if not out.ok:
        return out
    from .state import bin_containing
    inside = bin_containing(ctx.world, ctx.cube_world(cube))
    if inside != bin_id:
        return out.fail("place_failed", f"{cube} came to rest {'in ' + inside if inside else 'outside the bin'}")
    out.detail = f"{cube} in {bin_id}"
    return out


def _free_bin_cell(ctx: SkillContext, bin_id: str, cube: str) -> tuple[float, float]:
    from .state import bin_containing
    b = ctx.world.get(bin_id)
    inner = b.size / 2 - BIN_FLOOR_THICKNESS
    off = inner / 2
    cells = [(b.position[0] + sx * off, b.position[1] + sy * off) for sx in (-1, 1) for sy in (1, -1)]
    # innermost cells first (closer to the robot's centre line), then the rest
    cells.sort(key=lambda c: (abs(c[1]), c[0]))
    occupied = [ctx.cube_world(c)[:2] for c in ctx.present - ctx.lost - {cube}
                if bin_containing(ctx.world, ctx.cube_world(c)) == bin_id]
    for c in cells:
        if all(math.hypot(c[0] - o[0], c[1] - o[1]) > 0.045 for o in occupied):
            return c
    return (b.position[0], b.position[1])


def place_on(ctx: SkillContext, arm: str, cube: str, target: str, cfg: SkillConfig) -> Steps:
    """Put the held ``cube`` on top of cube ``target``, faces aligned."""
    out = Outcome()
    if ctx.holding[arm] != cube:
        return out.fail("not_holding", f"the {arm} arm does not hold {cube}")
    if target in ctx.holding.values():
        holder = next(a for a in ARMS if ctx.holding[a] == target)
        return out.fail("target_held", f"{target} is held by the {holder} arm")
    if target in ctx.lost:
        return out.fail("object_missing", f"{target} is lost (off the table)")
    if target not in ctx.present:
        return out.fail("object_missing", f"{target} has not arrived yet")
    top = ctx.cube_on_top_of(target)
    if top is not None:
        return out.fail("target_blocked", f"{top} is already on {target}")
    pt, _ = ctx.cube_pose(target)
    size = ctx.index.cube_size[cube]
    p = pt + np.array([0.0, 0.0, (ctx.index.cube_size[target] + size) / 2 + RELEASE_GAP["cube"]])
    yield from _place(ctx, arm, cube, p, "cube", ctx.cube_yaw(target),
                      list(ctx.index.cube_geoms[target]), cfg, out)
    if not out.ok:
        return out
    if ctx.cube_on_top_of(target) != cube:
        pc = ctx.cube_world(cube)
        return out.fail("place_failed", f"{cube} did not stay on {target} (now at "
                                        f"({pc[0]:.3f}, {pc[1]:.3f}, {pc[2]:.3f}))")
    pc, pt2 = ctx.cube_world(cube), ctx.cube_world(target)
    out.detail = f"{cube} on {target}, {math.hypot(*(pc[:2] - pt2[:2])) * 100:.1f} cm off centre"
    return out


def table_obstacles(ctx: SkillContext, cube: str) -> list[tuple[float, float]]:
    """(x, y) of cubes resting on the table or on stacks now, ``cube`` and held ones excluded."""
    from .state import bin_containing
    out = []
    for c in ctx.present - ctx.lost - {cube}:
        if c in ctx.holding.values():
            continue
        p = ctx.cube_world(c)
        if bin_containing(ctx.world, p) is None:
            out.append((float(p[0]), float(p[1])))
    return out


def place_on_table(ctx: SkillContext, arm: str, cube: str, position: tuple[float, float, float] | None,
                   cfg: SkillConfig) -> Steps:
    """Put the held ``cube`` down on the table at ``position`` (default: :func:`default_table_position`)."""
    out = Outcome()
    if ctx.holding[arm] != cube:
        return out.fail("not_holding", f"the {arm} arm does not hold {cube}")
    size = ctx.index.cube_size[cube]
    obstacles = table_obstacles(ctx, cube)
    if position is None:
        try:
            position = default_table_position(ctx.world, cube, arm, obstacles)
        except ValueError as exc:
            return out.fail("target_blocked", str(exc))
    x, y = float(position[0]), float(position[1])
    for o in obstacles:
        if math.hypot(x - o[0], y - o[1]) < size * 1.5:
            return out.fail("target_blocked", f"the spot ({x:.2f}, {y:.2f}) is occupied")
    p = to_sim((x, y, size / 2 + RELEASE_GAP["table"]))
    yield from _place(ctx, arm, cube, p, "table", 0.0, [ctx.index.table_geom], cfg, out)
    if not out.ok:
        return out
    pc = ctx.cube_world(cube)
    if abs(pc[2] - size / 2) > 0.01 or math.hypot(pc[0] - x, pc[1] - y) > 0.03:
        return out.fail("place_failed", f"{cube} came to rest at ({pc[0]:.3f}, {pc[1]:.3f}, {pc[2]:.3f})")
    out.detail = f"{cube} on the table at ({pc[0]:.3f}, {pc[1]:.3f})"
    return out


def home(ctx: SkillContext, arm: str, cfg: SkillConfig) -> Steps:
    """Move ``arm`` to its home posture (carrying a held cube along)."""
    out = Outcome()
    q_home = ctx.home_for(arm)
    if float(np.max(np.abs(ctx.arm_q(arm) - q_home))) < 0.02:
        out.detail = "already home"
        return out
    arrived = yield from _transit(ctx, arm, q_home, out, cfg)
    if arrived:
        out.detail = "home"
    return out


def run_skill(ctx: SkillContext, action: Action, cfg: SkillConfig) -> Steps:
    """Dispatch ``action`` to its skill generator."""
    if action.action == "pick":
        return (yield from pick(ctx, action.arm, action.object or "", cfg))
    if action.action == "place_in":
        return (yield from place_in(ctx, action.arm, action.object or "", action.target or "", cfg))
    if action.action == "place_on":
        return (yield from place_on(ctx, action.arm, action.object or "", action.target or "", cfg))
    if action.action == "place_on_table":
        return (yield from place_on_table(ctx, action.arm, action.object or "", action.position, cfg))
    if action.action == "home":
        return (yield from home(ctx, action.arm, cfg))
    raise ValueError(f"unknown action {action.action!r}")
