"""Controllers: reset/step (Mealy), named errors on bad inputs, JSON and DOT, symbolic twin."""
from __future__ import annotations

import json

import pytest

from ltl.check import check_controller
from ltl.controller import ExplicitController, SymbolicController
from ltl.errors import ControllerFormatError, EnvironmentViolation
from ltl.slugs import read_structuredslugs
from ltl.synthesis import synthesize

ARM = """\
[INPUT]
# completion signal of the pick action
done
# how many cubes are still on the table
left: 0...3

[OUTPUT]
pick
placed: 0...3

[ENV_INIT]
!done
left = 3

[ENV_TRANS]
# [a1] done follows pick one step later
done' <-> pick
# [a2] a cube leaves the table when a pick completes
(done' & left > 0) -> left' + 1 = left
(!done' | left = 0) -> left' = left

[SYS_INIT]
!pick
placed = 0

[SYS_TRANS]
# [s1] count what was placed
(done' & left > 0) -> placed' = placed + 1
(!done' | left = 0) -> placed' = placed
# [s2] stop when the table is empty
left' = 0 -> !pick'

[SYS_LIVENESS]
# [s3] clear the table
left = 0
"""


@pytest.fixture(scope="module")
def arm():
    spec = read_structuredslugs(ARM, "arm.structuredslugs")
    result = synthesize(spec)
    assert result.realizable
    return spec, result.controller


def test_mealy_run_clears_the_table(arm):
    spec, ctrl = arm
    assert isinstance(ctrl, ExplicitController)
    assert ctrl.inputs == ["done", "left"] and ctrl.outputs == ["pick", "placed"]
    out = ctrl.reset({"done": False, "left": 3})
    assert out == {"pick": False, "placed": 0}
    trace = [out]
    done, left = False, 3
    for _ in range(10):
        nxt_done = trace[-1]["pick"]
        nxt_left = left - 1 if nxt_done and left > 0 else left
        out = ctrl.step({"done": nxt_done, "left": nxt_left})
        trace.append(out)
        done, left = nxt_done, nxt_left
        if left == 0:
            break
    assert left == 0 and trace[-1]["placed"] == 3
    assert all(isinstance(o["pick"], bool) and isinstance(o["placed"], int) for o in trace)
    assert check_controller(spec, ctrl).ok


def test_inputs_breaking_assumptions_raise_named_errors(arm):
    _, ctrl = arm
    ctrl.reset({"done": False, "left": 3})
    with pytest.raises(EnvironmentViolation) as err:
        ctrl.step({"done": True, "left": 3})  # done without a pick
    assert "[a1] done follows pick one step later" in err.value.violated
    with pytest.raises(EnvironmentViolation, match="outside its range"):
        ctrl.step({"done": False, "left": 7})
    with pytest.raises(EnvironmentViolation, match="initial assumptions"):
        ctrl.reset({"done": True, "left": 3})
    with pytest.raises(ValueError, match="missing left"):
        ctrl.step({"done": False})
    with pytest.raises(ValueError, match="unknown colour"):
        ctrl.step({"done": False, "left": 3, "colour": 1})
    with pytest.raises(EnvironmentViolation, match="must be an integer"):
        ctrl.step({"done": False, "left": "3"})


def test_step_before_reset_is_an_error():
    spec = read_structuredslugs(ARM, "arm")
    ctrl = synthesize(spec).controller
    with pytest.raises(RuntimeError, match="reset"):
        ctrl.step({"done": False, "left": 3})


def test_json_layout_is_slugs_plus_documented_extensions(arm):
    spec, ctrl = arm
    data = ctrl.to_json()
    assert data["version"] == 0 and data["slugs"] == "0.0.1"
    assert data["variables"] == ["done", "left@0.0.3", "left@1", "pick", "placed@0.0.3", "placed@1"]
    node0 = data["nodes"]["0"]
    assert set(node0) == {"rank", "state", "trans"} and len(node0["state"]) == 6
    assert data["inputs"] == ["done", "left"] and data["domains"] == {"left": [0, 3], "placed": [0, 3]}
    assert data["initial"] == [0] and data["semantics"] == "slugs" and data["goals"] == 1
    again = ExplicitController.from_json(json.loads(json.dumps(data)))
    assert again.to_json() == data
    assert check_controller(spec, again).ok


def test_plain_slugs_json_is_read_with_the_spec(arm):
    spec, ctrl = arm
    data = ctrl.to_json()
    plain = {k: data[k] for k in ("version", "slugs", "variables", "nodes")}
    again = ExplicitController.from_json(plain, spec=spec)
    assert again.initial == (0,)
    assert check_controller(spec, again).ok
    with pytest.raises(ControllerFormatError, match="needs the spec"):
        ExplicitController.from_json(plain)


