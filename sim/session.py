"""SimSession: the stepwise interface a controller drives, one controller step at a time.

::

    with SimSession(world, SimConfig(seed=0), faults=[...]) as sim:
        sim.time_ms                                   # simulated time [ms]
        results = sim.execute_step([Action, ...])     # <= 1 action per arm; list[SkillResult]
        sim.idle(500)                                 # arms still; arrivals and faults happen
        sim.state(); sim.holding(); sim.drain_events(); sim.check_tasks(expected); sim.report()

Construction validates the world's geometry first (:func:`sim.geometry.validate_geometry`
raises a named :class:`~sim.geometry.GeometryError`, exit 2), builds the scene,
puts both arms at home with their grippers open (closed on cubes the world says
are ``held_by`` an arm), lets the cubes settle for 0.5 s and starts the clock at 0.

Concurrency of arms. The two actions of one controller step run *at the same
time* in one physics loop (each skill is a generator advanced once per 50 ms
control step) when every position they involve -- the cube, its destination,
each arm's home -- lies at least :data:`CONCURRENT_MARGIN` on the acting arm's
own side of the centre line (y > 0.1 m for the left arm, y < -0.1 m for the
right). Otherwise they run one after the other, left arm first, as listed. While
one arm plans, the other arm is an obstacle at its current configuration. When a
sequential action fails for want of room (``ik_failed``, ``planning_failed``,
``planning_timeout``, ``target_blocked``) while the other arm idles away from home
-- typically hovering over the centre line after a pick there -- the session moves
that arm home (an ``assist`` event) and tries the action once more.

Every control step the session also: sets down arriving cubes whose
``arrives_at_ms`` has come; applies timed faults; marks cubes that left the
table ``lost``; and checks that each held cube is still in its gripper (a cube
more than 2 cm from its grasp pose is ``grasp_lost``).
"""
from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, replace
from typing import Any, Iterable, Sequence

import mujoco
import numpy as np

from lang2ltl import interrupts
from lang2ltl.actions import Action
from lang2ltl.world import ARMS, World

from . import state as state_mod
from .context import CLOSE, OPEN, SkillContext
from .events import Event, Fault, knock_velocity, parse_faults
from .geometry import validate_geometry
from .layout import default_table_position
from .planning import ArmPlanner, CollisionChecker
from .scene import CONTROL_FREQ, build_index, make_scene, to_sim
from .skills import GRASP_DZ, LOST_DISTANCE, Outcome, SkillConfig, SkillResult, run_skill, table_obstacles
from .video import VideoConfig, VideoRecorder

logger = logging.getLogger(__name__)

#: Both actions of a step run concurrently only when all their positions are this far on
#: the acting arm's side of y = 0 [m].
CONCURRENT_MARGIN = 0.10
#: Settling time before the clock starts [control steps].
SETTLE_STEPS = 10
#: Failures that moving the other (idle) arm out of the way may cure.
ROOM_FAILURES = ("ik_failed", "planning_failed", "planning_timeout", "target_blocked")
#: The longest a single skill may run in simulated time before it is stopped [ms].
SKILL_TIME_LIMIT_MS = 60_000.0


@dataclass(frozen=True)
class SimConfig:
    """Settings of one simulated episode.

    Attributes:
        seed: seeds IK restarts and OMPL (OMPL: the first session of a process).
        video: record an mp4 (and contact sheet) when set.
        grasp_retries: extra grasp attempts after a failed one (0 allowed).
        weld_fallback: allow the weld constraint when friction grasps fail (counted).
        planner: OMPL planner name (see :data:`sim.planning.PLANNERS`).
        planning_timeout_s: time limit per transit plan [s].
        concurrent: let the two arms of one step move together when their sides allow.
        task: ``sorting`` / ``stacking`` scene (default: sorting when the world has bins).
    """

    seed: int = 0
    video: VideoConfig | None = None
    grasp_retries: int = 1
    weld_fallback: bool = False
    planner: str = "RRTConnect"
    planning_timeout_s: float = 1.0
    concurrent: bool = True
    task: str | None = None

    def to_json(self) -> dict[str, Any]:
        return {"seed": self.seed, "video": self.video.path if self.video else None,
                "grasp_retries": self.grasp_retries, "weld_fallback": self.weld_fallback,
                "planner": self.planner, "planning_timeout_ms": self.planning_timeout_s * 1000.0,
                "concurrent": self.concurrent}


