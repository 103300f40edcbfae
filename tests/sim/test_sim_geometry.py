"""Geometric validation of worlds, the place_on_table default rule, random layouts and faults files.

No physics here: these run in milliseconds.
"""
import json
import math

import pytest

from lang2ltl.errors import BadInput
from lang2ltl.world import parse_world
from sim.events import BadFaults, parse_faults
from sim.geometry import (REACH, NotResting, OffTable, OutOfReach, Overlap, arms_reaching,
                          validate_geometry)
from sim.layout import GRID, MIN_SPACING, default_table_position, random_world

CONTRACT_EXAMPLE = {"objects": [
    {"id": "r1", "type": "cube", "color": "red", "position": [0.02, 0.15, 0.02]},
    {"id": "b1", "type": "cube", "color": "blue", "position": [0.02, 0.15, 0.06], "on": "r1"},
    {"id": "g1", "type": "cube", "color": "green", "position": [0.0, -0.2, 0.02], "held_by": "right"},
    {"id": "left_bin", "type": "bin", "position": [-0.10, 0.45, 0.0]},
]}


def _world(*cubes, bins=(("left_bin", -0.10, 0.45),)):
    objs = [dict({"type": "cube", "color": "red"}, **c) for c in cubes]
    objs += [{"id": b, "type": "bin", "position": [x, y, 0.0]} for b, x, y in bins]
    return parse_world({"objects": objs}, "w.json")


def test_contract_example_passes_geometry():
    validate_geometry(parse_world(CONTRACT_EXAMPLE), "w.json")


@pytest.mark.parametrize("cube, error, fragment", [
    ({"id": "r1", "position": [0.30, 0.0, 0.02]}, OutOfReach, "out of reach of both arms"),
    ({"id": "r1", "position": [-0.10, 0.66, 0.02]}, OffTable, "off the table"),
    ({"id": "r1", "position": [0.0, 0.2, 0.05]}, NotResting, "floats above the table"),
    ({"id": "r1", "position": [0.0, 0.2, 0.01]}, NotResting, "sinks into the table"),
    ({"id": "r1", "position": [-0.10, 0.45, 0.02]}, Overlap, "overlaps bin 'left_bin'"),
])
def test_bad_cube_geometry_is_named(cube, error, fragment):
    with pytest.raises(error) as info:
        validate_geometry(_world(cube), "w.json")
    assert fragment in str(info.value) and "'r1'" in str(info.value)
    assert info.value.exit_code == 2 and "\n" not in str(info.value)


def test_overlapping_cubes():
    w = _world({"id": "r1", "position": [0.0, 0.2, 0.02]}, {"id": "r2", "position": [0.02, 0.21, 0.02]})
    with pytest.raises(Overlap, match="cubes 'r1' and 'r2' overlap"):
        validate_geometry(w)


def test_cube_off_centre_of_its_support_cannot_rest_on_it():
    w = _world({"id": "r1", "position": [0.0, 0.2, 0.02]},
               {"id": "r2", "position": [0.03, 0.2, 0.06], "on": "r1"})
    with pytest.raises(NotResting, match="3.0 cm off the centre of 'r1'"):
        validate_geometry(w)


def test_stacked_and_binned_cubes_rest():
    validate_geometry(_world({"id": "r1", "position": [0.0, 0.2, 0.02]},
                             {"id": "r2", "position": [0.005, 0.2, 0.06], "on": "r1"},
                             {"id": "r3", "position": [-0.12, 0.44, 0.03], "on": "left_bin"}))
    with pytest.raises(NotResting, match="outside its walls"):
        validate_geometry(_world({"id": "r3", "position": [-0.10, 0.53, 0.03], "on": "left_bin"}))


def test_bin_out_of_reach_or_floating():
    with pytest.raises(OutOfReach, match="bin at"):
        validate_geometry(_world({"id": "r1", "position": [0.0, 0.2, 0.02]}, bins=(("far_bin", 0.25, 0.40),)))
    data = {"objects": [{"id": "r1", "type": "cube", "color": "red", "position": [0.0, 0.2, 0.02]},
                        {"id": "lb", "type": "bin", "position": [-0.1, 0.45, 0.1]}]}
    with pytest.raises(NotResting, match="floor centre has z = 0"):
        validate_geometry(parse_world(data))


