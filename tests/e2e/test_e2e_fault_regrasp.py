"""Faults in the loop: a forced release is a lost grasp the controller handles by picking again, and a
knocked cube makes the scene differ from the controller's model, so the spec is rebuilt from the scene."""
import pytest

from e2e_support import actions, roots, run, write_json

pytestmark = pytest.mark.sim

STACK_WORLD = {"objects": [
    {"id": "r1", "type": "cube", "color": "red", "position": [0.05, 0.35, 0.02]},
    {"id": "b1", "type": "cube", "color": "blue", "position": [-0.20, 0.12, 0.02]},
]}


def test_forced_release_is_seen_as_grasp_lost_and_the_controller_picks_again(tmp_path, capsys):
    faults = write_json(tmp_path / "faults.json", [{"kind": "release", "arm": "left"}])  # mid-transit, holding
    code, out, err, rep, _ = run(tmp_path, capsys, "Put the red cube on the blue cube.", "--no-video",
                                 "--faults", faults, "--grasp-retries", "0", world=STACK_WORLD)
    assert code == 0, err
    assert roots(rep) == [["place(object=r1, region=on(b1))"]]
    assert rep["options"]["grasp_retries"] == 0 and rep["sim"]["grasp_retries"] == 0
    # The skill reported the drop, the controller saw lost_left, and its next moves picked r1 again.
    assert actions(rep) == [("pick", "r1", True), ("place_on", "r1", False), ("pick", "r1", True),
                            ("place_on", "r1", True)]
    assert rep["actions"][1]["failure"] == "grasp_lost"
    lost_steps = [s["step"] for s in rep["controller_steps"] if s["inputs"].get("lost_left")]
    assert len(lost_steps) == 1
    repick = next(a for a in rep["actions"][2:] if a["action"]["action"] == "pick")
    assert repick["step"] >= lost_steps[0]
    assert rep["losses"][0]["object"] == "r1" and rep["replans"] == []
    assert "grasp lost: the left arm dropped r1" in out
    assert rep["final_state"] == {"r1": "b1", "b1": "table"} and rep["judgement"]["ok"]


def test_a_knocked_cube_makes_the_loop_replan_from_the_scene(tmp_path, capsys):
    world = {"objects": [
        {"id": "b1", "type": "cube", "color": "blue", "position": [-0.05, 0.22, 0.02]},
        {"id": "r1", "type": "cube", "color": "red", "position": [-0.05, 0.22, 0.06], "on": "b1"},
        {"id": "left_bin", "type": "bin", "position": [-0.10, 0.45, 0.0]},
    ]}
    faults = write_json(tmp_path / "faults.json", [{"at_ms": 1000, "kind": "knock", "object": "r1"}])
    code, out, err, rep, run_dir = run(tmp_path, capsys, "Put the red cube in the left bin.", "--no-video",
                                       "--faults", faults, "--grasp-retries", "0", world=world)
    assert code == 0, err
    assert roots(rep) == [["place(object=r1, region=in(left_bin))"]]
    assert len(rep["replans"]) == 1 and "knocked" in rep["replans"][0]["reason"]
    assert [c["why"].split(":")[0] for c in rep["controllers"]] == ["the whole text, on the starting world",
                                                                    "re-plan 1"]
    assert (run_dir / "controllers" / "1.structuredslugs").exists()
    assert actions(rep)[-2:] == [("pick", "r1", True), ("place_in", "r1", True)]
    assert rep["final_state"] == {"b1": "table", "r1": "left_bin"} and rep["judgement"]["ok"]
