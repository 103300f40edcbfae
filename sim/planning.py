"""Collision-free arm motions: OMPL in one arm's 7-D joint space, checked against MuJoCo.

Validity. :class:`CollisionChecker` writes a candidate arm configuration into a
*scratch* :class:`mujoco.MjData` (the live simulation is never touched), carries a
held cube along with the hand (its pose relative to the grip site is fixed at
grasp time), runs ``mj_kinematics`` and ``mj_collision`` and rejects the state
when a *moving* geom (the arm, its gripper, the held cube) comes closer than a
clearance to anything else, unless that geom pair is allow-listed. The other arm
is an obstacle at the configuration it has when planning starts. The checker's
model is a copy of the scene model with a collision margin on the moving geoms,
so MuJoCo reports near-contacts as well as penetrations. About 30-50 us a check.

Planning. :class:`ArmPlanner` runs an OMPL geometric planner (RRTConnect by
default; any name in :data:`PLANNERS`) under a time limit, simplifies the path
(shortcutting) and hands it to :func:`time_parameterize`, which samples a
trapezoidal velocity profile along the piecewise-linear joint path at the
control period.

Straight segments. Approach, descend, lift and retreat are short Cartesian
lines; :func:`straight_segment` turns IK waypoints along the line into joint
targets and checks each with the allow-list of contacts expected there (the
fingers closing around the target cube, the cube touching its support). They are
not planned by OMPL and are not counted in planning times.
"""
from __future__ import annotations

import copy
import logging
import math
import time
from dataclasses import dataclass, field
from typing import Callable, Iterable

import mujoco
import numpy as np

from .scene import ArmIndex, SceneIndex

logger = logging.getLogger(__name__)

#: Collision margin given to moving geoms in the checker's model [m].
CHECK_MARGIN = 0.012
#: Required clearance between the moving arm (or its held cube) and the other arm [m].
ARM_CLEARANCE = 0.01
#: Required clearance between the moving arm and the robot's own torso, head and mount [m]
#: (Baxter's elbow sits within a few mm of the torso's convex hull in ordinary postures).
BODY_CLEARANCE = 0.002
#: Required clearance between moving geoms and the table, bins and cubes [m].
SCENE_CLEARANCE = 0.004
#: Joint speed limits used by the time parameterization [rad/s] (s0 s1 e0 e1 w0 w1 w2).
JOINT_SPEED = np.array([1.0, 1.0, 1.2, 1.2, 1.8, 1.8, 2.2])
#: Joint acceleration limit [rad/s^2].
JOINT_ACCEL = 3.0
#: OMPL planners that can be selected by name.
PLANNERS = ("RRTConnect", "RRT", "KPIECE1", "BKPIECE1", "LBKPIECE1", "PRM", "RRTstar", "BITstar", "AORRTC")
#: Joint-space resolution of motion validity checks [rad].
MOTION_RESOLUTION = 0.02


@dataclass(frozen=True)
class HeldCube:
    """A cube carried by a gripper: its pose relative to the grip site (site frame)."""

    cube: str
    rel_pos: np.ndarray   # (3,) [m]
    rel_rot: np.ndarray   # (3, 3)


@dataclass(frozen=True)
class Contact:
    """A too-close pair found by the checker; ``dist`` < 0 means penetration [m]."""

    geom1: str
    geom2: str
    dist: float


