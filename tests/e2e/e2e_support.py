"""Shared worlds and a runner for the end-to-end tests (``lang2ltl run`` through the real CLI entry point).

Every monologue used here is grounded correctly by the shipped model; each test
first asserts the groundings, so a grounding regression fails as such and not
as a confusing robot failure.
"""
import json
from pathlib import Path

from lang2ltl.cli import main

SORT_WORLD = {"objects": [
    {"id": "r1", "type": "cube", "color": "red", "position": [-0.05, 0.20, 0.02]},
    {"id": "b1", "type": "cube", "color": "blue", "position": [-0.05, -0.20, 0.02]},
    {"id": "left_bin", "type": "bin", "position": [-0.10, 0.45, 0.0]},
    {"id": "right_bin", "type": "bin", "position": [-0.10, -0.45, 0.0]},
]}
SORT_TEXT = "Put the red cube in the left bin. Put the blue cube in the right bin."
SORT_ROOTS = [["place(object=r1, region=in(left_bin))"], ["place(object=b1, region=in(right_bin))"]]


def write_json(path: Path, obj) -> str:
    path.write_text(json.dumps(obj))
    return str(path)


def run(tmp_path: Path, capsys, *args: str, world=SORT_WORLD, out_name: str = "run"):
    """``lang2ltl run --world W --out DIR --no-progress ARGS``: (exit code, stdout, stderr, report or None, run dir)."""
    argv = ["run", "--no-progress", "--out", str(tmp_path / out_name)]
    if world is not None:
        argv += ["--world", write_json(tmp_path / "world.json", world)]
    code = main(argv + list(args))
    cap = capsys.readouterr()
    report_path = tmp_path / out_name / "report.json"
    report = json.loads(report_path.read_text()) if report_path.exists() else None
    return code, cap.out, cap.err, report, tmp_path / out_name


def roots(report) -> list[list[str]]:
    return [g["root"] for g in report["groundings"]]


def actions(report) -> list[tuple[str, str, bool]]:
    """(action, object, ok) of every dispatched action, in order."""
    return [(a["action"]["action"], a["action"].get("object"), a["ok"]) for a in report["actions"]]