@pytest.mark.parametrize("mangle, words", [
    (lambda d: d.update(nodes=[]), "'nodes' must be an object"),
    (lambda d: d["nodes"]["0"].update(trans=[99]), "unknown node 99"),
    (lambda d: d["nodes"]["0"].update(state=[0, 1]), "'state' must list 6 bits"),
    (lambda d: d.update(variables=["x"]), "not among 'variables'"),
    (lambda d: d.update(initial=[42]), "'initial' must list node ids"),
    (lambda d: d["nodes"]["0"].update(rank=-1), "'rank'"),
])
def test_malformed_controller_json(arm, mangle, words):
    _, ctrl = arm
    data = json.loads(json.dumps(ctrl.to_json()))
    mangle(data)
    with pytest.raises(ControllerFormatError, match=words):
        ExplicitController.from_json(data, source="c.json")


def test_dot_lists_states_and_marks_initial(arm):
    _, ctrl = arm
    dot = ctrl.to_dot()
    assert dot.startswith('digraph "controller" {') and dot.rstrip().endswith("}")
    assert "init0 -> n0;" in dot
    assert dot.count("[label=") == ctrl.num_states
    assert "left=3" in dot


def test_symbolic_controller_makes_the_same_moves(arm):
    spec, ctrl = arm
    sym = synthesize(spec, explicit_limit=0).controller
    assert isinstance(sym, SymbolicController) and sym.num_states is None
    assert sym.reset({"done": False, "left": 3}) == ctrl.reset({"done": False, "left": 3})
    for k in range(6):
        node = ctrl.nodes[ctrl.current]
        nxt = ctrl.valuation(node.succ[0])
        ins = {"done": nxt["done"], "left": nxt["left"]}
        assert sym.step(ins) == ctrl.step(ins)
    with pytest.raises(EnvironmentViolation):
        sym.step({"done": not ctrl.valuation(ctrl.current)["pick"], "left": 0})


def test_robotics_semantics_resets_to_the_given_situation():
    text = """\
[INPUT]
door
[OUTPUT]
holding
go
[SYS_TRANS]
go' -> !holding'
[SYS_LIVENESS]
go
"""
    spec = read_structuredslugs(text, "door")
    ctrl = synthesize(spec, robotics_init=True).controller
    assert ctrl.semantics == "robotics"
    assert len(ctrl.initial) == 8  # every (door, holding, go) start must be handled
    assert ctrl.reset({"door": True}, {"holding": True, "go": False}) == {"holding": True, "go": False}
    assert ctrl.reset({"door": True}) == {"holding": False, "go": False}
    assert check_controller(spec, ctrl).ok
    sym = synthesize(spec, robotics_init=True, explicit_limit=0).controller
    assert sym.reset({"door": True}, {"holding": True, "go": False}) == {"holding": True, "go": False}
    assert sym.reset({"door": False}) == ctrl.reset({"door": False})


def test_explicit_machine_is_deterministic_and_reachable_only(arm):
    _, ctrl = arm
    n_in = len(ctrl.input_vars)
    for node in ctrl.nodes:
        ins = [ctrl.nodes[s].values[:n_in] for s in node.succ]
        assert len(ins) == len(set(ins))
    seen = set(ctrl.initial)
    todo = list(ctrl.initial)
    while todo:
        for s in ctrl.nodes[todo.pop()].succ:
            if s not in seen:
                seen.add(s)
                todo.append(s)
    assert seen == set(range(ctrl.num_states))


def test_strategy_relation_contains_every_explicit_move(arm):
    """S_j as one BDD (for export) allows each move the explicit machine makes."""
    spec, _ = arm
    sym = synthesize(spec, explicit_limit=0).controller
    ctrl = synthesize(spec).controller
    strategy = sym.strategy
    enc = strategy.enc
    names = spec.inputs + spec.outputs
    relations = [strategy.relation(j) for j in range(strategy.num_goals)]
    for node in ctrl.nodes:
        cur = enc.state_bits(dict(zip(names, node.values)), names)
        for s in node.succ:
            nxt = enc.state_bits(dict(zip(names, ctrl.nodes[s].values)), names, primed=True)
            assert enc.bdd.let({**cur, **nxt}, relations[node.rank]) == enc.bdd.true


def test_variable_order_choice():
    """FORCE for loosely coupled robot-like specs, slugs' declared order for its benchmarks."""
    import os

    from ltl.encoding import choose_order
    from ltl.slugs import load_spec
    from ltl.spec import Conjunct, Spec, Variable
    from ltl.formula import parse_formula

    n = 6
    ins = [Variable(f"sensed{k}") for k in range(n)]
    outs = [Variable(f"pick{k}") for k in range(n)] + [Variable(f"placed{k}") for k in range(n)]
    trans = [Conjunct(parse_formula(f"pick{k}' -> sensed{k}' & !placed{k}")) for k in range(n)]
    trans += [Conjunct(parse_formula(f"placed{k}' <-> placed{k} | pick{k}")) for k in range(n)]
    assert choose_order(Spec(ins, outs, sys_trans=trans))[0] == "force"
    bench = os.environ.get("GR1_BENCHMARKS", os.path.normpath(
        os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "benchmarks", "gr1")))
    assert choose_order(load_spec(os.path.join(bench, "genbuf", "genbuf_5.slugsin")))[0] == "declared"
