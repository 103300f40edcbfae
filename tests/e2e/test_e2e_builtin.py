"""The built-in runs: ``lang2ltl run`` with no arguments (``make run``) and ``--task stacking``."""
import pytest

from e2e_support import run

pytestmark = pytest.mark.sim


def test_no_arguments_runs_the_builtin_sorting_job(tmp_path, capsys):
    code, out, err, rep, _ = run(tmp_path, capsys, "--no-video", world=None)
    assert code == 0, err
    assert rep["world_source"] == "built-in sorting world"
    assert rep["final_state"] == {"r1": "left_bin", "r2": "left_bin", "b1": "right_bin", "b2": "right_bin"}
    assert rep["judgement"]["ok"] and len(rep["actions"]) == 8


def test_task_stacking_runs_its_monologue_on_a_seeded_feasible_world(tmp_path, capsys):
    code, out, err, rep, _ = run(tmp_path, capsys, "--task", "stacking", "--seed", "2", "--no-video", world=None)
    assert code == 0, err
    assert rep["world_source"] == "random stacking world (seed 2)"
    ids = {o["color"]: o["id"] for o in rep["world"]["objects"]}
    assert rep["final_state"] == {ids["red"]: "table", ids["blue"]: ids["red"], ids["green"]: ids["blue"]}
    assert rep["judgement"]["ok"] and rep["judgement"]["task_failures"] == []
