"""The physical scene: robosuite environments with a Baxter, a table, coloured cubes and fixed bins.

Two environments are registered with robosuite (``robosuite.make`` finds them by
name): ``Lang2LtlSorting`` (cubes and two bins; success when every cube is in a
bin) and ``Lang2LtlStacking`` (cubes on the table; success when they form one
tower). Both are built from a :class:`lang2ltl.world.World`; they differ only in
their robosuite success check, which the benchmark uses as a second opinion
beside :mod:`sim.state`.

The robot is robosuite's ``Baxter`` with ``RethinkGripper`` on both arms, driven by
the BASIC composite controller with one ``JOINT_POSITION`` controller per arm in
*absolute* mode (the planner streams joint targets) plus the two grippers
(-1 opens, +1 closes).

Frames. World files use the CONTRACTS frame: origin at the centre of the table
top, x away from the robot, y to the robot's left, z up, meters. The MuJoCo
frame differs by a translation only: the table top sits at
``TABLE_TOP_Z`` [m] above the MuJoCo origin. :func:`to_sim` and
:func:`from_sim` convert.

Cubes that arrive later (``arrives_at_ms``) exist in the model from the start,
parked on the floor well outside the workspace (``PARK_ORIGIN``), so arrivals
need no model rebuild.
"""
from __future__ import annotations

import logging
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Sequence

import mujoco
import numpy as np
import robosuite
from robosuite.environments.manipulation.manipulation_env import ManipulationEnv
from robosuite.models.arenas import TableArena
from robosuite.models.objects import BoxObject
from robosuite.models.objects.composite.bin import Bin
from robosuite.models.tasks import ManipulationTask
from robosuite.utils.mjcf_utils import new_element

from lang2ltl.world import ARMS, BIN_WALL_HEIGHT, COLOURS, World

from .geometry import BIN_FLOOR_THICKNESS, TABLE_HALF

logger = logging.getLogger(__name__)

#: Height of the table top above the MuJoCo origin [m].
TABLE_TOP_Z = 0.8
#: Table top extent (x depth, y width) and thickness [m]; centred on the CONTRACTS origin.
TABLE_FULL_SIZE = (2 * TABLE_HALF[0], 2 * TABLE_HALF[1], 0.05)
#: Where parked (not yet arrived) cubes wait, in the CONTRACTS frame [m]: on the floor,
#: far in front of the table and out of every camera's default view.
PARK_ORIGIN = (3.0, 0.0, -TABLE_TOP_Z)
#: Spacing between parked cubes along y [m].
PARK_SPACING = 0.1
#: Control frequency of the arm and gripper controllers [Hz]; one control step is 50 ms.
CONTROL_FREQ = 20
#: Joint-position gain of the arm controllers [1/s^2]; with torque compensation this tracks
#: planned paths to about 0.02 rad.
ARM_KP = 150.0
#: Sliding, torsional and rolling friction of cubes. Torsional friction keeps a cube from
#: spinning between the pads.
CUBE_FRICTION = (1.2, 0.01, 0.0001)
#: Cube density [kg/m^3]: a 4 cm cube weighs 38 g.
CUBE_DENSITY = 600.0

#: Registered environment names by task.
ENV_NAMES = {"sorting": "Lang2LtlSorting", "stacking": "Lang2LtlStacking"}


def to_sim(p: Sequence[float]) -> np.ndarray:
    """CONTRACTS-frame point -> MuJoCo-frame point, shape (3,) [m]."""
    return np.array([p[0], p[1], p[2] + TABLE_TOP_Z], dtype=float)


def from_sim(p: Sequence[float]) -> np.ndarray:
    """MuJoCo-frame point -> CONTRACTS-frame point, shape (3,) [m]."""
    return np.array([p[0], p[1], p[2] - TABLE_TOP_Z], dtype=float)


def park_position(index: int) -> np.ndarray:
    """CONTRACTS-frame centre of the ``index``-th parking spot for a 4 cm cube [m]."""
    return np.array([PARK_ORIGIN[0], PARK_ORIGIN[1] + PARK_SPACING * index, PARK_ORIGIN[2] + 0.02])


def arm_controller_config(kp: float = ARM_KP) -> dict[str, Any]:
    """BASIC composite controller: absolute JOINT_POSITION per arm plus the GRIP gripper.

    robosuite 1.5.2 expects the in-memory (flattened) form: ``body_parts`` maps each
    arm name directly to its part config.
    """
    arm = {
        "type": "JOINT_POSITION",
        "input_type": "absolute",
        "impedance_mode": "fixed",
        "input_max": 1, "input_min": -1, "output_max": 0.05, "output_min": -0.05,
        "kp": kp, "damping_ratio": 1.0,
        "kp_limits": [0, 300], "damping_ratio_limits": [0, 10],
        "qpos_limits": None, "interpolation": None, "ramp_ratio": 0.2,
        "gripper": {"type": "GRIP"},
    }
    return {"type": "BASIC", "body_parts": {name: dict(arm) for name in ("right", "left")}}


