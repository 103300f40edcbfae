"""Run an ACTIONS list on the simulated robot and report.

:func:`execute_actions` groups actions into controller steps (actions sharing a
``"step"`` run as one step, possibly with both arms at once; an action without
``step`` is a step of its own), runs them on a :class:`sim.session.SimSession`
and stops at the first failed action: the rest are reported as ``skipped``. The
report (``SimSession.report()`` plus ``skipped``) is JSON-able; its layout is
documented in ``sim/README.md``.
"""
from __future__ import annotations

import logging
from typing import Any, Callable, Iterable, Sequence

from lang2ltl.actions import Action
from lang2ltl.world import World

from .events import Fault
from .session import SimConfig, SimSession
from .skills import SkillResult

logger = logging.getLogger(__name__)


def group_steps(actions: Sequence[Action]) -> list[list[Action]]:
    """Consecutive actions with the same ``step`` form one group; others are alone."""
    groups: list[list[Action]] = []
    for a in actions:
        if groups and a.step is not None and groups[-1][0].step == a.step \
                and a.arm not in {b.arm for b in groups[-1]}:
            groups[-1].append(a)
        else:
            groups.append([a])
    return groups


def execute_actions(world: World, actions: Sequence[Action], config: SimConfig | None = None,
                    faults: Iterable[Fault] = (), expected_final_state: dict[str, str] | None = None,
                    on_result: Callable[[SkillResult], None] | None = None,
                    session: SimSession | None = None) -> dict[str, Any]:
    """Execute ``actions`` in a fresh session of ``world`` (or in ``session``) and return the report.

    Args:
        world: the world (geometry is validated first; a failure raises a ``GeometryError``).
        actions: the ACTIONS list.
        config: session settings (seed, video, retries, planner...).
        faults: scripted faults.
        expected_final_state: when given, task checks run at the end and land in
            ``report["task_failures"]``.
        on_result: called after each action (progress bars).
        session: run in this open session instead of a new one (the caller closes it).

    A ``KeyboardInterrupt`` is re-raised after the session is closed; a caller
    that wants the partial report should pass its own ``session``.
    """
    own = session is None
    sim = session if session is not None else SimSession(world, config, faults)
    skipped: list[dict[str, Any]] = []
    try:
        groups = group_steps(actions)
        failed = False
        for i, group in enumerate(groups):
            if failed:
                skipped.extend(a.to_json() for a in group)
                continue
            for res in sim.execute_step(group):
                if on_result is not None:
                    on_result(res)
                if not res.ok:
                    failed = True
        report = sim.report()
        report["skipped"] = skipped
        if expected_final_state is not None:
            report["task_failures"] = sim.check_tasks(expected_final_state)
            report["ok"] = report["ok"] and not report["task_failures"]
        return report
    finally:
        if own:
            sim.close()