class CollisionChecker:
    """MuJoCo state validity for one arm at a time, on a scratch copy of the model.

    Args:
        model: the scene's model (copied; the copy gets margins on moving geoms).
        index: ids of arms, cubes and bins in that model.
    """

    def __init__(self, model: mujoco.MjModel, index: SceneIndex):
        self.index = index
        self.model = copy.copy(model)
        moving: set[int] = set()
        for arm in index.arms.values():
            moving |= arm.geom_ids
        for geoms in index.cube_geoms.values():
            moving |= geoms
        for g in moving:
            self.model.geom_margin[g] = max(self.model.geom_margin[g], CHECK_MARGIN)
        self.data = mujoco.MjData(self.model)
        self.checks = 0
        self._base = np.zeros(self.model.nq)
        self._arm: ArmIndex | None = None
        self._held: HeldCube | None = None
        self._moving: frozenset[int] = frozenset()
        self._other_arm_geoms: frozenset[int] = frozenset()
        self._allowed: frozenset[frozenset[int]] = frozenset()
        self._allowed_geoms: frozenset[int] = frozenset()

    def configure(self, arm: str, base_qpos: np.ndarray, held: HeldCube | None = None,
                  allowed_pairs: Iterable[tuple[int, int]] = (),
                  allowed_geoms: Iterable[int] = ()) -> None:
        """Set the context of the next checks.

        Args:
            arm: the arm being moved.
            base_qpos: (nq,) configuration of everything else (other arm, cubes) [m, rad].
            held: the cube this arm carries, if any.
            allowed_pairs: geom id pairs whose contacts are expected (approach, descend).
            allowed_geoms: geoms whose every contact is expected (a cube being released).
        """
        self._arm = self.index.arms[arm]
        self._base = np.array(base_qpos, dtype=float)
        self._held = held
        moving = set(self._arm.geom_ids)
        if held is not None:
            moving |= self.index.cube_geoms[held.cube]
            for g in self.index.cube_geoms[held.cube]:
                for f in self._arm.finger_geom_ids | self._arm.geom_ids:
                    allowed_pairs = list(allowed_pairs) + [(g, f)]
        self._moving = frozenset(moving)
        self._other_arm_geoms = frozenset().union(*(a.geom_ids for n, a in self.index.arms.items() if n != arm))
        self._allowed = frozenset(frozenset(p) for p in allowed_pairs)
        self._allowed_geoms = frozenset(allowed_geoms)

    def _pose(self, q: np.ndarray) -> None:
        m, d, arm = self.model, self.data, self._arm
        assert arm is not None, "configure() first"
        d.qpos[:] = self._base
        d.qpos[arm.qpos_adr] = q
        mujoco.mj_kinematics(m, d)
        if self._held is not None:
            site_p = d.site_xpos[arm.site_id]
            site_r = d.site_xmat[arm.site_id].reshape(3, 3)
            adr = self.index.cube_qpos_adr[self._held.cube]
            d.qpos[adr:adr + 3] = site_p + site_r @ self._held.rel_pos
            quat = np.empty(4)
            mujoco.mju_mat2Quat(quat, (site_r @ self._held.rel_rot).reshape(-1))
            d.qpos[adr + 3:adr + 7] = quat
            mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)

    def _clearance(self, g1: int, g2: int) -> float:
        other = self._other_arm_geoms
        if g1 in other or g2 in other:
            return ARM_CLEARANCE
        robot = self.index.robot_geoms
        if g1 in robot or g2 in robot:
            if (g1 in robot and g1 not in self._moving) or (g2 in robot and g2 not in self._moving):
                return BODY_CLEARANCE
        return SCENE_CLEARANCE

    def contacts(self, q: np.ndarray) -> list[tuple[int, int, float]]:
        """Too-close (geom1, geom2, dist) triples for arm angles ``q`` (7,) [rad]."""
        self.checks += 1
        self._pose(q)
        d = self.data
        out = []
        moving, allowed, allowed_geoms = self._moving, self._allowed, self._allowed_geoms
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom[0]), int(c.geom[1])
            if g1 not in moving and g2 not in moving:
                continue
            if g1 in allowed_geoms or g2 in allowed_geoms:
                continue
            if frozenset((g1, g2)) in allowed:
                continue
            if c.dist < self._clearance(g1, g2):
                out.append((g1, g2, float(c.dist)))
        return out

    def is_valid(self, q: np.ndarray) -> bool:
        """True when ``q`` is within joint limits and keeps every clearance."""
        arm = self._arm
        assert arm is not None
        if np.any(q < arm.lower - 1e-9) or np.any(q > arm.upper + 1e-9):
            return False
        return not self.contacts(q)

    def describe(self, q: np.ndarray) -> list[Contact]:
        """Named contacts for messages and logs."""
        m = self.model
        name = lambda g: mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"  # noqa: E731
        return [Contact(name(a), name(b), dist) for a, b, dist in self.contacts(q)]

    def segment_valid(self, q0: np.ndarray, q1: np.ndarray, resolution: float = MOTION_RESOLUTION) -> bool:
        """Check the straight joint-space segment ``q0 -> q1`` at ``resolution`` [rad]."""
        n = max(1, int(math.ceil(float(np.max(np.abs(q1 - q0))) / resolution)))
        for k in range(1, n + 1):
            if not self.is_valid(q0 + (q1 - q0) * (k / n)):
                return False
        return True


@dataclass(frozen=True)
class PlanResult:
    """A planned transit: ``path`` (K, 7) joint waypoints [rad] when ``ok``."""

    ok: bool
    path: np.ndarray
    planning_ms: float
    failure: str | None = None      # planning_failed / planning_timeout
    detail: str = ""
    planner: str = ""
    checks: int = 0