class FixedBin(Bin):
    """robosuite's four-walled :class:`Bin`, welded to the table (no free joint)."""

    def _get_geom_attrs(self) -> dict[str, Any]:
        attrs = super()._get_geom_attrs()
        attrs["joints"] = None
        return attrs


def _body_name(obj_id: str) -> str:
    return f"w_{obj_id}"


def weld_name(arm: str, cube: str) -> str:
    """Name of the (normally inactive) weld between ``arm``'s hand and ``cube``."""
    return f"weld_{arm}_{cube}"


class Lang2LtlTabletop(ManipulationEnv):
    """A Baxter at a table with the cubes and bins of one world.

    Args:
        world: the world to build; every cube that may ever exist gets a body.
        robots: must be ``"Baxter"`` (kept as an argument for robosuite's signature).
        table_full_size: (x, y, thickness) of the table [m].
        cube_friction: (sliding, torsional, rolling) friction of cubes.
        **kwargs: passed to :class:`ManipulationEnv` (controller configs, renderer flags, ...).
    """

    task = "tabletop"

    def __init__(self, world: World, robots: str | list[str] = "Baxter",
                 table_full_size: Sequence[float] = TABLE_FULL_SIZE,
                 cube_friction: Sequence[float] = CUBE_FRICTION, **kwargs: Any):
        self.world = world
        self.table_full_size = tuple(table_full_size)
        self.table_offset = np.array((0.0, 0.0, TABLE_TOP_Z))
        self.cube_friction = tuple(cube_friction)
        self.cube_models: dict[str, BoxObject] = {}
        self.bin_models: dict[str, FixedBin] = {}
        kwargs.setdefault("gripper_types", "default")
        kwargs.setdefault("initialization_noise", None)
        super().__init__(robots=robots, **kwargs)

    # robosuite hooks -------------------------------------------------------------
    def _load_model(self) -> None:
        super()._load_model()
        robot_model = self.robots[0].robot_model
        robot_model.set_base_xpos(robot_model.base_xpos_offset["table"](self.table_full_size[0]))
        arena = TableArena(table_full_size=self.table_full_size, table_friction=(1.0, 0.005, 0.0001),
                           table_offset=self.table_offset)
        arena.set_origin([0, 0, 0])
        objects = []
        self.cube_models = {}
        self.bin_models = {}
        for obj in self.world.objects:
            if obj.is_cube:
                rgba = [*COLOURS[obj.color or "gray"], 1.0]
                cube = BoxObject(name=_body_name(obj.id), size=[obj.size / 2] * 3, rgba=rgba,
                                 friction=list(self.cube_friction), density=CUBE_DENSITY,
                                 solref=[0.01, 1.0], solimp=[0.95, 0.99, 0.001])
                for geom in cube.get_obj().iter("geom"):
                    if geom.get("group") == "0" or geom.get("contype") != "0":
                        geom.set("condim", "4")
                self.cube_models[obj.id] = cube
                objects.append(cube)
            else:
                b = FixedBin(name=_body_name(obj.id), bin_size=(obj.size, obj.size, BIN_WALL_HEIGHT),
                             wall_thickness=BIN_FLOOR_THICKNESS, transparent_walls=False,
                             use_texture=False, rgba=(0.45, 0.30, 0.18, 1.0), friction=(1.0, 0.005, 0.0001))
                centre = to_sim((obj.position[0], obj.position[1], obj.position[2] + BIN_WALL_HEIGHT / 2))
                b.get_obj().set("pos", " ".join(f"{v:.6f}" for v in centre))
                self.bin_models[obj.id] = b
                objects.append(b)
        self.model = ManipulationTask(mujoco_arena=arena, mujoco_robots=[robot_model],
                                      mujoco_objects=objects)
        # Inactive welds hand<->cube: the explicitly enabled grasp fallback (sim.skills).
        for arm in ARMS:
            for cid, cube in self.cube_models.items():
                self.model.equality.append(new_element(
                    "weld", name=weld_name(arm, cid), body1=f"gripper0_{arm}_eef", body2=cube.root_body,
                    active="false", solref="0.01 1"))

    def _setup_observables(self) -> "OrderedDict[str, Any]":
        # The sim reads physics directly; robosuite's per-substep observables only cost time.
        return OrderedDict()

    def _reset_internal(self) -> None:
        super()._reset_internal()
        parked = 0
        for obj in self.world.cubes:
            model = self.cube_models[obj.id]
            if obj.arrives_at_ms is not None:
                pos = park_position(parked)
                parked += 1
            else:
                pos = np.asarray(obj.position, dtype=float)
            self.sim.data.set_joint_qpos(model.joints[0], np.concatenate([to_sim(pos), [1, 0, 0, 0]]))

    def reward(self, action: Any = None) -> float:
        return float(self._check_success())

    def _check_success(self) -> bool:
        return False

    # helpers for subclasses --------------------------------------------------------
    def _cube_sim_positions(self) -> dict[str, np.ndarray]:
        out = {}
        for cid, model in self.cube_models.items():
            bid = self.sim.model.body_name2id(model.root_body)
            out[cid] = np.array(self.sim.data.body_xpos[bid])
        return out


