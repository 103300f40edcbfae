"""Arrivals and faults reflected in the symbolic state."""
import pytest

from lang2ltl.actions import Action
from lang2ltl.world import parse_world
from sim.events import parse_faults
from sim.session import SimConfig, SimSession

pytestmark = pytest.mark.sim

WORLD = {"objects": [
    {"id": "g1", "type": "cube", "color": "green", "position": [-0.05, -0.20, 0.02]},
    {"id": "k1", "type": "cube", "color": "black", "position": [-0.15, -0.32, 0.02]},
    {"id": "y1", "type": "cube", "color": "yellow", "position": [-0.05, 0.25, 0.02], "arrives_at_ms": 1500},
    {"id": "left_bin", "type": "bin", "position": [-0.10, 0.45, 0.0]},
]}
FAULTS = [{"kind": "release", "arm": "right"},
          {"at_ms": 500, "kind": "knock", "object": "k1", "velocity": [0.0, -3.0, 1.5]}]


@pytest.fixture(scope="module")
def sim():
    world = parse_world(WORLD)
    with SimSession(world, SimConfig(seed=1), faults=parse_faults(FAULTS, world)) as session:
        yield session


def test_arriving_cube_is_absent_then_arrives_on_time(sim):
    assert "y1" not in sim.state()
    early = sim.execute(Action("pick", "left", "y1"))
    assert early.failure == "object_missing" and "not arrived" in early.detail
    sim.idle(2000)
    assert sim.state()["y1"] == "table"
    arrivals = [e for e in sim.drain_events() if e.kind == "arrival"]
    assert [(e.object, e.at_ms) for e in arrivals] == [("y1", 1500.0)]
    x, y, _ = sim.positions()["y1"]
    assert abs(x + 0.05) < 0.01 and abs(y - 0.25) < 0.01


def test_knocked_off_cube_is_lost(sim):
    assert sim.state()["k1"] == "lost"
    kinds = [(e.kind, e.object) for e in sim.ctx.events]
    assert ("fault", "k1") in kinds and ("cube_lost", "k1") in kinds
    assert sim.execute(Action("pick", "right", "k1")).failure == "object_missing"


def test_forced_release_during_transit_drops_the_cube(sim):
    picked = sim.execute(Action("pick", "right", "g1"))
    assert picked.ok, picked.detail
    assert sim.state()["g1"] == "held:right"
    res = sim.execute(Action("home", "right"))
    assert not res.ok and res.failure == "grasp_lost"
    sim.idle(1000)
    assert sim.holding()["right"] is None
    assert sim.state()["g1"] == "table"
    events = sim.drain_events()
    assert [(e.kind, e.arm) for e in events if e.kind in ("fault", "grasp_lost")] == [
        ("fault", "right"), ("grasp_lost", "right")]


def test_arrived_cube_can_be_used(sim):
    res = sim.execute(Action("pick", "left", "y1"))
    assert res.ok, res.detail
    assert sim.state()["y1"] == "held:left"
    rep = sim.report()
    assert [a["object"] for a in rep["arrivals"]] == ["y1"]
    assert {f["fault"]["kind"] for f in rep["faults"]} == {"release", "knock"}
