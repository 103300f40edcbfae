"""A short sorting run end to end (2 cubes, 2 bins) with a video and the run directory's files."""
import json

import pytest

from e2e_support import SORT_ROOTS, SORT_TEXT, actions, roots, run
from ltl.controller import ExplicitController
from ltl.slugs import read_structuredslugs
from sim.video import count_frames

pytestmark = pytest.mark.sim


def test_sorting_run_writes_video_report_spec_and_controller(tmp_path, capsys):
    video, report_copy = tmp_path / "sort.mp4", tmp_path / "copy.json"
    code, out, err, rep, run_dir = run(tmp_path, capsys, SORT_TEXT, "--video", str(video), "--size", "96x72",
                                       "--render-every", "20", "--fps", "4", "--report", str(report_copy))
    assert code == 0, err
    assert roots(rep) == SORT_ROOTS
    assert rep["status"] == "success" and rep["ok"] and rep["exit_code"] == 0
    assert rep["final_state"] == {"r1": "left_bin", "b1": "right_bin"}
    assert rep["judgement"]["ok"] and rep["judgement"]["compared"] == ["b1", "r1"]
    assert sorted(actions(rep)) == sorted([("pick", "r1", True), ("place_in", "r1", True),
                                           ("pick", "b1", True), ("place_in", "b1", True)])
    # The stages are printed as they happen.
    for fragment in ('"the red cube" -> r1 (the red cube)', "realizable", "check passed", "step ",
                     "final state: b1: right_bin, r1: left_bin", "verdict: success"):
        assert fragment in out
    # The video decodes, with the frames the report counts: one every 20 control steps plus key frames.
    frames = count_frames(str(video))
    assert frames == rep["video"]["frames"]
    periodic = int(rep["sim"]["timings"]["sim_ms"] // 50 // 20)
    assert periodic <= frames <= periodic + len(rep["actions"]) + 3
    # The run directory holds the spec and the controller, which load back and agree with the report.
    spec = read_structuredslugs((run_dir / "spec.structuredslugs").read_text())
    ctrl = ExplicitController.from_json(json.loads((run_dir / "controller.json").read_text()), spec)
    assert ctrl.num_states == rep["controllers"][0]["controller_states"]
    assert (run_dir / "controller.dot").read_text().startswith("digraph")
    assert json.loads(report_copy.read_text()) == rep