class Lang2LtlSorting(Lang2LtlTabletop):
    """Sorting: robosuite success when every cube on the table side has been put in some bin."""

    task = "sorting"

    def _check_success(self) -> bool:
        if not self.bin_models:
            return False
        from .state import bin_containing
        pos = self._cube_sim_positions()
        return all(bin_containing(self.world, from_sim(pos[obj.id])) is not None
                   for obj in self.world.present_cubes)


class Lang2LtlStacking(Lang2LtlTabletop):
    """Stacking: robosuite success when the present cubes form one tower (centres within 1.5 cm in x, y)."""

    task = "stacking"

    def _check_success(self) -> bool:
        pos = [from_sim(p) for cid, p in self._cube_sim_positions().items()
               if self.world.get(cid).arrives_at_ms is None]
        if len(pos) < 2:
            return False
        pos.sort(key=lambda p: p[2])
        for below, above in zip(pos, pos[1:]):
            if np.hypot(*(above[:2] - below[:2])) > 0.015 or not 0.03 < above[2] - below[2] < 0.05:
                return False
        return True


# ------------------------------------------------------------------------ model index
@dataclass(frozen=True)
class ArmIndex:
    """Where one arm lives in the MuJoCo model (all arrays are int ids/addresses)."""

    name: str
    joint_names: tuple[str, ...]
    qpos_adr: np.ndarray          # (7,) qpos addresses of the arm joints
    dof_adr: np.ndarray           # (7,) dof addresses of the arm joints
    lower: np.ndarray             # (7,) joint lower limits [rad]
    upper: np.ndarray             # (7,) joint upper limits [rad]
    finger_qpos_adr: np.ndarray   # (2,) qpos addresses of the finger slides
    site_id: int                  # grip site
    geom_ids: frozenset[int]      # every collision geom of the arm and its gripper
    finger_geom_ids: frozenset[int]
    pad_geom_ids: tuple[frozenset[int], frozenset[int]]  # (left pad, right pad)
    action_slice: slice           # arm part of the env action
    gripper_action_index: int     # gripper part of the env action


@dataclass(frozen=True)
class SceneIndex:
    """Names -> MuJoCo ids for everything the skills, planner and state readers touch."""

    arms: dict[str, ArmIndex]
    cube_body: dict[str, int]
    cube_geoms: dict[str, frozenset[int]]
    cube_qpos_adr: dict[str, int]     # start of the free joint's 7 qpos (x y z qw qx qy qz)
    cube_dof_adr: dict[str, int]      # start of the free joint's 6 dofs
    cube_size: dict[str, float]
    bin_geoms: dict[str, frozenset[int]]
    welds: dict[tuple[str, str], int]  # (arm, cube) -> equality id
    table_geom: int
    floor_geom: int
    robot_geoms: frozenset[int]       # every collision geom of the robot (both arms, torso, head, mount)

    def arm_of_geom(self, geom: int) -> str | None:
        for name, arm in self.arms.items():
            if geom in arm.geom_ids:
                return name
        return None

    def cube_of_geom(self, geom: int) -> str | None:
        for cid, geoms in self.cube_geoms.items():
            if geom in geoms:
                return cid
        return None


def _collision_geoms_of_bodies(m: mujoco.MjModel, bodies: set[int]) -> frozenset[int]:
    return frozenset(int(g) for g in range(m.ngeom)
                     if m.geom_bodyid[g] in bodies and (m.geom_contype[g] or m.geom_conaffinity[g]))


def _subtree(m: mujoco.MjModel, root: int) -> set[int]:
    out = {root}
    for b in range(m.nbody):
        p = b
        while p > 0:
            if p in out:
                out.add(b)
                break
            p = int(m.body_parentid[p])
    return out


