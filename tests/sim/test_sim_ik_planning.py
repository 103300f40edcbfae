"""IK and OMPL planning on one built scene, with fixed seeds (no physics stepping)."""
import math

import numpy as np
import pytest

from lang2ltl.world import parse_world
from sim.context import NOMINAL, NOMINAL_YAW
from sim.geometry import REACH
from sim.ik import POS_TOL, ROT_TOL, DlsIk, grasp_yaws, rotation_error, top_down_rotation
from sim.planning import ArmPlanner, CollisionChecker, time_parameterize
from sim.scene import build_index, make_scene, to_sim

WORLD = {"objects": [
    {"id": "r1", "type": "cube", "color": "red", "position": [-0.05, 0.20, 0.02]},
    {"id": "g1", "type": "cube", "color": "green", "position": [-0.05, -0.20, 0.02]},
    {"id": "left_bin", "type": "bin", "position": [-0.10, 0.45, 0.0]},
]}


@pytest.fixture(scope="module")
def scene():
    env = make_scene(parse_world(WORLD))
    index = build_index(env)
    model, data = env.sim.model._model, env.sim.data._data
    checker = CollisionChecker(model, index)
    yield env, index, model, data, checker
    env.close()


def _targets(arm):
    """Points on the documented region's edges and inside it, at grasp and approach height."""
    region = REACH[arm]
    s = region.side
    out = []
    for x in (region.x[0], -0.08, 0.02, region.x[1]):
        for u in (region.inner(x), 0.3, region.u_outer):
            out += [(x, s * u, z) for z in (0.022, 0.122)]
    return out


@pytest.mark.parametrize("arm", ["left", "right"])
def test_top_down_ik_reaches_the_documented_region_collision_free(scene, arm):
    env, index, model, data, checker = scene
    ik = DlsIk(model, index.arms[arm], NOMINAL[arm])
    rng = np.random.default_rng(0)
    base = data.qpos.copy()
    for a in ("left", "right"):
        base[index.arms[a].qpos_adr] = NOMINAL[a]
    checker.configure(arm, base)
    for p in _targets(arm):
        target = to_sim(p)
        for yaw in (NOMINAL_YAW[arm], NOMINAL_YAW[arm] + math.pi / 2):
            res = ik.solve(target, top_down_rotation(yaw), base, seeds=[NOMINAL[arm]],
                           restarts=10, rng=rng, is_valid=checker.is_valid)
            if res.ok:
                break
        assert res.ok, f"{arm} arm, {p}: {res.reason}"
        pos, rot = ik.forward(res.q, base)
        assert np.linalg.norm(pos - target) < POS_TOL
        assert np.linalg.norm(rotation_error(top_down_rotation(yaw), rot)) < ROT_TOL
        assert checker.is_valid(res.q)
        assert np.all(res.q >= index.arms[arm].lower) and np.all(res.q <= index.arms[arm].upper)


def test_ik_out_of_reach_fails_with_a_reason(scene):
    env, index, model, data, checker = scene
    ik = DlsIk(model, index.arms["left"], NOMINAL["left"])
    res = ik.solve(to_sim((0.6, 0.3, 0.02)), top_down_rotation(math.pi), data.qpos.copy(), restarts=3,
                   rng=np.random.default_rng(1))
    assert not res.ok and "mm off" in res.reason


def test_grasp_yaws_are_quarter_turns_nearest_first():
    yaws = grasp_yaws(0.1, preferred=math.pi / 2)
    assert len(yaws) == 4
    assert abs(math.remainder(yaws[0] - (0.1 + math.pi / 2), 2 * math.pi)) < 1e-9
    for a in yaws:
        assert abs(math.remainder((a - 0.1) * 2 / math.pi, 1.0)) < 1e-9


def test_rrtconnect_plans_a_collision_free_path_between_grasp_poses(scene):
    env, index, model, data, checker = scene
    arm = "left"
    ik = DlsIk(model, index.arms[arm], NOMINAL[arm])
    rng = np.random.default_rng(2)
    checker.configure(arm, data.qpos.copy())
    q = [ik.solve(to_sim(p), top_down_rotation(math.pi), data.qpos.copy(), seeds=[NOMINAL[arm]],
                  rng=rng, is_valid=checker.is_valid).q for p in ((-0.2, 0.45, 0.12), (0.05, 0.05, 0.12))]
    planner = ArmPlanner(checker, "RRTConnect", timeout_s=2.0, seed=0)
    res = planner.plan(arm, q[0], q[1], data.qpos.copy())
    assert res.ok, res.detail
    assert np.allclose(res.path[0], q[0]) and np.allclose(res.path[-1], q[1])
    checker.configure(arm, data.qpos.copy())
    for a, b in zip(res.path, res.path[1:]):
        assert checker.segment_valid(a, b, resolution=0.01)
    assert res.planning_ms > 0 and res.checks > 0


def test_planning_names_goal_collision_and_timeout(scene):
    env, index, model, data, checker = scene
    arm = "left"
    ik = DlsIk(model, index.arms[arm], NOMINAL[arm])
    planner = ArmPlanner(checker, "RRTConnect", timeout_s=1.0, seed=0)
    # a goal with the gripper pushed into the table top
    sunk = ik.solve(to_sim((-0.05, 0.3, -0.03)), top_down_rotation(math.pi), data.qpos.copy(),
                    seeds=[NOMINAL[arm]], rng=np.random.default_rng(3))
    assert sunk.ok
    res = planner.plan(arm, NOMINAL[arm], sunk.q, data.qpos.copy())
    assert not res.ok and res.failure == "planning_failed" and "goal configuration in collision" in res.detail
    up = ik.solve(to_sim((0.0, 0.1, 0.15)), top_down_rotation(math.pi), data.qpos.copy(),
                  seeds=[NOMINAL[arm]], rng=np.random.default_rng(3))
    res = planner.plan(arm, NOMINAL[arm], up.q, data.qpos.copy(), timeout_s=1e-6)
    assert not res.ok and res.failure == "planning_timeout"


def test_other_arm_is_an_obstacle(scene):
    env, index, model, data, checker = scene
    base = data.qpos.copy()
    # put the right arm's gripper where the left arm wants to go
    ik_r = DlsIk(model, index.arms["right"], NOMINAL["right"])
    r = ik_r.solve(to_sim((-0.05, 0.0, 0.12)), top_down_rotation(0.0), base, seeds=[NOMINAL["right"]],
                   rng=np.random.default_rng(4))
    assert r.ok
    base[index.arms["right"].qpos_adr] = r.q
    ik_l = DlsIk(model, index.arms["left"], NOMINAL["left"])
    checker.configure("left", base)
    q = ik_l.solve(to_sim((-0.05, 0.0, 0.12)), top_down_rotation(math.pi), base, seeds=[NOMINAL["left"]],
                   rng=np.random.default_rng(4)).q
    assert not checker.is_valid(q)
    assert any("right" in c.geom1 or "right" in c.geom2 for c in checker.describe(q))


def test_time_parameterization_respects_speed_and_ends_at_goal():
    path = np.array([np.zeros(7), np.full(7, 0.5), np.array([1.0, 0.2, 0, 0, 0, 0, -0.4])])
    dt = 0.05
    traj = time_parameterize(path, dt, speed_scale=0.5)
    assert np.allclose(traj[-1], path[-1])
    steps = np.abs(np.diff(np.vstack([path[:1], traj]), axis=0))
    from sim.planning import JOINT_SPEED
    assert np.all(steps <= 0.5 * JOINT_SPEED * dt + 1e-9)
    assert np.abs(traj[0] - path[0]).max() < 0.01  # starts gently
