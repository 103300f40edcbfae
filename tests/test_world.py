"""World files: schema validation with named errors, and spatial facts."""
import json

import pytest

from lang2ltl.world import (BadSupport, DuplicateId, SchemaError, UnknownColour, UnknownObject,
                            final_state_problems, load_world, parse_world)

CONTRACT_EXAMPLE = {"objects": [
    {"id": "r1", "type": "cube", "color": "red", "position": [0.02, 0.15, 0.02]},
    {"id": "b1", "type": "cube", "color": "blue", "position": [0.02, 0.15, 0.06], "on": "r1"},
    {"id": "g1", "type": "cube", "color": "green", "position": [0.0, -0.2, 0.02], "held_by": "right"},
    {"id": "left_bin", "type": "bin", "position": [-0.10, 0.45, 0.0]},
]}


def test_contract_example_loads_with_supports():
    world = parse_world(CONTRACT_EXAMPLE)
    assert world.initial_state() == {"r1": "table", "b1": "r1", "g1": "held:right"}
    assert [b.id for b in world.bins] == ["left_bin"]


def test_round_trip_json(tmp_path):
    world = parse_world(CONTRACT_EXAMPLE)
    path = tmp_path / "w.json"
    path.write_text(json.dumps(world.to_json()))
    assert load_world(path) == world


def _with(**changes):
    objs = [dict(o) for o in CONTRACT_EXAMPLE["objects"]]
    objs[0].update(changes)
    return {"objects": objs}


@pytest.mark.parametrize("data, error, fragment", [
    (_with(id="b1"), DuplicateId, "duplicate id 'b1'"),
    (_with(color="rde"), UnknownColour, "did you mean 'red'"),
    (_with(on="r9"), UnknownObject, "unknown object 'r9'"),
    (_with(on="b1"), BadSupport, "support cycle"),
    (_with(postion=[0, 0, 0]), SchemaError, "did you mean 'position'"),
    (_with(type="sphere"), SchemaError, "'type' must be one of"),
    (_with(position=[0, 0]), SchemaError, "three finite numbers"),
    (_with(held_by="right"), BadSupport, "which is held"),
    ({"objects": []}, SchemaError, "non-empty list"),
    ([1, 2], SchemaError, "JSON object"),
])
def test_schema_errors_are_named(data, error, fragment):
    with pytest.raises(error) as info:
        parse_world(data, "w.json")
    assert fragment in str(info.value)
    assert str(info.value).startswith("w.json")
    assert "\n" not in str(info.value)


def test_second_cube_on_same_cube_is_bad_support():
    data = json.loads(json.dumps(CONTRACT_EXAMPLE))
    data["objects"].append({"id": "y1", "type": "cube", "color": "yellow",
                            "position": [0.02, 0.15, 0.06], "on": "r1"})
    with pytest.raises(BadSupport, match="already carries 'b1'"):
        parse_world(data)


def test_malformed_json_names_line(tmp_path):
    from lang2ltl.errors import BadInput
    path = tmp_path / "w.json"
    path.write_text('{"objects": [\n  {"id": "r1",,}\n]}')
    with pytest.raises(BadInput, match=r"w.json:2:\d+: malformed JSON"):
        load_world(path)


def test_stack_and_bin_facts():
    world = parse_world({"objects": [
        {"id": "r1", "type": "cube", "color": "red", "position": [0.0, 0.2, 0.02]},
        {"id": "b1", "type": "cube", "color": "blue", "position": [0.0, 0.2, 0.06], "on": "r1"},
        {"id": "g1", "type": "cube", "color": "green", "position": [0.0, 0.2, 0.10], "on": "b1"},
        {"id": "y1", "type": "cube", "color": "yellow", "position": [-0.1, 0.45, 0.02], "on": "lb"},
        {"id": "lb", "type": "bin", "position": [-0.1, 0.45, 0.0]},
    ]})
    f = world.facts
    assert f.stack("b1") == ["r1", "b1", "g1"]
    assert f.top_of_stack("r1") == "g1" and f.bottom_of_stack("g1") == "r1"
    assert f.below("b1") == "r1" and f.above("b1") == "g1" and f.above("g1") is None
    assert f.is_clear("g1") and not f.is_clear("r1")
    assert f.bin_of("y1") == "lb" and f.bin_of("r1") is None
    assert f.contents("lb") == ["y1"]


def test_order_extremes_middle_nearest_adjacent():
    world = parse_world({"objects": [
        {"id": "a", "type": "cube", "color": "red", "position": [0.0, 0.30, 0.02]},
        {"id": "b", "type": "cube", "color": "red", "position": [0.05, 0.10, 0.02]},
        {"id": "c", "type": "cube", "color": "red", "position": [0.20, -0.25, 0.02]},
        {"id": "d", "type": "cube", "color": "blue", "position": [0.05, 0.02, 0.02]},
    ]})
    f = world.facts
    reds = ["a", "b", "c"]
    assert f.order(reds, "left") == ["a", "b", "c"]
    assert f.extreme(reds, "left") == "a" and f.extreme(reds, "right") == "c"
    assert f.extreme(reds, "front") == "c" and f.extreme(reds, "back") == "a"
    assert f.middle(reds) == "b"
    assert f.rank("b", reds, "left") == 1
    assert f.nearest("d", reds) == "b"
    assert f.is_adjacent("b", "d") and not f.is_adjacent("a", "c")
    assert f.side("a") == "left" and f.side("c") == "right"
    assert f.is_left_of("a", "b") and f.is_in_front_of("c", "a")


def test_final_state_problems():
    world = parse_world(CONTRACT_EXAMPLE)
    assert final_state_problems(world, {"r1": "left_bin", "b1": "held:left", "g1": "lost"}) == []
    assert final_state_problems(world, {"zz": "table", "r1": "nowhere"}) == [
        "'zz' is not a cube of the world", "'r1': unknown support 'nowhere'"]


def test_middle_is_the_middle_of_a_row_or_of_a_stack():
    from lang2ltl.spatial import satisfies
    from lang2ltl.symbols import parse_symbol
    middle = parse_symbol("middle")
    world = parse_world({"objects": [
        {"id": "r1", "type": "cube", "color": "red", "position": [0.0, 0.20, 0.02]},
        {"id": "b1", "type": "cube", "color": "blue", "position": [0.0, 0.20, 0.06], "on": "r1"},
        {"id": "g1", "type": "cube", "color": "green", "position": [0.0, 0.20, 0.10], "on": "b1"},
        {"id": "y1", "type": "cube", "color": "yellow", "position": [0.0, -0.10, 0.02]},
        {"id": "y2", "type": "cube", "color": "yellow", "position": [0.0, -0.15, 0.02]},
        {"id": "y3", "type": "cube", "color": "yellow", "position": [0.0, -0.20, 0.02]}]})
    assert satisfies(world, "b1", middle, ["r1", "b1", "g1"])       # "the one in the middle of the stack"
    assert not satisfies(world, "g1", middle, ["r1", "b1", "g1"])
    assert satisfies(world, "y2", middle, ["y1", "y2", "y3"])       # "the middle yellow one"
    assert not satisfies(world, "y1", middle, ["y1", "y2", "y3"])