def build_index(env: Lang2LtlTabletop) -> SceneIndex:
    """Look up the ids of arms, cubes, bins and the table in a built environment."""
    m = env.sim.model._model
    name2id = lambda kind, name: mujoco.mj_name2id(m, kind, name)  # noqa: E731
    robot = env.robots[0]
    split = robot.composite_controller._action_split_indexes
    arms: dict[str, ArmIndex] = {}
    for arm in ARMS:
        joints = tuple(f"robot0_{arm}_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2"))
        jids = [name2id(mujoco.mjtObj.mjOBJ_JOINT, j) for j in joints]
        first_body = name2id(mujoco.mjtObj.mjOBJ_BODY, f"robot0_{arm}_upper_shoulder")
        bodies = _subtree(m, first_body)
        gripper = robot.gripper[arm]
        fingers = [name2id(mujoco.mjtObj.mjOBJ_JOINT, j) for j in gripper.joints]
        pads = tuple(frozenset(name2id(mujoco.mjtObj.mjOBJ_GEOM, g) for g in gripper.important_geoms[k])
                     for k in ("left_fingerpad", "right_fingerpad"))
        finger_geoms = frozenset(name2id(mujoco.mjtObj.mjOBJ_GEOM, g)
                                 for k in ("left_finger", "right_finger") for g in gripper.important_geoms[k])
        lo, hi = split[arm]
        arms[arm] = ArmIndex(
            name=arm, joint_names=joints,
            qpos_adr=np.array([m.jnt_qposadr[j] for j in jids]),
            dof_adr=np.array([m.jnt_dofadr[j] for j in jids]),
            lower=np.array([m.jnt_range[j][0] for j in jids]),
            upper=np.array([m.jnt_range[j][1] for j in jids]),
            finger_qpos_adr=np.array([m.jnt_qposadr[j] for j in fingers]),
            site_id=name2id(mujoco.mjtObj.mjOBJ_SITE, gripper.important_sites["grip_site"]),
            geom_ids=_collision_geoms_of_bodies(m, bodies),
            finger_geom_ids=finger_geoms,
            pad_geom_ids=pads,  # type: ignore[arg-type]
            action_slice=slice(lo, hi),
            gripper_action_index=split[f"{arm}_gripper"][0],
        )
    cube_body, cube_geoms, cube_qpos, cube_dof, cube_size = {}, {}, {}, {}, {}
    for cid, model in env.cube_models.items():
        bid = name2id(mujoco.mjtObj.mjOBJ_BODY, model.root_body)
        jid = name2id(mujoco.mjtObj.mjOBJ_JOINT, model.joints[0])
        cube_body[cid] = bid
        cube_geoms[cid] = _collision_geoms_of_bodies(m, {bid})
        cube_qpos[cid] = int(m.jnt_qposadr[jid])
        cube_dof[cid] = int(m.jnt_dofadr[jid])
        cube_size[cid] = env.world.get(cid).size
    bin_geoms = {bid_: _collision_geoms_of_bodies(m, {name2id(mujoco.mjtObj.mjOBJ_BODY, model.root_body)})
                 for bid_, model in env.bin_models.items()}
    robot_root = name2id(mujoco.mjtObj.mjOBJ_BODY, "robot0_base")
    return SceneIndex(
        arms=arms, cube_body=cube_body, cube_geoms=cube_geoms, cube_qpos_adr=cube_qpos,
        cube_dof_adr=cube_dof, cube_size=cube_size, bin_geoms=bin_geoms,
        welds={(arm, cid): name2id(mujoco.mjtObj.mjOBJ_EQUALITY, weld_name(arm, cid))
               for arm in ARMS for cid in env.cube_models},
        table_geom=name2id(mujoco.mjtObj.mjOBJ_GEOM, "table_collision"),
        floor_geom=name2id(mujoco.mjtObj.mjOBJ_GEOM, "floor"),
        robot_geoms=_collision_geoms_of_bodies(m, _subtree(m, robot_root)),
    )


def make_scene(world: World, task: str | None = None, control_freq: int = CONTROL_FREQ,
               arm_kp: float = ARM_KP, **kwargs: Any) -> Lang2LtlTabletop:
    """Build and reset the robosuite environment for ``world``.

    ``task`` is ``"sorting"`` or ``"stacking"``; by default a world with bins is a
    sorting scene. No renderer is attached: :mod:`sim.video` renders offscreen itself.
    """
    if task is None:
        task = "sorting" if world.bins else "stacking"
    if task not in ENV_NAMES:
        raise ValueError(f"unknown task {task!r}; known: {', '.join(ENV_NAMES)}")
    env = robosuite.make(
        ENV_NAMES[task], world=world, robots="Baxter", controller_configs=arm_controller_config(arm_kp),
        has_renderer=False, has_offscreen_renderer=False, use_camera_obs=False,
        ignore_done=True, hard_reset=False, control_freq=control_freq, horizon=10**9,
        **kwargs)
    env.reset()
    return env