def test_arriving_cube_spot_checked_against_start():
    w = _world({"id": "r1", "position": [0.0, 0.2, 0.02]},
               {"id": "r2", "position": [0.0, 0.2, 0.02], "arrives_at_ms": 1000})
    with pytest.raises(Overlap, match="arrival spots count"):
        validate_geometry(w)


def test_reach_regions_mirror_and_overlap_at_the_centre():
    assert REACH["left"].x == REACH["right"].x
    assert REACH["left"].y == (-REACH["right"].y[1], -REACH["right"].y[0])
    assert arms_reaching((-0.05, 0.0, 0.02)) == ["left", "right"]
    assert arms_reaching((-0.05, 0.3, 0.02)) == ["left"]
    assert arms_reaching((0.2, 0.3, 0.02)) == []


@pytest.mark.parametrize("task", ["sorting", "stacking"])
def test_random_worlds_are_valid_spaced_and_two_sided(task):
    for seed in range(25):
        w = random_world(task, seed)
        validate_geometry(w)
        cubes = w.cubes
        assert len(cubes) == (4 if task == "sorting" else 3)
        assert {c.position[1] > 0 for c in cubes} == {True, False}
        for i, a in enumerate(cubes):
            for b in cubes[i + 1:]:
                assert math.dist(a.position, b.position) >= MIN_SPACING - 1e-9
        assert [b.id for b in w.bins] == (["left_bin", "right_bin"] if task == "sorting" else [])
    assert random_world(task, 3) == random_world(task, 3)
    assert random_world(task, 3) != random_world(task, 4)


def test_sorting_worlds_have_two_colours_two_each():
    w = random_world("sorting", 11)
    colours = sorted(c.color for c in w.cubes)
    assert colours == ["blue", "blue", "red", "red"]


def test_default_table_position_keeps_a_free_start():
    w = _world({"id": "r1", "position": [-0.05, 0.2, 0.02]})
    assert default_table_position(w, "r1", "left", occupied=[]) == (-0.05, 0.2, 0.02)


def test_default_table_position_moves_to_nearest_free_grid_point_on_the_arm_side():
    w = _world({"id": "r1", "position": [-0.05, 0.2, 0.02]})
    p = default_table_position(w, "r1", "left", occupied=[(-0.05, 0.2)])
    assert p[2] == 0.02 and p[1] > 0
    assert round(p[0] / GRID, 6).is_integer() and round(p[1] / GRID, 6).is_integer()
    assert math.hypot(p[0] + 0.05, p[1] - 0.2) >= 0.0 and math.hypot(p[0] + 0.05, p[1] - 0.2) < 0.1
    assert math.hypot(p[0] + 0.05, p[1] - 0.2) >= GRID - 0.03
    # a start on the other arm's side is not on this arm's side: the rule moves it across
    q = default_table_position(w, "r1", "right", occupied=[])
    assert q[1] < 0 and REACH["right"].contains(q)


def test_faults_parse_and_reject_malformed():
    w = parse_world(CONTRACT_EXAMPLE)
    faults = parse_faults([{"at_ms": 4000, "kind": "release", "arm": "left"},
                           {"at_ms": 9000, "kind": "knock", "object": "r1"},
                           {"kind": "release", "arm": "right"}], w)
    assert [f.trigger for f in faults] == ["time", "time", "transit"]
    assert faults[1].object == "r1" and faults[1].at_ms == 9000
    for bad, fragment in [({"kind": "slip", "arm": "left"}, "'kind' must be"),
                          ({"kind": "release", "arm": "middle"}, "needs 'arm'"),
                          ({"kind": "knock", "object": "r1"}, "needs 'at_ms'"),
                          ({"kind": "knock", "object": "zz", "at_ms": 1}, "unknown object 'zz'"),
                          ({"kind": "release", "arm": "left", "at_ms": -1}, "non-negative"),
                          ({"kind": "release", "arm": "left", "when": 3}, "unknown field 'when'")]:
        with pytest.raises(BadInput, match=fragment):
            parse_faults([bad], w)
    with pytest.raises(BadFaults, match="JSON list"):
        parse_faults({"kind": "release"}, w)
