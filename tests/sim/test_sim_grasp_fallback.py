"""Grasp verification, bounded retries and the explicitly enabled weld fallback.

A 1 cm cube is too small for the pads (they close 12 mm above the table, over
it), so a friction grasp must fail; that is how the fallback is exercised.
"""
from dataclasses import replace

import pytest

from lang2ltl.actions import Action
from lang2ltl.world import parse_world
from sim.session import SimConfig, SimSession

pytestmark = pytest.mark.sim

WORLD = {"objects": [
    {"id": "s1", "type": "cube", "color": "white", "size": 0.01, "position": [-0.05, 0.20, 0.005]},
    {"id": "left_bin", "type": "bin", "position": [-0.10, 0.45, 0.0]},
]}


@pytest.fixture(scope="module")
def sim():
    with SimSession(parse_world(WORLD), SimConfig(seed=0, grasp_retries=0)) as session:
        yield session


def test_grasp_without_pad_contact_fails_after_the_allowed_retries(sim):
    res = sim.execute(Action("pick", "left", "s1"))
    assert not res.ok and res.failure == "grasp_failed" and "1 attempt(s)" in res.detail
    assert sim.holding()["left"] is None and sim.state()["s1"] == "table"
    assert sim.report()["weld_fallback_uses"] == 0


def test_weld_fallback_only_when_enabled_and_counted(sim):
    sim.skill_config = replace(sim.skill_config, weld_fallback=True, grasp_retries=1)
    res = sim.execute(Action("pick", "left", "s1"))
    assert res.ok and res.weld and res.retries == 1
    assert sim.state()["s1"] == "held:left"
    placed = sim.execute(Action("place_in", "left", "s1", "left_bin"))
    assert placed.ok, placed.detail
    assert sim.state()["s1"] == "left_bin"
    rep = sim.report()
    assert rep["weld_fallback_uses"] == 1 and rep["grasp_retries"] == 1