class ArmPlanner:
    """OMPL planning in the 7-D joint space of one arm at a time.

    Args:
        checker: the MuJoCo validity checker (shared by both arms).
        planner: an OMPL geometric planner name from :data:`PLANNERS`.
        timeout_s: planning time limit per motion [s]; a miss is ``planning_timeout``.
        simplify_s: time limit of path simplification [s].
        seed: OMPL's random seed. OMPL seeds once per process, so the first
            planner created in a process decides it.
    """

    _seeded = False

    def __init__(self, checker: CollisionChecker, planner: str = "RRTConnect",
                 timeout_s: float = 1.0, simplify_s: float = 0.05, seed: int = 0):
        from ompl import util as ou
        if planner not in PLANNERS:
            raise ValueError(f"unknown planner {planner!r}; known: {', '.join(PLANNERS)}")
        self.checker = checker
        self.planner_name = planner
        self.timeout_s = timeout_s
        self.simplify_s = simplify_s
        ou.setLogLevel(ou.LogLevel.LOG_ERROR)
        if not ArmPlanner._seeded:
            ou.RNG.setSeed(int(seed) & 0x7FFFFFFF or 1)
            ArmPlanner._seeded = True

    def plan(self, arm: str, q_start: np.ndarray, q_goal: np.ndarray, base_qpos: np.ndarray,
             held: HeldCube | None = None, timeout_s: float | None = None) -> PlanResult:
        """Plan ``q_start -> q_goal`` (7,) [rad] for ``arm`` with everything else at ``base_qpos``."""
        from ompl import base as ob, geometric as og
        t0 = time.perf_counter()
        checker = self.checker
        checker.configure(arm, base_qpos, held)
        checks0 = checker.checks
        arm_ix = checker.index.arms[arm]
        q_start = np.clip(np.asarray(q_start, float), arm_ix.lower, arm_ix.upper)
        q_goal = np.asarray(q_goal, float)

        def done(ok: bool, path: np.ndarray, failure: str | None = None, detail: str = "") -> PlanResult:
            return PlanResult(ok, path, (time.perf_counter() - t0) * 1e3, failure, detail,
                              self.planner_name, checker.checks - checks0)

        if not checker.is_valid(q_goal):
            bad = ", ".join(f"{c.geom1}/{c.geom2}" for c in checker.describe(q_goal)[:3]) or "joint limits"
            return done(False, np.empty((0, 7)), "planning_failed", f"goal configuration in collision ({bad})")
        start_ok = checker.is_valid(q_start)
        if not start_ok:
            bad = ", ".join(f"{c.geom1}/{c.geom2}" for c in checker.describe(q_start)[:3])
            return done(False, np.empty((0, 7)), "planning_failed", f"start configuration in collision ({bad})")

        space = ob.RealVectorStateSpace(7)
        bounds = ob.RealVectorBounds(7)
        for i in range(7):
            bounds.setLow(i, float(arm_ix.lower[i]))
            bounds.setHigh(i, float(arm_ix.upper[i]))
        space.setBounds(bounds)
        ss = og.SimpleSetup(space)
        buf = np.empty(7)

        def valid(state: object) -> bool:
            for i in range(7):
                buf[i] = state[i]  # type: ignore[index]
            return bool(checker.is_valid(buf))

        ss.setStateValidityChecker(valid)
        si = ss.getSpaceInformation()
        si.setStateValidityCheckingResolution(MOTION_RESOLUTION / space.getMaximumExtent())
        start, goal = space.allocState(), space.allocState()
        for i in range(7):
            start[i] = float(q_start[i])
            goal[i] = float(q_goal[i])
        ss.setStartAndGoalStates(start, goal)
        planner = getattr(og, self.planner_name)(si)
        if hasattr(planner, "setRange"):
            planner.setRange(1.0)
        ss.setPlanner(planner)
        try:
            status = ss.solve(float(timeout_s if timeout_s is not None else self.timeout_s))
            exact = ss.haveExactSolutionPath()
            if not exact:
                kind = str(status.getStatus()).rsplit(".", 1)[-1]
                failure = "planning_timeout" if kind in ("TIMEOUT", "APPROXIMATE_SOLUTION") else "planning_failed"
                limit = timeout_s if timeout_s is not None else self.timeout_s
                return done(False, np.empty((0, 7)), failure,
                            f"{self.planner_name}: no collision-free path within {limit:.2f} s ({kind.lower()})")
            ss.simplifySolution(self.simplify_s)
            path = ss.getSolutionPath()
            states = np.array([[s[i] for i in range(7)] for s in path.getStates()])
        finally:
            # break the Python <-> C++ reference cycle so nothing leaks at exit
            ss.setStateValidityChecker(ob.AllValidStateValidityChecker(si))
        states[0] = q_start
        states[-1] = q_goal
        return done(True, states)


