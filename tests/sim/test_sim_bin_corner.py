"""Picking a cube out of a bin's corner, where an open finger does not fit between the cube and a wall.

The world is sort-14's: its yellow cube starts 4 cm off the left bin's centre along both axes, which
leaves 2 cm to each near wall.
"""
import pytest

from lang2ltl.actions import Action
from lang2ltl.world import parse_world
from sim import skills
from sim.session import SimConfig, SimSession

pytestmark = pytest.mark.sim

WORLD = {"objects": [
    {"id": "y1", "type": "cube", "color": "yellow", "position": [-0.14, 0.41, 0.03], "on": "left_bin"},
    {"id": "b1", "type": "cube", "color": "blue", "position": [-0.014, 0.252, 0.02]},
    {"id": "left_bin", "type": "bin", "position": [-0.1, 0.45, 0.0]},
    {"id": "right_bin", "type": "bin", "position": [-0.1, -0.45, 0.0]},
]}


@pytest.fixture(scope="module")
def sim():
    with SimSession(parse_world(WORLD), SimConfig(seed=0)) as session:
        yield session


def test_a_centred_grasp_of_a_cube_in_the_bin_corner_is_blocked_by_the_wall(sim, monkeypatch):
    monkeypatch.setattr(skills, "OFF_CENTRE_SHIFTS", ())
    picked = sim.execute(Action("pick", "left", "y1"))
    assert not picked.ok and picked.failure == "target_blocked" and "bin_wall" in picked.detail
    assert sim.state()["y1"] == "left_bin"


def test_an_off_centre_grasp_takes_the_cube_out_of_the_corner(sim):
    picked = sim.execute(Action("pick", "left", "y1"))
    assert picked.ok, picked.detail
    assert sim.state()["y1"] == "held:left"
    placed = sim.execute(Action("place_on_table", "left", "y1"))
    assert placed.ok, placed.detail
    assert sim.state()["y1"] == "table"
