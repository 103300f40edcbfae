"""Streaming: the robot starts after the first sentence; later sentences rebuild the spec from the scene,
and a withdrawn goal is never undone."""
import pytest

from e2e_support import SORT_ROOTS, SORT_TEXT, actions, roots, run

pytestmark = pytest.mark.sim

CANCEL = "Put the red cube in the left bin. Never mind."


def test_streaming_starts_on_the_first_sentence_and_picks_up_the_second(tmp_path, capsys):
    code, out, err, rep, _ = run(tmp_path, capsys, SORT_TEXT, "--no-video", "--stream")
    assert code == 0, err
    assert roots(rep) == SORT_ROOTS
    inp = rep["input"]
    assert inp["pace_ms"] == 2000.0 and inp["input_ms"] == 4000.0
    # Motion starts once sentence 1 is grounded and planned, before sentence 2 has even been said.
    assert 2000.0 < inp["streaming_first_motion_ms"] < 4000.0 < inp["whole_text_first_motion_ms"]
    s0, s1 = rep["sentences"]
    assert s0["delivered_ms"] == 2000.0 and s1["delivered_ms"] == 4000.0
    assert s1["processed_ms"] > rep["input"]["streaming_first_motion_ms"]
    whys = [c["why"] for c in rep["controllers"]]
    assert whys[:2] == ["sentence 1", "sentence 2"] and "prediction" in whys[2]
    assert rep["controllers"][0]["goals"] == ["r1 in left_bin"]
    assert actions(rep)[0] == ("pick", "r1", True)                  # the only goal sentence 1 gave
    assert rep["final_state"] == {"r1": "left_bin", "b1": "right_bin"} and rep["judgement"]["ok"]
    assert "time to first motion" in out and "waiting for the whole text" in out


def test_cancelling_while_the_cube_is_held_puts_it_down(tmp_path, capsys):
    code, out, err, rep, _ = run(tmp_path, capsys, CANCEL, "--no-video", "--stream")
    assert code == 0, err
    assert roots(rep) == [["place(object=r1, region=in(left_bin))"], ["cancel"]]
    # Sentence 2 arrives while r1 is being picked; the rebuilt spec puts the held cube back down.
    assert actions(rep) == [("pick", "r1", True), ("place_on_table", "r1", True)]
    assert rep["controllers"][1]["put_down"] == {"r1": "table"}
    assert rep["final_state"] == {"r1": "table", "b1": "table"}
    assert rep["prediction"]["final_state"]["r1"] == "table" and rep["judgement"]["ok"]


def test_cancelling_after_the_goal_was_achieved_does_not_undo_it(tmp_path, capsys):
    code, out, err, rep, _ = run(tmp_path, capsys, CANCEL, "--no-video", "--stream", "--pace", "20")
    assert code == 0, err
    assert roots(rep) == [["place(object=r1, region=in(left_bin))"], ["cancel"]]
    # r1 is in the bin by the time "Never mind." arrives (40 s): it stays there.
    assert actions(rep) == [("pick", "r1", True), ("place_in", "r1", True)]
    assert rep["controllers"][1]["kept_where_they_are"] == {"r1": "left_bin"}
    assert rep["final_state"]["r1"] == "left_bin"
    # The whole text predicts r1 untouched; streaming's documented exception is applied when judging.
    assert rep["prediction"]["final_state"]["r1"] == "table"
    assert rep["judgement"]["adjusted"] == {"r1": "left_bin"} and rep["judgement"]["ok"]
    assert "not undone" in out


def test_a_missing_object_mid_stream_waits_for_a_later_sentence_to_withdraw_it(tmp_path, capsys):
    text = "Put the purple cube in the left bin. Never mind. Put the red cube in the left bin."
    code, out, err, rep, _ = run(tmp_path, capsys, text, "--no-video", "--stream")
    assert code == 0, err
    assert roots(rep) == [["place(object=missing(colour=purple, type=cube), region=in(left_bin))"], ["cancel"],
                          ["place(object=r1, region=in(left_bin))"]]
    assert "there is no purple cube in the world" in out and "the robot waits for more input" in out
    assert rep["input"]["streaming_first_motion_ms"] > 6000.0       # nothing to do before sentence 3
    assert actions(rep) == [("pick", "r1", True), ("place_in", "r1", True)]
    assert rep["final_state"] == {"r1": "left_bin", "b1": "table"} and rep["judgement"]["ok"]