def time_parameterize(path: np.ndarray, dt: float, speed_scale: float = 1.0,
                      joint_speed: np.ndarray = JOINT_SPEED, accel: float = JOINT_ACCEL) -> np.ndarray:
    """Sample a piecewise-linear joint path at period ``dt`` [s] with a trapezoidal speed profile.

    The path is parameterized by a normalized arc length ``s`` in which one unit
    takes one second at full speed: each segment's length is
    ``max_j |dq_j| / (speed_scale * joint_speed_j)``. The profile accelerates at
    ``accel / max(joint_speed)`` units/s^2, cruises at 1, and decelerates to rest at the end.

    Args:
        path: (K, 7) waypoints [rad], K >= 1.
        dt: sample period [s] (the control period).
        speed_scale: fraction of the joint speed limits (straight segments go slower).
    Returns:
        (N, 7) joint targets, one per control step, ending exactly at ``path[-1]``.
    """
    path = np.asarray(path, dtype=float)
    if len(path) < 2:
        return path.copy()
    vmax = joint_speed * speed_scale
    seg = np.max(np.abs(np.diff(path, axis=0)) / vmax, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(cum[-1])
    if total < 1e-9:
        return path[-1:].copy()
    a = accel / float(np.max(joint_speed))
    t_acc = 1.0 / a
    if total < t_acc:  # triangular profile
        t_acc = math.sqrt(total / a)
        v_peak = a * t_acc
        duration = 2 * t_acc
    else:
        v_peak = 1.0
        duration = total + t_acc
    n = max(1, int(math.ceil(duration / dt)))
    ts = np.arange(1, n + 1) * dt
    s = np.empty(n)
    d_acc = 0.5 * a * t_acc ** 2
    for k, t in enumerate(ts):
        if t <= t_acc:
            s[k] = 0.5 * a * t * t
        elif t <= duration - t_acc:
            s[k] = d_acc + v_peak * (t - t_acc)
        else:
            tr = max(0.0, duration - t)
            s[k] = total - 0.5 * a * tr * tr
    s = np.clip(s, 0.0, total)
    s[-1] = total
    out = np.empty((n, path.shape[1]))
    idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(path) - 2)
    for k in range(n):
        i = idx[k]
        frac = 0.0 if seg[i] < 1e-12 else (s[k] - cum[i]) / seg[i]
        out[k] = path[i] + (path[i + 1] - path[i]) * min(max(frac, 0.0), 1.0)
    return out


@dataclass(frozen=True)
class Segment:
    """A straight Cartesian segment as joint waypoints; ``ok`` False names why."""

    ok: bool
    waypoints: np.ndarray   # (K, 7) [rad]
    failure: str | None = None
    detail: str = ""
    ik_ms: float = 0.0


def straight_segment(solve: Callable[[np.ndarray, np.ndarray], "object"], q_from: np.ndarray,
                     p_from: np.ndarray, p_to: np.ndarray, step: float = 0.02,
                     is_valid: Callable[[np.ndarray], bool] | None = None) -> Segment:
    """Joint waypoints for a straight line of the grip site from ``p_from`` to ``p_to`` (MuJoCo frame, [m]).

    ``solve(p, seed)`` returns an :class:`sim.ik.IkResult` for site position ``p``
    seeded by the previous waypoint, so consecutive waypoints stay on one IK branch.
    Each waypoint is checked with ``is_valid`` (the caller's allow-listed checker).
    """
    n = max(1, int(math.ceil(float(np.linalg.norm(p_to - p_from)) / step)))
    wps = [np.asarray(q_from, dtype=float)]
    ik_ms = 0.0
    for k in range(1, n + 1):
        p = p_from + (p_to - p_from) * (k / n)
        res = solve(p, wps[-1])
        ik_ms += res.elapsed_ms  # type: ignore[attr-defined]
        if not res.ok:  # type: ignore[attr-defined]
            return Segment(False, np.array(wps), "ik_failed",
                           f"no IK on the straight segment at z={p[2] - 0.8:.3f} m", ik_ms)
        q = res.q  # type: ignore[attr-defined]
        if float(np.max(np.abs(q - wps[-1]))) > 0.5:
            return Segment(False, np.array(wps), "ik_failed", "IK branch jump on a straight segment", ik_ms)
        if is_valid is not None and not is_valid(q):
            return Segment(False, np.array(wps), "target_blocked",
                           f"straight segment blocked at z={p[2] - 0.8:.3f} m", ik_ms)
        wps.append(q)
    return Segment(True, np.array(wps), ik_ms=ik_ms)
