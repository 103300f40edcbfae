"""The closed loop's mapping between controller variables and a simulator, on a scripted stand-in for the sim.

The stand-in applies actions to a symbolic state and fails the actions a test
scripts; physics is tested end to end in ``tests/e2e``.
"""
from dataclasses import dataclass, field

import pytest

from lang2ltl.groundings import sentence
from lang2ltl.pipeline import evaluate
from lang2ltl.robot import ClosedLoop, Diverged, SkillFailed
from lang2ltl.world import parse_world
from sim.events import Event  # the sim's own event record (a light module: no physics)

WORLD = parse_world({"objects": [
    {"id": "r1", "type": "cube", "color": "red", "position": [-0.05, 0.20, 0.02]},
    {"id": "left_bin", "type": "bin", "position": [-0.10, 0.45, 0.0]},
]})
PUT = "place(object=r1, region=in(left_bin))"


@dataclass
class Result:
    action: object
    ok: bool
    failure: str | None = None
    detail: str = ""
    started_ms: float = 0.0
    sim_ms: float = 1000.0
    wall_ms: float = 1.0
    retries: int = 0


@dataclass
class ScriptedSim:
    """Actions succeed and change a symbolic state, unless ``fail`` scripts (action name, failure) for them."""

    state_: dict = field(default_factory=lambda: {"r1": "table"})
    fail: list = field(default_factory=list)
    drop_to: str = "table"
    time_ms: float = 0.0
    log: list = field(default_factory=list)
    events: list = field(default_factory=list)

    def execute_step(self, actions):
        out = []
        for a in actions:
            self.log.append(a)
            self.time_ms += 1000.0
            if self.fail and self.fail[0][0] == a.action:
                failure = self.fail.pop(0)[1]
                if failure == "grasp_lost":
                    self.state_[a.object] = self.drop_to
                    self.events.append(Event("grasp_lost", self.time_ms, a.object, a.arm, "forced release"))
                out.append(Result(a, False, failure, "scripted"))
                continue
            if a.action == "pick":
                self.state_[a.object] = f"held:{a.arm}"
            elif a.action == "place_on_table":
                self.state_[a.object] = "table"
            else:
                self.state_[a.object] = a.target
            out.append(Result(a, True, detail="done"))
        return out

    def drain_events(self):
        out, self.events = self.events, []
        return out

    def idle(self, ms):
        self.time_ms += ms

    def state(self):
        return dict(self.state_)

    def holding(self):
        held = {"left": None, "right": None}
        for c, s in self.state_.items():
            if s.startswith("held:"):
                held[s.split(":")[1]] = c
        return held

    def positions(self):
        return {"r1": [-0.05, 0.20, 0.02]}


def _loop(sim, max_losses=1):
    out = evaluate(WORLD, [sentence(0, "", [PUT], WORLD).root], ["put the red cube in the left bin"],
                   max_losses=max_losses)
    loop = ClosedLoop(sim, out.compiled, out.controller)
    loop.start()
    return loop, out


def test_successful_skills_become_done_inputs_and_the_loop_settles():
    sim = ScriptedSim()
    loop, out = _loop(sim)
    assert loop.run() == "goals"
    assert [(a.action, a.object) for a in sim.log] == [("pick", "r1"), ("place_in", "r1")]
    done = [s.inputs["done_left"] for s in loop.steps]
    assert True in done and not done[0]
    assert sim.state_ == {"r1": "left_bin"} == out.run.final_state


def test_a_grasp_lost_while_placing_feeds_lost_and_the_controller_picks_again():
    sim = ScriptedSim(fail=[("place_in", "grasp_lost")])
    loop, _ = _loop(sim)
    assert loop.run() == "goals"
    assert [(a.action, a.object) for a in sim.log] == [("pick", "r1"), ("place_in", "r1"), ("pick", "r1"),
                                                       ("place_in", "r1")]
    assert [s.inputs.get("lost_left") for s in loop.steps].count(True) == 1
    assert loop.losses_seen and loop.losses_seen[0]["object"] == "r1"
    assert sim.state_ == {"r1": "left_bin"}


def test_a_second_loss_beyond_max_losses_is_a_divergence_not_an_environment_violation():
    sim = ScriptedSim(fail=[("place_in", "grasp_lost"), ("place_in", "grasp_lost")])
    loop, _ = _loop(sim, max_losses=1)
    with pytest.raises(Diverged, match="more often than the spec allows"):
        loop.run()


def test_a_drop_that_lands_elsewhere_than_the_table_is_a_divergence():
    sim = ScriptedSim(fail=[("place_in", "grasp_lost")], drop_to="left_bin")
    loop, _ = _loop(sim)
    with pytest.raises(Diverged, match="r1: controller believes table, scene has left_bin"):
        loop.run()


def test_a_slip_while_lifting_runs_the_pick_again_without_telling_the_controller():
    sim = ScriptedSim(fail=[("pick", "grasp_lost")])
    loop, _ = _loop(sim)
    assert loop.run() == "goals"
    assert [a.action for a in sim.log] == ["pick", "pick", "place_in"]
    assert not any(s.inputs.get("lost_left") for s in loop.steps)


def test_an_unmodelled_skill_failure_names_the_action_and_the_reason():
    sim = ScriptedSim(fail=[("pick", "planning_failed")])
    loop, _ = _loop(sim)
    with pytest.raises(SkillFailed) as info:
        loop.run()
    assert "left arm: pick r1: planning_failed" in str(info.value)
    assert info.value.exit_code == 4
