"""``lang2ltl synth`` and ``lang2ltl check`` through the real CLI: exit codes, outputs, bad input."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import pytest

from lang2ltl.cli import main

BENCH = os.environ.get("GR1_BENCHMARKS", os.path.normpath(
    os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "benchmarks", "gr1")))
EXAMPLES = os.path.join(BENCH, "slugs-examples")

ROBOT = """\
[INPUT]
done
[OUTPUT]
pick
[ENV_INIT]
!done
[ENV_TRANS]
# [a1] done follows pick
done' <-> pick
[SYS_INIT]
!pick
[SYS_LIVENESS]
# [s1] get it done
done
"""


def run_cli(*args, capsys):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_synth_realizable_writes_controller_and_dot(tmp_path, capsys):
    spec = tmp_path / "robot.structuredslugs"
    spec.write_text(ROBOT)
    out_json, out_dot = tmp_path / "c.json", tmp_path / "c.dot"
    code, out, err = run_cli("synth", str(spec), "--out", str(out_json), "--dot", str(out_dot), capsys=capsys)
    assert code == 0, err
    assert "realizable; explicit controller with" in out
    data = json.loads(out_json.read_text())
    assert data["version"] == 0 and data["inputs"] == ["done"]
    assert out_dot.read_text().startswith("digraph")
    code, out, err = run_cli("check", str(spec), str(out_json), capsys=capsys)
    assert code == 0 and "correct:" in out


def test_synth_json_summary(tmp_path, capsys):
    spec = tmp_path / "robot.structuredslugs"
    spec.write_text(ROBOT)
    code, out, _ = run_cli("synth", str(spec), "--json", capsys=capsys)
    data = json.loads(out)
    assert code == 0
    assert data["realizable"] is True and data["states"] >= 2 and data["core"] == []
    for key in ("synth_ms", "realizability_ms", "strategy_ms"):
        assert isinstance(data[key], float)


def test_synth_unrealizable_prints_core_and_run(tmp_path, capsys):
    spec = tmp_path / "bad.structuredslugs"
    spec.write_text(ROBOT + "[SYS_TRANS]\n# [s2] never pick\n!pick'\n")
    code, out, _ = run_cli("synth", str(spec), capsys=capsys)
    assert code == 3
    assert "unrealizable: `[s2] never pick` and `[s1] get it done` cannot both hold" in out or \
        "unrealizable: `[s1] get it done` and `[s2] never pick` cannot both hold" in out
    assert "How the environment wins:" in out and "step 0:" in out
    code, out, _ = run_cli("synth", str(spec), "--json", capsys=capsys)
    data = json.loads(out)
    assert code == 3 and data["realizable"] is False and data["states"] is None
    assert sorted(data["core"]) == ["[s1] get it done", "[s2] never pick"]


def test_robotics_flag(capsys):
    path = os.path.join(EXAMPLES, "semantics_diference.slugsin")
    assert run_cli("synth", path, capsys=capsys)[0] == 0
    assert run_cli("synth", path, "--robotics-init", capsys=capsys)[0] == 3


def test_check_finds_a_broken_controller(tmp_path, capsys):
    spec = tmp_path / "robot.structuredslugs"
    spec.write_text(ROBOT)
    ctrl = tmp_path / "c.json"
    assert run_cli("synth", str(spec), "--out", str(ctrl), capsys=capsys)[0] == 0
    data = json.loads(ctrl.read_text())
    for node in data["nodes"].values():  # never pick: liveness fails
        node["state"][1] = 0
    ctrl.write_text(json.dumps(data))
    code, out, _ = run_cli("check", str(spec), str(ctrl), capsys=capsys)
    assert code == 1 and "violation:" in out and "step 0:" in out


def test_symbolic_controller_cannot_be_written(tmp_path, capsys):
    spec = tmp_path / "robot.structuredslugs"
    spec.write_text(ROBOT)
    code, _, err = run_cli("synth", str(spec), "--out", str(tmp_path / "c.json"), "--explicit-limit", "0",
                           capsys=capsys)
    assert code == 2 and "stays symbolic" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "c.json").exists()


BAD_SPECS = {
    "malformed": ("[INPUT]\na\n[SYS_TRANS]\na & & a\n", ":4: "),
    "unknown_section": ("[INPUTS]\na\n", ":1: unknown section"),
    "undeclared": ("[INPUT]\na\n[SYS_TRANS]\nb'\n", ":4: undeclared variable 'b'"),
    "prime_in_init": ("[INPUT]\na\n[ENV_INIT]\na'\n", ":4: primed variable a'"),
    "out_of_range": ("[OUTPUT]\nx: 0...3\n[SYS_INIT]\nx = 9\n", ":4: integer literal 9 is outside the range 0...3"),
    "empty": ("", ":1: empty specification"),
    "bad_decl": ("[OUTPUT]\nx: 3...1\n", ":2: integer x has an empty range"),
}


@pytest.mark.parametrize("name", sorted(BAD_SPECS))
def test_bad_spec_is_one_line_exit_2(tmp_path, capsys, name):
    text, where = BAD_SPECS[name]
    spec = tmp_path / f"{name}.structuredslugs"
    spec.write_text(text)
    code, out, err = run_cli("synth", str(spec), capsys=capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    assert f"{spec}{where}" in lines[0]
    assert run_cli("check", str(spec), str(spec), capsys=capsys)[0] == 2


def test_garbage_inputs_through_a_real_process(tmp_path):
    """A 10 MB garbage spec, a binary file and a garbage controller: exit 2, one line, fast."""
    garbage = tmp_path / "garbage.structuredslugs"
    garbage.write_bytes(os.urandom(10 * 1024 * 1024))
    small_garbage = tmp_path / "small.slugsin"
    small_garbage.write_bytes(b"\x00\x01 [INPUT]\n" * 1000)
    text_garbage = tmp_path / "text.structuredslugs"
    text_garbage.write_text("lorem ipsum dolor sit amet " * 40_000)
    spec = tmp_path / "robot.structuredslugs"
    spec.write_text(ROBOT)
    ctrl = tmp_path / "ctrl.json"
    ctrl.write_text("{not json")
    env = dict(os.environ, PYTHONPATH=os.getcwd())
    cases = [["synth", str(garbage)], ["synth", str(small_garbage)], ["synth", str(text_garbage)],
             ["check", str(spec), str(ctrl)], ["check", str(spec), str(garbage)],
             ["synth", str(tmp_path / "missing.slugsin")]]
    for args in cases:
        t = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "lang2ltl", *args], capture_output=True, text=True, env=env,
                              timeout=60)
        took = time.perf_counter() - t
        assert proc.returncode == 2, (args, proc.stderr)
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
        assert took < 10, (args, took)
    proc = subprocess.run([sys.executable, "-m", "lang2ltl", "synth", str(garbage)], capture_output=True,
                          text=True, env=env, timeout=60)
    assert "over the" in proc.stderr and ":1:" in proc.stderr
