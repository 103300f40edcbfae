"""Bad input to ``lang2ltl run``: a one-line message, the CONTRACTS exit code, no traceback, and never a run
directory without a report saying what happened. Ctrl-C keeps the partial video and a report."""
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from e2e_support import SORT_WORLD, run, write_json

ROOT = Path(__file__).resolve().parents[2]


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def _no_dir_or_report_says(run_dir: Path, status: str, message: str) -> None:
    if run_dir.exists():
        rep = json.loads((run_dir / "report.json").read_text())
        assert rep["status"] == status and rep["message"] in message


@pytest.mark.parametrize("text, code, status, fragment", [
    ("", 2, "bad_input", "the text is empty"),
    ("Mettez le cube rouge dans le bac de gauche, s'il vous plaît.", 2, "bad_input", "does not look like English"),
    ("Put the purple cube in the left bin.", 2, "bad_input", "there is no purple cube in the world"),
    ("Put the red cube in the left bin. Never put anything in the left bin.", 3, "unrealizable",
     'sentence 1 ("Put the red cube in the left bin.") and sentence 2 ("Never put anything in the left bin.") '
     "cannot both be done"),
    ("Put the blue cube in the left bin.", 4, "execution_failed", "no arm reaches both b1 and its destination"),
])
def test_bad_text_is_one_line_with_its_exit_code_and_a_report(tmp_path, capsys, text, code, status, fragment):
    got, out, err, rep, run_dir = run(tmp_path, capsys, text, "--no-video")
    line = _one_line(err)
    assert got == code and fragment in line
    _no_dir_or_report_says(run_dir, status, line)
    if rep is not None:
        assert rep["exit_code"] == code and rep["final_state"] is None and rep["actions"] == []
    if code == 3:
        assert rep["core"] == ["[s0]", "[s1]"]


def test_a_5000_word_text_on_stdin_is_over_the_limit(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sys, "stdin", io.StringIO(" ".join(["put the red cube in the left bin"] * 625)))
    got, _, err, _, run_dir = run(tmp_path, capsys, "-", "--no-video")
    assert got == 2 and "over the limit" in _one_line(err) and not run_dir.exists()


def test_a_world_file_with_a_typo_names_the_field(tmp_path, capsys):
    world = {"objects": [dict(SORT_WORLD["objects"][0], colour="red")] + SORT_WORLD["objects"][1:]}
    got, _, err, _, run_dir = run(tmp_path, capsys, "Put the red cube in the left bin.", world=world)
    assert got == 2 and "unknown field 'colour'; did you mean 'color'?" in _one_line(err)
    assert not run_dir.exists()


def test_an_unreachable_cube_is_found_before_anything_moves(tmp_path, capsys):
    world = {"objects": [dict(SORT_WORLD["objects"][0], position=[0.35, 0.0, 0.02])] + SORT_WORLD["objects"][1:]}
    t = time.perf_counter()
    got, _, err, _, run_dir = run(tmp_path, capsys, "Put the red cube in the left bin.", world=world)
    assert got == 2 and "out of reach of both arms" in _one_line(err)
    assert not run_dir.exists() and time.perf_counter() - t < 10   # no scene built, no grounding


def test_a_video_path_that_cannot_be_written_is_bad_input(tmp_path, capsys):
    got, _, err, _, run_dir = run(tmp_path, capsys, "Put the red cube in the left bin.",
                                  "--video", str(tmp_path / "missing" / "v.mp4"))
    assert got == 2 and "does not exist" in _one_line(err) and not run_dir.exists()


@pytest.mark.sim
def test_ctrl_c_mid_run_exits_130_with_the_partial_video_and_a_report(tmp_path):
    world = write_json(tmp_path / "world.json", SORT_WORLD)
    run_dir = tmp_path / "run"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "lang2ltl", "run", "--world", world,
                             "Put the red cube in the left bin. Put the blue cube in the right bin.",
                             "--out", str(run_dir), "--no-progress", "--size", "64x48", "--render-every", "20"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True, env=env,
                            cwd=str(tmp_path), text=True)
    try:
        deadline = time.monotonic() + 120
        for line in proc.stdout:                      # wait for the first action to start
            assert time.monotonic() < deadline
            if "step " in line:
                break
        time.sleep(1.0)
        os.killpg(proc.pid, signal.SIGINT)            # what Ctrl-C in a terminal does
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted" in _one_line(err)
    rep = json.loads((run_dir / "report.json").read_text())
    assert rep["status"] == "interrupted" and rep["interrupted"] is True and rep["exit_code"] == 130
    assert rep["judgement"] is None
    from sim.video import count_frames
    assert count_frames(str(run_dir / "video.mp4")) >= 2
    assert not [p for p in run_dir.iterdir() if p.name.startswith(".")]   # no half-written files
