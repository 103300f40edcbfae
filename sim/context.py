"""What a skill sees of the robot: the live physics, per-arm commands, IK, the planner and grasp sensing.

A :class:`SkillContext` belongs to one :class:`sim.session.SimSession`. Skills
(:mod:`sim.skills`) are generators over it: between two ``yield``\\ s a skill
reads sensors and sets the joint target and gripper command of *its* arm; each
``yield`` lets the session advance the physics by one control step (50 ms).
That is how two arms run concurrently in one simulation.

Frames: MuJoCo frame unless a name says ``world`` (CONTRACTS frame, see
:mod:`sim.scene`). Angles in radians, lengths in meters, times in ms.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from lang2ltl.world import ARMS, World

from .events import Event, Fault
from .ik import DlsIk, IkResult, top_down_rotation
from .planning import ArmPlanner, CollisionChecker, HeldCube
from .scene import Lang2LtlTabletop, SceneIndex, from_sim, to_sim

logger = logging.getLogger(__name__)

#: Nominal top-down posture of each arm [rad] (s0 s1 e0 e1 w0 w1 w2): grip site 15 cm above
#: the table at (-0.05, +-0.25), upper arm rolled outward (e0) so the elbow stays clear of the
#: torso's collision hull. Chosen among collision-free IK solutions for the widest collision-free
#: reach (sim/README.md). IK seeds from it and restarts around it. The arms mirror each other.
NOMINAL: dict[str, np.ndarray] = {
    "left": np.array([0.056, -0.300, -1.313, 1.835, 1.336, 1.253, 0.655]),
    "right": np.array([-0.056, -0.300, 1.313, 1.835, -1.336, 1.253, -0.655]),
}
#: The arm's closing-axis yaw at the nominal posture [rad]: grasps prefer yaws near it.
NOMINAL_YAW: dict[str, float] = {"left": math.pi, "right": 0.0}
#: Home: grip site above the table on the arm's side, out of the way (CONTRACTS frame [m]).
HOME_POSITION: dict[str, tuple[float, float, float]] = {"left": (-0.12, 0.32, 0.26),
                                                        "right": (-0.12, -0.32, 0.26)}
#: Gripper commands of robosuite's GRIP controller.
OPEN, CLOSE = -1.0, 1.0


@dataclass
class ArmCommand:
    """The command an arm follows until changed: joint target (7,) [rad] and gripper (-1 / +1)."""

    q: np.ndarray
    gripper: float = OPEN


@dataclass
class Counters:
    """Per-session totals for the report."""

    weld_fallback_uses: int = 0
    grasp_retries: int = 0
    planning_ms: list[float] = field(default_factory=list)
    ik_ms: list[float] = field(default_factory=list)


class SkillContext:
    """The robot as skills see it; owned and stepped by a session.

    Args:
        env: the built robosuite environment.
        index: model ids (:func:`sim.scene.build_index`).
        world: the world the scene was built from.
        planner: an :class:`ArmPlanner` over a :class:`CollisionChecker` of this model.
        rng: the session's random generator (IK restarts).
        dt: control period [s].
    """

    def __init__(self, env: Lang2LtlTabletop, index: SceneIndex, world: World, planner: ArmPlanner,
                 rng: np.random.Generator, dt: float):
        self.env = env
        self.model: mujoco.MjModel = env.sim.model._model
        self.data: mujoco.MjData = env.sim.data._data
        self.index = index
        self.world = world
        self.planner = planner
        self.checker: CollisionChecker = planner.checker
        self.rng = rng
        self.dt = dt
        self.ik = {arm: DlsIk(self.model, index.arms[arm], NOMINAL[arm]) for arm in ARMS}
        self.commands: dict[str, ArmCommand] = {arm: ArmCommand(self.arm_q(arm)) for arm in ARMS}
        self.holding: dict[str, str | None] = {arm: None for arm in ARMS}
        self.held: dict[str, HeldCube | None] = {arm: None for arm in ARMS}
        self.welded: dict[str, bool] = {arm: False for arm in ARMS}
        self.present: set[str] = {c.id for c in world.present_cubes}
        self.lost: set[str] = set()
        #: arms whose gripper a fault has forced open (overrides skill commands until the skill ends)
        self.forced_open: set[str] = set()
        #: arms with a pending "release during the next transit while holding" fault
        self.release_on_transit: dict[str, list[object]] = {arm: [] for arm in ARMS}
        self.counters = Counters()
        self.time_ms = 0.0
        self.home_q: dict[str, np.ndarray] = {}
        self.events: list[Event] = []

    # ------------------------------------------------------------------ events and faults
    def emit(self, event: Event) -> None:
        """Record an event (the session reports and drains them)."""
        logger.info("%.0f ms: %s %s %s %s", event.at_ms, event.kind, event.object or "", event.arm or "",
                    event.detail)
        self.events.append(event)

    def force_release(self, arm: str, fault: Fault) -> None:
        """Apply a release fault now: the gripper opens whatever the skill commands."""
        cube = self.holding[arm]
        self.forced_open.add(arm)
        self.release_weld(arm)
        what = f"released {cube}" if cube else "nothing held"
        self.emit(Event("fault", self.time_ms, object=cube, arm=arm, detail=what, fault=fault))

    def fire_transit_release(self, arm: str) -> None:
        """Fire the oldest pending "release during the next transit while holding" fault of ``arm``."""
        fault = self.release_on_transit[arm].pop(0)
        self.force_release(arm, fault)  # type: ignore[arg-type]

    # ------------------------------------------------------------------ weld fallback
    def attach_weld(self, arm: str, cube: str) -> None:
        """Activate the hand-cube weld at the current relative pose (explicit fallback only)."""
        eq = self.index.welds[(arm, cube)]
        m, d = self.model, self.data
        b1 = int(m.eq_obj1id[eq])
        b2 = int(m.eq_obj2id[eq])
        r1 = d.xmat[b1].reshape(3, 3)
        rel_p = r1.T @ (d.xpos[b2] - d.xpos[b1])
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, (r1.T @ d.xmat[b2].reshape(3, 3)).reshape(-1))
        m.eq_data[eq, 0:3] = 0.0
        m.eq_data[eq, 3:6] = rel_p
        m.eq_data[eq, 6:10] = quat
        m.eq_data[eq, 10] = 1.0
        d.eq_active[eq] = 1
        self.welded[arm] = True

    def release_weld(self, arm: str) -> None:
        """Deactivate any weld of ``arm``'s hand."""
        if not self.welded[arm]:
            return
        for (a, _), eq in self.index.welds.items():
            if a == arm:
                self.data.eq_active[eq] = 0
        self.welded[arm] = False

    # ------------------------------------------------------------------ sensing
    def arm_q(self, arm: str) -> np.ndarray:
        """Current joint angles (7,) [rad]."""
        return self.data.qpos[self.index.arms[arm].qpos_adr].copy()

    def site_pose(self, arm: str) -> tuple[np.ndarray, np.ndarray]:
        """Grip-site position (3,) and rotation (3, 3), MuJoCo frame."""
        sid = self.index.arms[arm].site_id
        return self.data.site_xpos[sid].copy(), self.data.site_xmat[sid].reshape(3, 3).copy()

    def cube_pose(self, cube: str) -> tuple[np.ndarray, np.ndarray]:
        """Cube centre (3,) and rotation (3, 3), MuJoCo frame."""
        bid = self.index.cube_body[cube]
        return self.data.xpos[bid].copy(), self.data.xmat[bid].reshape(3, 3).copy()

    def cube_world(self, cube: str) -> np.ndarray:
        """Cube centre in the CONTRACTS frame (3,) [m]."""
        return from_sim(self.cube_pose(cube)[0])

    def cube_yaw(self, cube: str) -> float:
        """Yaw of the cube's face normals about world z, in [-pi/4, pi/4) [rad]."""
        _, r = self.cube_pose(cube)
        # the cube axis closest to horizontal-x gives the yaw modulo quarter turns
        best = max(range(3), key=lambda k: abs(r[0, k]) + abs(r[1, k]) - abs(r[2, k]))
        yaw = math.atan2(r[1, best], r[0, best])
        return (yaw + math.pi / 4) % (math.pi / 2) - math.pi / 4

    def contacts_of(self, geoms: frozenset[int]) -> set[int]:
        """Geoms currently touching any of ``geoms`` (live contacts)."""
        d = self.data
        out: set[int] = set()
        for i in range(d.ncon):
            g1, g2 = int(d.contact[i].geom[0]), int(d.contact[i].geom[1])
            if g1 in geoms:
                out.add(g2)
            elif g2 in geoms:
                out.add(g1)
        return out

    def pads_touch(self, arm: str, cube: str) -> bool:
        """Both finger pads of ``arm`` touch ``cube`` (robosuite's grasp criterion)."""
        touching = self.contacts_of(self.index.cube_geoms[cube])
        left, right = self.index.arms[arm].pad_geom_ids
        return bool(touching & left) and bool(touching & right)

    def finger_opening(self, arm: str) -> float:
        """Finger slide positions summed [m]: ~0.042 fully open, ~-0.023 fully closed."""
        a = self.index.arms[arm].finger_qpos_adr
        return float(self.data.qpos[a[0]] - self.data.qpos[a[1]])

    def base_qpos(self) -> np.ndarray:
        """A copy of the full live configuration (nq,)."""
        return self.data.qpos.copy()

    def cube_on_top_of(self, cube: str) -> str | None:
        """A present cube resting on ``cube`` (centre above its top face, footprints overlapping)."""
        p, _ = self.cube_pose(cube)
        s = self.index.cube_size[cube]
        for other in self.present - self.lost - {cube}:
            if other in self.holding.values():
                continue
            q, _ = self.cube_pose(other)
            so = self.index.cube_size[other]
            if abs(q[0] - p[0]) < (s + so) / 2 * 0.9 and abs(q[1] - p[1]) < (s + so) / 2 * 0.9 \
                    and 0.5 * (s + so) / 2 < q[2] - p[2] < 1.5 * (s + so) / 2:
                return other
        return None

    # ------------------------------------------------------------------ IK
    def solve_ik(self, arm: str, p: np.ndarray, yaw: float, seeds: list[np.ndarray] | None = None,
                 is_valid=None, restarts: int = 10) -> IkResult:
        """Top-down IK for ``arm``'s grip site at ``p`` (MuJoCo frame) with closing axis ``yaw``."""
        res = self.ik[arm].solve(p, top_down_rotation(yaw), self.base_qpos(), seeds=seeds,
                                 restarts=restarts, rng=self.rng, is_valid=is_valid)
        self.counters.ik_ms.append(res.elapsed_ms)
        return res

    def held_relative(self, arm: str, cube: str) -> HeldCube:
        """The pose of ``cube`` in ``arm``'s grip-site frame, now."""
        sp, sr = self.site_pose(arm)
        cp, cr = self.cube_pose(cube)
        return HeldCube(cube, sr.T @ (cp - sp), sr.T @ cr)

    # ------------------------------------------------------------------ commands
    def command(self, arm: str, q: np.ndarray | None = None, gripper: float | None = None) -> None:
        """Set ``arm``'s joint target (7,) [rad] and/or gripper command."""
        cmd = self.commands[arm]
        if q is not None:
            cmd.q = np.asarray(q, dtype=float).copy()
        if gripper is not None:
            cmd.gripper = gripper

    def action(self) -> np.ndarray:
        """The robosuite action vector for the current commands."""
        act = np.zeros(self.env.action_dim)
        for arm in ARMS:
            ix = self.index.arms[arm]
            cmd = self.commands[arm]
            act[ix.action_slice] = cmd.q
            act[ix.gripper_action_index] = OPEN if arm in self.forced_open else cmd.gripper
        return act

    def home_for(self, arm: str) -> np.ndarray:
        """Home configuration of ``arm`` (computed once per session by IK from the nominal posture)."""
        if arm not in self.home_q:
            p = to_sim(HOME_POSITION[arm])
            res = self.ik[arm].solve(p, top_down_rotation(NOMINAL_YAW[arm]), self.base_qpos(),
                                     seeds=[NOMINAL[arm]], restarts=20, rng=np.random.default_rng(7))
            if not res.ok:
                raise RuntimeError(f"no IK for the {arm} home pose: {res.reason}")
            self.home_q[arm] = res.q
        return self.home_q[arm]
