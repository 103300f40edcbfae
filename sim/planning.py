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
from dataclasses import dataclass
from typing import Callable, Iterable

import mujoco
import numpy as np

from .scene import TABLE_TOP_Z, ArmIndex, SceneIndex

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
MOTION_RESOLUTION = 0.03
#: Longest tree extension of RRT-family planners [rad].
PLANNER_RANGE = 1.0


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

    The copy's collision filter is rewritten per :meth:`configure`: the moving
    geoms (the arm, its fingers, a held cube) get ``contype=1, conaffinity=2``
    and everything else ``contype=2, conaffinity=1``, so MuJoCo only generates
    moving-vs-static pairs -- no cube-on-table or torso-vs-shoulder contacts to
    wade through, and no self-collisions between the links of the moving arm
    (MuJoCo's own model disables those too). The fingers, which the physics model
    lets collide only with the table and cubes, are also checked against the
    other arm here.

    Args:
        model: the scene's model (copied).
        index: ids of arms, cubes and bins in that model.
    """

    def __init__(self, model: mujoco.MjModel, index: SceneIndex):
        self.index = index
        self.model = copy.copy(model)
        m = self.model
        self._collidable = np.array([g for g in range(m.ngeom) if m.geom_contype[g] or m.geom_conaffinity[g]])
        moving_any: set[int] = set()
        for arm in index.arms.values():
            moving_any |= arm.geom_ids | arm.finger_geom_ids
        for geoms in index.cube_geoms.values():
            moving_any |= geoms
        for g in moving_any:
            m.geom_margin[g] = max(m.geom_margin[g], CHECK_MARGIN)
        self.data = mujoco.MjData(m)
        self.checks = 0
        n = m.ngeom
        self._base = np.zeros(m.nq)
        self._arm: ArmIndex | None = None
        self._held: HeldCube | None = None
        self._moving = np.zeros(n, dtype=bool)
        self._clear = np.full((n, n), SCENE_CLEARANCE)
        self._allowed = np.zeros((n, n), dtype=bool)
        body = set(index.robot_geoms)
        for arm in index.arms.values():
            body -= arm.geom_ids | arm.finger_geom_ids
        self._body_geoms = np.array(sorted(body), dtype=int)

    def configure(self, arm: str, base_qpos: np.ndarray, held: HeldCube | None = None,
                  allowed_pairs: Iterable[tuple[int, int]] = (),
                  allowed_geoms: Iterable[int] = ()) -> None:
        """Set the context of the next checks.

        Args:
            arm: the arm being moved.
            base_qpos: (nq,) configuration of everything else (other arm, cubes) [m, rad].
            held: the cube this arm carries, if any (carried rigidly with the grip site).
            allowed_pairs: geom id pairs whose contacts are expected (approach, descend).
            allowed_geoms: geoms whose every contact is expected.
        """
        m, ix = self.model, self.index
        arm_ix = ix.arms[arm]
        self._arm = arm_ix
        self._base = np.array(base_qpos, dtype=float)
        self._held = held
        hand = sorted(arm_ix.geom_ids | arm_ix.finger_geom_ids)
        moving = list(hand)
        if held is not None:
            moving += sorted(ix.cube_geoms[held.cube])
        self._moving[:] = False
        self._moving[moving] = True
        col = self._collidable
        m.geom_contype[col] = np.where(self._moving[col], 1, 2)
        m.geom_conaffinity[col] = np.where(self._moving[col], 2, 1)
        clear = self._clear
        clear[:] = SCENE_CLEARANCE
        other = sorted(set().union(*(a.geom_ids | a.finger_geom_ids for n, a in ix.arms.items() if n != arm)))
        mv = np.array(moving)
        clear[np.ix_(mv, other)] = ARM_CLEARANCE
        clear[np.ix_(other, mv)] = ARM_CLEARANCE
        clear[np.ix_(mv, self._body_geoms)] = BODY_CLEARANCE
        clear[np.ix_(self._body_geoms, mv)] = BODY_CLEARANCE
        allowed = self._allowed
        allowed[:] = False
        if held is not None:
            cg = sorted(ix.cube_geoms[held.cube])
            allowed[np.ix_(cg, hand)] = True
            allowed[np.ix_(hand, cg)] = True
        for a, b in allowed_pairs:
            allowed[a, b] = allowed[b, a] = True
        ag = list(allowed_geoms)
        if ag:
            allowed[ag, :] = True
            allowed[:, ag] = True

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

    def contacts(self, q: np.ndarray) -> list[tuple[int, int, float]]:
        """Too-close (geom1, geom2, dist) triples for arm angles ``q`` (7,) [rad]."""
        self.checks += 1
        self._pose(q)
        n = self.data.ncon
        if n == 0:
            return []
        con = self.data.contact
        g = con.geom[:n]
        dist = con.dist[:n]
        bad = (dist < self._clear[g[:, 0], g[:, 1]]) & ~self._allowed[g[:, 0], g[:, 1]]
        if not bad.any():
            return []
        return [(int(a), int(b), float(c)) for (a, b), c in zip(g[bad], dist[bad])]

    def is_valid(self, q: np.ndarray) -> bool:
        """True when ``q`` is within joint limits and keeps every clearance."""
        arm = self._arm
        assert arm is not None
        if np.any(q < arm.lower - 1e-9) or np.any(q > arm.upper + 1e-9):
            return False
        return not self.contacts(q)

    def describe(self, q: np.ndarray) -> list[Contact]:
        """Named too-close contacts, for messages and logs."""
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
        simplify_s: time limit of path simplification [s], or None (the default) to
            simplify until no pass improves the path. A time limit makes the path depend
            on how busy the machine is (a loaded machine simplifies less, and the arm
            then moves differently); without one, a run is the same for the same seed.
        seed: OMPL's random seed. OMPL seeds once per process, so the first
            planner created in a process decides it.
    """

    _seeded = False

    def __init__(self, checker: CollisionChecker, planner: str = "RRTConnect",
                 timeout_s: float = 1.0, simplify_s: float | None = None, seed: int = 0):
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
            planner.setRange(PLANNER_RANGE)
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
            path = ss.getSolutionPath()
            if self.simplify_s is None:
                ss.getPathSimplifier().simplifyMax(path)
            else:
                ss.simplifySolution(self.simplify_s)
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
                     is_valid: Callable[[np.ndarray], bool] | None = None,
                     describe: Callable[[np.ndarray], list] | None = None) -> Segment:
    """Joint waypoints for a straight line of the grip site from ``p_from`` to ``p_to`` (MuJoCo frame, [m]).

    ``solve(p, seed)`` returns an :class:`sim.ik.IkResult` for site position ``p``
    seeded by the previous waypoint, so consecutive waypoints stay on one IK branch.
    Each waypoint is checked with ``is_valid`` (the caller's allow-listed checker);
    ``describe(q)`` (e.g. :meth:`CollisionChecker.describe`) names what blocks one.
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
                           f"no IK on the straight segment at z={p[2] - TABLE_TOP_Z:.3f} m", ik_ms)
        q = res.q  # type: ignore[attr-defined]
        if float(np.max(np.abs(q - wps[-1]))) > 0.5:
            return Segment(False, np.array(wps), "ik_failed", "IK branch jump on a straight segment", ik_ms)
        if is_valid is not None and not is_valid(q):
            what = ""
            if describe is not None:
                pairs = sorted({f"{c.geom1}/{c.geom2}" for c in describe(q)})[:2]
                what = f" ({', '.join(pairs)})" if pairs else ""
            return Segment(False, np.array(wps), "target_blocked",
                           f"straight segment blocked at z={p[2] - TABLE_TOP_Z:.3f} m{what}", ik_ms)
        wps.append(q)
    return Segment(True, np.array(wps), ik_ms=ik_ms)
