"""A reactive instruction with a cube that arrives during the episode, and one that never does."""
import pytest

from e2e_support import roots, run

pytestmark = pytest.mark.sim

WORLD = {"objects": [
    {"id": "r1", "type": "cube", "color": "red", "position": [-0.05, 0.20, 0.02], "arrives_at_ms": 3000},
    {"id": "r2", "type": "cube", "color": "red", "position": [-0.12, 0.28, 0.02], "arrives_at_ms": 500000},
    {"id": "left_bin", "type": "bin", "position": [-0.10, 0.45, 0.0]},
]}


def test_whenever_instruction_handles_an_arrival_and_is_judged_on_the_cubes_that_appeared(tmp_path, capsys):
    code, out, err, rep, _ = run(tmp_path, capsys, "Whenever you see a red cube, put it in the left bin.",
                                 "--no-video", "--max-sim", "60", world=WORLD)
    assert code == 0, err
    assert roots(rep) == [["whenever(place(object=all(colour=red), region=in(left_bin)))"]]
    assert [(e["object"], e["at_ms"]) for e in rep["sim"]["arrivals"]] == [("r1", 3000.0)]
    # Nothing to do until r1 arrives: the robot waits, senses it, then bins it.
    first = rep["actions"][0]
    assert first["action"] == {"action": "pick", "object": "r1", "arm": "left", "step": first["step"]}
    assert first["started_ms"] >= 3000.0
    assert any(s["inputs"].get("arrived") == 1 for s in rep["controller_steps"])
    # r2 never arrived within the episode: listed as lost and not_arrived, and not judged.
    assert rep["final_state"] == {"r1": "left_bin", "r2": "lost"} and rep["not_arrived"] == ["r2"]
    assert rep["judgement"]["ok"] and rep["judgement"]["compared"] == ["r1"]
    assert rep["prediction"]["arrivals_used"] == 1


def test_a_target_that_arrives_later_is_waited_for(tmp_path, capsys):
    world = {"objects": [
        {"id": "r1", "type": "cube", "color": "red", "position": [0.02, 0.28, 0.02]},
        {"id": "b1", "type": "cube", "color": "blue", "position": [-0.10, 0.18, 0.02], "arrives_at_ms": 20000},
    ]}
    code, out, err, rep, _ = run(tmp_path, capsys, "Put the red cube on the blue cube.", "--no-video", world=world)
    assert code == 0, err
    assert roots(rep) == [["place(object=r1, region=on(b1))"]]
    # The spec tracks b1's arrival, so nothing is put on it before it is there; the loop idles until it comes.
    place = next(a for a in rep["actions"] if a["action"]["action"] == "place_on")
    assert place["ok"] and place["started_ms"] >= 20000.0
    assert rep["final_state"] == {"r1": "b1", "b1": "table"} and rep["judgement"]["ok"]
