"""A stacking run (2 cubes): the tower is judged by support and by alignment."""
import pytest

from e2e_support import actions, roots, run

pytestmark = pytest.mark.sim

WORLD = {"objects": [
    {"id": "r1", "type": "cube", "color": "red", "position": [-0.10, 0.18, 0.02]},
    {"id": "b1", "type": "cube", "color": "blue", "position": [0.02, 0.28, 0.02]},
]}


def test_stacking_two_cubes_builds_an_aligned_tower(tmp_path, capsys):
    code, out, err, rep, _ = run(tmp_path, capsys, "Put the blue cube on the red cube.", "--no-video", world=WORLD)
    assert code == 0, err
    assert roots(rep) == [["place(object=b1, region=on(r1))"]]
    assert actions(rep) == [("pick", "b1", True), ("place_on", "b1", True)]
    assert rep["final_state"] == {"r1": "table", "b1": "r1"}
    assert rep["judgement"] == {**rep["judgement"], "ok": True, "mismatches": [], "task_failures": []}
    b1, r1 = rep["sim"]["positions"]["b1"], rep["sim"]["positions"]["r1"]
    assert max(abs(b1[0] - r1[0]), abs(b1[1] - r1[1])) < 0.015      # aligned within 1.5 cm
    assert abs(b1[2] - r1[2] - 0.04) < 0.005                          # resting on it
