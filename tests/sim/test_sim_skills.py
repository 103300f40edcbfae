"""Real pick-and-place on the simulated Baxter, judged through the symbolic state.

One session for the whole module (building a scene takes seconds); the tests run
in order and each starts from where the previous one left the scene.
"""
from dataclasses import replace

import pytest

from lang2ltl.actions import Action
from lang2ltl.world import parse_world
from sim.session import SimConfig, SimSession

pytestmark = pytest.mark.sim

WORLD = {"objects": [
    {"id": "r1", "type": "cube", "color": "red", "position": [-0.05, 0.20, 0.02]},
    {"id": "b1", "type": "cube", "color": "blue", "position": [-0.12, 0.30, 0.02]},
    {"id": "g1", "type": "cube", "color": "green", "position": [-0.05, -0.20, 0.02]},
    {"id": "y1", "type": "cube", "color": "yellow", "position": [-0.14, -0.31, 0.02]},
    {"id": "left_bin", "type": "bin", "position": [-0.10, 0.45, 0.0]},
    {"id": "right_bin", "type": "bin", "position": [-0.10, -0.45, 0.0]},
]}


@pytest.fixture(scope="module")
def sim():
    with SimSession(parse_world(WORLD), SimConfig(seed=0)) as session:
        yield session


def test_starts_with_every_cube_on_the_table_and_empty_hands(sim):
    assert sim.state() == {"r1": "table", "b1": "table", "g1": "table", "y1": "table"}
    assert sim.holding() == {"left": None, "right": None}
    assert sim.time_ms == 0


def test_pick_and_place_into_a_bin(sim):
    picked = sim.execute(Action("pick", "left", "r1"))
    assert picked.ok, picked.detail
    assert sim.state()["r1"] == "held:left" and sim.holding()["left"] == "r1"
    placed = sim.execute(Action("place_in", "left", "r1", "left_bin"))
    assert placed.ok, placed.detail
    assert sim.state()["r1"] == "left_bin"
    assert sim.check_tasks({"r1": "left_bin"}) == []
    assert sim.check_tasks({"r1": "right_bin"}) == ["r1: expected in right_bin, found in left_bin"]
    assert picked.sim_ms > 0 and picked.planning_ms > 0 and picked.ik_ms > 0 and picked.wall_ms > 0


def test_both_arms_pick_in_one_step(sim):
    t0 = sim.time_ms
    left, right = sim.execute_step([Action("pick", "left", "b1"), Action("pick", "right", "g1")])
    assert left.ok and right.ok, (left.detail, right.detail)
    assert sim.holding() == {"left": "b1", "right": "g1"}
    # concurrent: the step took about as long as the longer pick, not the sum
    assert sim.time_ms - t0 < left.sim_ms + right.sim_ms - 1000
    assert left.started_ms == right.started_ms == t0


def test_stacking_onto_a_held_cube_is_a_named_failure(sim):
    res = sim.execute(Action("place_on", "left", "b1", "g1"))
    assert not res.ok and res.failure == "target_held" and "right arm" in res.detail
    assert sim.holding()["left"] == "b1"


def test_two_cube_stack(sim):
    res = sim.execute(Action("place_on", "right", "g1", "y1"))
    assert res.ok, res.detail
    state = sim.state()
    assert state["g1"] == "y1" and state["y1"] == "table"
    assert sim.check_tasks({"g1": "y1", "y1": "table"}) == []


def test_place_on_table_default_goes_back_to_the_start(sim):
    res = sim.execute(Action("place_on_table", "left", "b1"))
    assert res.ok, res.detail
    assert sim.state()["b1"] == "table"
    x, y, _ = sim.positions()["b1"]
    assert abs(x - -0.12) < 0.02 and abs(y - 0.30) < 0.02


def test_ordinary_failures_are_results_not_exceptions(sim):
    assert sim.execute(Action("place_in", "left", "b1", "left_bin")).failure == "not_holding"
    blocked = sim.execute(Action("pick", "right", "y1"))
    assert blocked.failure == "target_blocked" and "g1 is on top of y1" in blocked.detail
    far = sim.execute(Action("pick", "left", "g1"))
    assert far.failure == "unreachable"


def test_planning_timeout_is_named(sim):
    saved = sim.skill_config
    sim.skill_config = replace(saved, planning_timeout_s=1e-6)
    try:
        res = sim.execute(Action("pick", "left", "b1"))
    finally:
        sim.skill_config = saved
    assert not res.ok and res.failure == "planning_timeout"
    home = sim.execute(Action("home", "left"))
    assert home.ok


def test_report_lists_results_and_final_state(sim):
    rep = sim.report()
    assert rep["final_state"] == sim.state()
    assert rep["holding"] == {"left": None, "right": None}
    assert rep["weld_fallback_uses"] == 0 and rep["interrupted"] is False
    assert [r["action"]["action"] for r in rep["results"]][:3] == ["pick", "place_in", "pick"]
    assert all(k.endswith("_ms") for k in rep["timings"] if k not in ("ik_calls", "video_frames"))
    import json
    json.dumps(rep)
