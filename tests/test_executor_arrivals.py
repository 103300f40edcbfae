"""The symbolic environment senses arriving cubes while an arm still holds a completed request."""
from lang2ltl.executor import run_symbolic
from lang2ltl.groundings import sentence
from lang2ltl.pipeline import evaluate
from lang2ltl.world import parse_world

WORLD = parse_world({"objects": [
    {"id": "r1", "type": "cube", "color": "red", "position": [-0.002, 0.136, 0.02]},
    {"id": "b1", "type": "cube", "color": "blue", "position": [-0.022, -0.113, 0.02]},
    {"id": "r2", "type": "cube", "color": "red", "position": [-0.172, 0.156, 0.02]},
    {"id": "b2", "type": "cube", "color": "blue", "position": [-0.154, -0.205, 0.02], "arrives_at_ms": 3000},
    {"id": "r3", "type": "cube", "color": "red", "position": [-0.058, 0.26, 0.02], "arrives_at_ms": 7000},
    {"id": "left_bin", "type": "bin", "position": [-0.1, 0.45, 0.0]},
    {"id": "right_bin", "type": "bin", "position": [-0.1, -0.45, 0.0]},
]})
ROOTS = ["sort(object=all(type=cube, rel=on(table)))", "repeat(sort(object=all(type=cube)))"]


def _outcome():
    roots = [sentence(i, "", [r], WORLD).root for i, r in enumerate(ROOTS)]
    return evaluate(WORLD, roots, ["Sort the cubes on the table by colour.", "Keep sorting as they show up."])


def test_every_arrival_is_sensed_and_sorted():
    out = _outcome()
    assert out.compiled.model.arrivals == ("b2", "r3")
    assert out.run.final_state == {"r1": "left_bin", "r2": "left_bin", "r3": "left_bin", "b1": "right_bin",
                                   "b2": "right_bin"}


def test_a_prediction_uses_only_the_arrivals_that_happened():
    out = _outcome()
    one = run_symbolic(out.compiled, out.controller, arrivals=1)
    assert one.final_state == {"r1": "left_bin", "r2": "left_bin", "b1": "right_bin", "b2": "right_bin"}
    none = run_symbolic(out.compiled, out.controller, arrivals=0)
    assert set(none.final_state) == {"r1", "r2", "b1"}
