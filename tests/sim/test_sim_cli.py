"""``lang2ltl simulate``: exit codes 0, 2, 4 and 130, one-line messages, the report file."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lang2ltl.cli import main

WORLD = {"objects": [
    {"id": "r1", "type": "cube", "color": "red", "position": [-0.05, 0.20, 0.02]},
    {"id": "left_bin", "type": "bin", "position": [-0.10, 0.45, 0.0]},
]}
ROOT = Path(__file__).resolve().parents[2]


def _files(tmp_path, world=WORLD, actions=(), faults=None):
    w = tmp_path / "world.json"
    w.write_text(json.dumps(world))
    a = tmp_path / "actions.json"
    a.write_text(json.dumps(list(actions)))
    out = [str(w), str(a)]
    if faults is not None:
        f = tmp_path / "faults.json"
        f.write_text(json.dumps(faults))
        out += ["--faults", str(f)]
    return out


def _run(args, capsys):
    code = main(["simulate", "--no-progress", *args])
    err = capsys.readouterr().err.strip()
    return code, err


@pytest.mark.parametrize("world, actions, fragment", [
    ({"objects": [{"id": "r1", "type": "cube", "color": "red", "position": [0.35, 0.0, 0.02]}]},
     [], "out of reach of both arms"),
    (WORLD, [{"action": "place_in", "object": "r1", "target": "right_bin", "arm": "left"}], "unknown object 'right_bin'"),
    (WORLD, [{"action": "pick", "object": "r1", "arm": "middle"}], "'arm' must be 'left' or 'right'"),
])
def test_bad_input_exits_2_in_one_line(tmp_path, capsys, world, actions, fragment):
    code, err = _run(_files(tmp_path, world, actions), capsys)
    assert code == 2 and fragment in err and len(err.splitlines()) == 1


def test_video_in_a_missing_directory_exits_2_before_simulating(tmp_path, capsys):
    t = time.perf_counter()
    code, err = _run(_files(tmp_path) + ["--video", str(tmp_path / "no" / "v.mp4")], capsys)
    assert code == 2 and "does not exist" in err
    assert time.perf_counter() - t < 5  # no scene was built


def test_malformed_faults_exit_2(tmp_path, capsys):
    code, err = _run(_files(tmp_path, faults=[{"kind": "release", "arm": "up"}]), capsys)
    assert code == 2 and "fault 0" in err


def test_failed_action_exits_4_naming_it(tmp_path, capsys):
    report = tmp_path / "report.json"
    actions = [{"action": "home", "arm": "left"},
               {"action": "place_in", "object": "r1", "target": "left_bin", "arm": "left"},
               {"action": "home", "arm": "right"}]
    code, err = _run(_files(tmp_path, actions=actions) + ["--report", str(report)], capsys)
    assert code == 4
    assert "left arm: place_in r1 -> left_bin: not_holding" in err and len(err.splitlines()) == 1
    rep = json.loads(report.read_text())
    assert rep["ok"] is False and rep["results"][0]["ok"] is True
    assert rep["failed_action"]["failure"] == "not_holding"
    assert rep["skipped"] == [actions[2]]
    assert rep["final_state"] == {"r1": "table"}


def test_success_exits_0_and_expect_checks_the_final_state(tmp_path, capsys):
    expect = tmp_path / "expect.json"
    expect.write_text(json.dumps({"r1": "left_bin"}))
    report = tmp_path / "report.json"
    code, err = _run(_files(tmp_path, actions=[{"action": "home", "arm": "right"}])
                     + ["--report", str(report), "--seed", "3"], capsys)
    assert code == 0, err
    assert json.loads(report.read_text())["config"]["seed"] == 3
    code, err = _run(_files(tmp_path, actions=[{"action": "home", "arm": "right"}])
                     + ["--expect", str(expect)], capsys)
    assert code == 4 and "task check failed: r1: expected in left_bin, found on the table" in err


def test_ctrl_c_exits_130_with_partial_video_and_report(tmp_path):
    actions = [{"action": "pick", "object": "r1", "arm": "left"},
               {"action": "place_in", "object": "r1", "target": "left_bin", "arm": "left"}] * 3
    args = _files(tmp_path, actions=actions)
    video, report = tmp_path / "v.mp4", tmp_path / "r.json"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "lang2ltl", "simulate", *args, "--no-progress",
                             "--video", str(video), "--size", "64x48", "--render-every", "8",
                             "--report", str(report)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True,
                            env=env, cwd=str(tmp_path))
    try:
        deadline = time.monotonic() + 120
        while not any(p.name.startswith(".v.mp4") for p in tmp_path.iterdir()):  # recording has begun
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline
            time.sleep(0.1)
        time.sleep(1.0)
        os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal does: the whole process group
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err.decode()
    assert "interrupted" in err.decode()
    rep = json.loads(report.read_text())
    assert rep["interrupted"] is True and rep["ok"] is False
    from sim.video import count_frames
    assert count_frames(str(video)) >= 2


def test_unknown_gl_backend_is_bad_input_with_the_install_hint(tmp_path):
    args = _files(tmp_path, actions=[{"action": "home", "arm": "left"}])
    env = dict(os.environ, PYTHONPATH=str(ROOT), MUJOCO_GL="bogus")
    proc = subprocess.run([sys.executable, "-m", "lang2ltl", "simulate", *args, "--video", str(tmp_path / "v.mp4")],
                          capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 2
    assert "apt-get install libosmesa6" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