class SimSession:
    """A running simulated episode of one world (see the module docstring).

    Args:
        world: the world; its geometry is validated first (``GeometryError``, exit 2).
        config: episode settings.
        faults: :class:`~sim.events.Fault` values or their JSON objects.
    """

    def __init__(self, world: World, config: SimConfig | None = None,
                 faults: Iterable[Fault | dict[str, Any]] = ()):
        self.world = world
        self.config = config or SimConfig()
        faults = [f if isinstance(f, Fault) else parse_faults([f], world)[0] for f in faults]
        validate_geometry(world)
        if self.config.video is not None:
            self.config.video.check()
        if self.config.grasp_retries < 0:
            raise ValueError("grasp_retries must be >= 0")
        t0 = time.perf_counter()
        self._wall_start = t0
        self.env = make_scene(world, self.config.task)
        self.index = build_index(self.env)
        checker = CollisionChecker(self.env.sim.model._model, self.index)
        planner = ArmPlanner(checker, self.config.planner, self.config.planning_timeout_s, seed=self.config.seed)
        self.dt = 1.0 / CONTROL_FREQ
        self.ctx = SkillContext(self.env, self.index, world, planner, np.random.default_rng(self.config.seed),
                                self.dt)
        self.skill_config = SkillConfig(self.config.grasp_retries, self.config.weld_fallback,
                                        self.config.planning_timeout_s)
        self._timed_faults = sorted((f for f in faults if f.trigger == "time"), key=lambda f: f.at_ms or 0.0)
        self._transit_faults = sorted((f for f in faults if f.trigger == "transit"), key=lambda f: f.at_ms or 0.0)
        self.faults = list(faults)
        self._arrivals = list(world.arriving_cubes)
        self._results: list[SkillResult] = []
        self._drained = 0
        self.interrupted = False
        self._closed = False
        self.video: VideoRecorder | None = None
        self._physics_wall = 0.0
        self._steps = 0
        try:
            self._initial_posture()
            self.setup_ms = (time.perf_counter() - t0) * 1e3
            if self.config.video is not None:
                self.video = VideoRecorder(self.config.video, self.ctx.model)
                self.video.capture(self.ctx.data, label="start")
            self._process_events()
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ context manager
    def __enter__(self) -> "SimSession":
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is KeyboardInterrupt:
            self.interrupted = True
        self.close()

    def close(self) -> None:
        """Finish the video (a partial one when interrupted) and free the simulator."""
        if self._closed:
            return
        self._closed = True
        if self.video is not None:
            try:
                self.video.capture(self.ctx.data, label="end")
            except Exception:  # noqa: BLE001 - a last frame is not worth losing the video for
                pass
            self.video.close()
        try:
            self.env.close()
        except Exception:  # noqa: BLE001
            pass

    # ------------------------------------------------------------------ set-up
    def _initial_posture(self) -> None:
        ctx, d, m = self.ctx, self.ctx.data, self.ctx.model
        for arm in ARMS:
            q = ctx.home_for(arm)
            d.qpos[self.index.arms[arm].qpos_adr] = q
            ctx.command(arm, q, OPEN)
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        held = [c for c in self.world.cubes if c.held_by]
        for c in held:
            arm = c.held_by
            assert arm is not None
            sp, sr = ctx.site_pose(arm)
            centre = sp - np.array([0.0, 0.0, GRASP_DZ])
            yaw = math.atan2(sr[1, 0], sr[0, 0])
            adr = self.index.cube_qpos_adr[c.id]
            d.qpos[adr:adr + 3] = centre
            d.qpos[adr + 3:adr + 7] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
            mujoco.mj_forward(m, d)
            ctx.attach_weld(arm, c.id)  # hold it still while the fingers close
            ctx.command(arm, gripper=CLOSE)
        for _ in range(SETTLE_STEPS + (6 if held else 0)):
            self.env.step(ctx.action())
        for c in held:
            arm = c.held_by
            assert arm is not None
            ctx.release_weld(arm)
            ctx.holding[arm] = c.id
            ctx.held[arm] = ctx.held_relative(arm, c.id)
        ctx.time_ms = 0.0

    # ------------------------------------------------------------------ time
    @property
    def time_ms(self) -> float:
        """Simulated time since the start of the episode [ms]."""
        return self.ctx.time_ms

    def _physics_step(self) -> None:
        t = time.perf_counter()
        self.env.step(self.ctx.action())
        self._physics_wall += time.perf_counter() - t
        self._steps += 1
        self.ctx.time_ms = self._steps * self.dt * 1000.0
        self._process_events()
        if self.video is not None:
            self.video.step(self.ctx.data)

    def idle(self, ms: float) -> None:
        """Advance simulated time by ``ms`` with both arms holding still."""
        for arm in ARMS:
            if arm not in self.ctx.forced_open:
                self.ctx.command(arm, self.ctx.commands[arm].q)
        for _ in range(max(0, int(round(ms / (self.dt * 1000.0))))):
            self._physics_step()

    # ------------------------------------------------------------------ events
    def _process_events(self) -> None:
        ctx = self.ctx
        now = ctx.time_ms
        while self._arrivals and (self._arrivals[0].arrives_at_ms or 0.0) <= now + 1e-6:
            self._arrive(self._arrivals.pop(0))
        while self._timed_faults and (self._timed_faults[0].at_ms or 0.0) <= now + 1e-6:
            self._apply(self._timed_faults.pop(0))
        while self._transit_faults and (self._transit_faults[0].at_ms or 0.0) <= now + 1e-6:
            f = self._transit_faults.pop(0)
            assert f.arm is not None
            ctx.release_on_transit[f.arm].append(f)
        for cube in sorted(ctx.present - ctx.lost):
            if state_mod.is_off_table(ctx.cube_world(cube)):
                ctx.lost.add(cube)
                for arm in ARMS:
                    if ctx.holding[arm] == cube:
                        ctx.holding[arm] = None
                        ctx.held[arm] = None
                ctx.emit(Event("cube_lost", now, object=cube, detail="off the table"))
        for arm in ARMS:
            cube, held = ctx.holding[arm], ctx.held[arm]
            if cube is None or held is None or ctx.welded[arm]:
                continue
            sp, sr = ctx.site_pose(arm)
            if float(np.linalg.norm(ctx.cube_pose(cube)[0] - (sp + sr @ held.rel_pos))) > LOST_DISTANCE:
                ctx.holding[arm] = None
                ctx.held[arm] = None
                why = "forced release" if arm in ctx.forced_open else "the cube slipped out of the gripper"
                ctx.emit(Event("grasp_lost", now, object=cube, arm=arm, detail=why))

    def _arrive(self, cube_obj: Any) -> None:
        ctx, d, m = self.ctx, self.ctx.data, self.ctx.model
        cid = cube_obj.id
        pos = tuple(cube_obj.position)
        obstacles = table_obstacles(ctx, cid)
        detail = ""
        if any(math.hypot(pos[0] - o[0], pos[1] - o[1]) < cube_obj.size * 1.2 for o in obstacles):
            side = "left" if pos[1] >= 0 else "right"
            try:
                pos = default_table_position(self.world, cid, side, obstacles)
                detail = f"spot occupied; set down at ({pos[0]:.2f}, {pos[1]:.2f})"
            except ValueError:
                detail = "spot occupied and no free spot; set down anyway"
        adr = self.index.cube_qpos_adr[cid]
        dof = self.index.cube_dof_adr[cid]
        d.qpos[adr:adr + 3] = to_sim(pos)
        d.qpos[adr + 3:adr + 7] = [1.0, 0.0, 0.0, 0.0]
        d.qvel[dof:dof + 6] = 0.0
        mujoco.mj_forward(m, d)
        ctx.present.add(cid)
        ctx.emit(Event("arrival", ctx.time_ms, object=cid,
                       detail=detail or f"at ({pos[0]:.2f}, {pos[1]:.2f})"))

    def _apply(self, fault: Fault) -> None:
        ctx = self.ctx
        if fault.kind == "release":
            assert fault.arm is not None
            ctx.force_release(fault.arm, fault)
            return
        cube = fault.object
        assert cube is not None
        if cube not in ctx.present or cube in ctx.lost:
            ctx.emit(Event("fault", ctx.time_ms, object=cube, detail="knock: cube not on the table", fault=fault))
            return
        vel = knock_velocity(fault, ctx.cube_world(cube))
        dof = self.index.cube_dof_adr[cube]
        ctx.data.qvel[dof:dof + 3] = vel
        ctx.emit(Event("fault", ctx.time_ms, object=cube,
                       detail=f"knocked at ({vel[0]:.1f}, {vel[1]:.1f}, {vel[2]:.1f}) m/s", fault=fault))

    def drain_events(self) -> list[Event]:
        """Events (arrivals, faults applied, grasp lost, cube lost) since the last call."""
        out = self.ctx.events[self._drained:]
        self._drained = len(self.ctx.events)
        return list(out)

    # ------------------------------------------------------------------ actions
    def _positions_of(self, action: Action) -> list[tuple[float, float]]:
        ctx = self.ctx
        pts: list[tuple[float, float]] = []
        if action.object and action.object in ctx.present and action.object not in ctx.lost:
            p = ctx.cube_world(action.object)
            pts.append((float(p[0]), float(p[1])))
        if action.target and action.target in self.world:
            t = self.world.get(action.target)
            if t.is_bin:
                pts.append((t.position[0], t.position[1] - math.copysign(t.size / 2, t.position[1])))
            elif action.target in ctx.present and action.target not in ctx.lost:
                p = ctx.cube_world(action.target)
                pts.append((float(p[0]), float(p[1])))
        if action.position is not None:
            pts.append((action.position[0], action.position[1]))
        if action.action == "place_on_table" and action.position is None and action.object:
            pts.append(self.world.get(action.object).position[:2])  # the default rule starts there
        return pts

    def _concurrent_ok(self, actions: Sequence[Action]) -> bool:
        if not self.config.concurrent or len(actions) != 2:
            return False
        for a in actions:
            side = 1.0 if a.arm == "left" else -1.0
            for _, y in self._positions_of(a):
                if side * y < CONCURRENT_MARGIN:
                    return False
        return True

    def execute_step(self, actions: Sequence[Action]) -> list[SkillResult]:
        """Run one controller step: at most one action per arm; results in the order given."""
        actions = list(actions)
        arms = [a.arm for a in actions]
        if len(set(arms)) != len(arms):
            raise ValueError(f"at most one action per arm in one step, got {arms}")
        if not actions:
            return []
        if self._concurrent_ok(actions):
            by_arm = self._run(actions)
            return [by_arm[a.arm] for a in actions]
        return [self._run_making_room(a) for a in actions]

    def _run_making_room(self, action: Action) -> SkillResult:
        """Run one action; if it fails for want of room and the other arm is idle away from
        home, move that arm home (an ``assist`` event) and try the action once more."""
        res = self._run([action], record=False)[action.arm]
        other = "right" if action.arm == "left" else "left"
        ctx = self.ctx
        if (not res.ok and res.failure in ROOM_FAILURES
                and float(np.max(np.abs(ctx.arm_q(other) - ctx.home_for(other)))) > 0.05):
            home = self._run([Action("home", other)], record=False)[other]
            ctx.emit(Event("assist", ctx.time_ms, arm=other,
                           detail=f"moved home to make room for {action.describe()} "
                                  f"({res.failure}: {res.detail})" + ("" if home.ok else f"; {home.failure}")))
            if home.ok:
                retry = self._run([action], record=False)[action.arm]
                res = replace(retry, detail=f"{retry.detail} (after moving the {other} arm home)",
                              wall_ms=retry.wall_ms + res.wall_ms + home.wall_ms,
                              sim_ms=retry.sim_ms + res.sim_ms + home.sim_ms,
                              planning_ms=retry.planning_ms + res.planning_ms + home.planning_ms,
                              ik_ms=retry.ik_ms + res.ik_ms + home.ik_ms, started_ms=res.started_ms,
                              transit_planning_ms=(res.transit_planning_ms + home.transit_planning_ms
                                                   + retry.transit_planning_ms))
        self._record(res)
        return res

    def execute(self, action: Action) -> SkillResult:
        """Run a single action."""
        return self.execute_step([action])[0]

    def _record(self, res: SkillResult) -> None:
        self._results.append(res)
        if self.video is not None:
            self.video.capture(self.ctx.data, label=f"{self.ctx.time_ms / 1000:.1f}s {res.action.describe()}"
                                                    f"{'' if res.ok else ': ' + str(res.failure)}")
        if res.ok:
            logger.info("%s: ok (%s)", res.action.describe(), res.detail)
        else:
            logger.info("%s: %s (%s)", res.action.describe(), res.failure, res.detail)

    def _run(self, actions: Sequence[Action], record: bool = True) -> dict[str, SkillResult]:
        ctx = self.ctx
        gens = {}
        starts: dict[str, tuple[float, float]] = {}
        for a in actions:
            ctx.forced_open.discard(a.arm)
            gens[a.arm] = (a, run_skill(ctx, a, self.skill_config))
            starts[a.arm] = (time.perf_counter(), ctx.time_ms)
        results: dict[str, SkillResult] = {}
        while gens:
            interrupts.check()  # a Ctrl-C swallowed inside a C++ callback still stops the run
            for arm, (action, gen) in list(gens.items()):
                outcome: Outcome | None = None
                try:
                    next(gen)
                    if ctx.time_ms - starts[arm][1] > SKILL_TIME_LIMIT_MS:
                        gen.close()
                        outcome = Outcome().fail("skill_timeout", f"stopped after {SKILL_TIME_LIMIT_MS / 1000:.0f} s")
                except StopIteration as stop:
                    outcome = stop.value if isinstance(stop.value, Outcome) else Outcome()
                if outcome is not None:
                    del gens[arm]
                    wall0, sim0 = starts[arm]
                    res = SkillResult(action, outcome.ok, outcome.failure, outcome.detail,
                                      wall_ms=(time.perf_counter() - wall0) * 1e3,
                                      sim_ms=ctx.time_ms - sim0, planning_ms=outcome.planning_ms,
                                      ik_ms=outcome.ik_ms, retries=outcome.retries, weld=outcome.weld,
                                      started_ms=sim0,
                                      transit_planning_ms=tuple(outcome.transit_planning_ms))
                    results[arm] = res
                    if record:
                        self._record(res)
                    if arm in ctx.forced_open:
                        ctx.forced_open.discard(arm)
                        ctx.command(arm, gripper=OPEN)
            if gens:
                self._physics_step()
        return results

    # ------------------------------------------------------------------ state
    def state(self) -> dict[str, str]:
        """The CONTRACTS final-state mapping for cubes that exist now, read from physics."""
        return state_mod.read_state(self.ctx)

    def holding(self) -> dict[str, str | None]:
        """Arm -> cube id it holds, or None."""
        return state_mod.holding(self.ctx)

    def check_tasks(self, expected_final_state: dict[str, str]) -> list[str]:
        """Failing task checks (empty when all pass); see :func:`sim.state.check_tasks`."""
        return state_mod.check_tasks(self.ctx, expected_final_state)

    def positions(self) -> dict[str, list[float]]:
        """Centres of the cubes that exist now, CONTRACTS frame [m]."""
        return {c: [round(float(v), 4) for v in self.ctx.cube_world(c)] for c in sorted(self.ctx.present)}

    def export_world(self) -> World:
        """The scene as it is now, as a world (see :func:`sim.layout.world_from_state`)."""
        from .layout import world_from_state
        return world_from_state(self.world, self.positions(), self.state())

    @property
    def results(self) -> list[SkillResult]:
        return list(self._results)

    def report(self) -> dict[str, Any]:
        """The JSON-able episode report (layout in ``sim/README.md``)."""
        ctx = self.ctx
        transits = [ms for r in self._results for ms in r.transit_planning_ms]
        wall_ms = (time.perf_counter() - self._wall_start) * 1e3
        events = [e.to_json() for e in ctx.events]
        failed = next((r for r in self._results if not r.ok), None)
        return {
            "ok": failed is None and not self.interrupted,
            "interrupted": self.interrupted,
            "failed_action": None if failed is None else {"action": failed.action.to_json(),
                                                            "failure": failed.failure, "detail": failed.detail},
            "results": [r.to_json() for r in self._results],
            "arrivals": [e for e in events if e["kind"] == "arrival"],
            "faults": [e for e in events if e["kind"] == "fault"],
            "events": events,
            "final_state": self.state(),
            "not_arrived": [c.id for c in self.world.cubes if c.id not in ctx.present],
            "holding": self.holding(),
            "positions": self.positions(),
            "weld_fallback_uses": ctx.counters.weld_fallback_uses,
            "grasp_retries": ctx.counters.grasp_retries,
            "timings": {
                "sim_ms": round(ctx.time_ms, 1),
                "wall_ms": round(wall_ms, 1),
                "setup_ms": round(self.setup_ms, 1),
                "physics_wall_ms": round(self._physics_wall * 1e3, 1),
                "transit_planning_ms": [round(v, 2) for v in transits],
                "planning_total_ms": round(sum(transits), 2),
                "ik_total_ms": round(sum(ctx.counters.ik_ms), 2),
                "ik_calls": len(ctx.counters.ik_ms),
                "video_frames": self.video.frames if self.video is not None else 0,
            },
            "config": self.config.to_json(),
        }
