"""Benchmark of the simulated Baxter: sorting and stacking over seeded random worlds (outside CI).

    .venv/bin/python bench/sim_tasks.py                  # 20 seeds per task, plus 3 with video, plus IK
    .venv/bin/python bench/sim_tasks.py --seeds 3 --video-seeds 1 --out /tmp/b

Tasks:
- sorting: 4 cubes of 2 colours on both sides, 2 bins. The first colour (alphabetically)
  goes to the left bin, the other to the right bin. A cube on the far side from its bin is
  relayed: its own arm sets it down on the centre line, then the other arm bins it. Each
  arm's actions are paired into controller steps, so the arms move together where the
  session allows it.
- stacking: 3 cubes of 3 colours on both sides into one tower on the centre line: the
  arm on the first cube's side sets it down at the tower spot, then each other cube is
  stacked by the arm on its side.

Success: every action succeeds and the session's task checks (final state and stack
alignment within 1.5 cm) pass. Reported: success rate, OMPL planning time per transit
motion (median, p95; straight-line segments are not planned), IK time per call, and
wall-clock against simulated time per episode, without and with video. The IK section
compares DLS (sim.ik) with mink on the same targets.

Results go to bench/results/sim_tasks.{json,md}.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import sim  # noqa: E402,F401  (GL backend default)
from lang2ltl.actions import Action  # noqa: E402
from lang2ltl.io import atomic_write_json, atomic_write_text  # noqa: E402
from lang2ltl.world import World  # noqa: E402
from sim.layout import random_world  # noqa: E402

#: Relay spots on the centre line (x, y) used by cubes crossing sides, per giving arm [m].
RELAY = {"left": [(-0.24, 0.0), (-0.10, 0.0)], "right": [(-0.17, 0.0), (-0.03, 0.0)]}
#: Where the tower goes [m].
TOWER = (-0.08, 0.0)


def side(y: float) -> str:
    return "left" if y > 0 else "right"


def sorting_plan(world: World) -> tuple[list[Action], dict[str, str]]:
    """Actions (with steps) and the expected final state for a sorting world."""
    colours = sorted({c.color for c in world.cubes})
    bin_of = {colours[0]: "left_bin", colours[-1]: "right_bin"}
    bin_side = {"left_bin": "left", "right_bin": "right"}
    phase1: dict[str, list[Action]] = {"left": [], "right": []}
    phase2: dict[str, list[Action]] = {"left": [], "right": []}
    relays = {"left": list(RELAY["left"]), "right": list(RELAY["right"])}
    expected = {}
    for c in sorted(world.cubes, key=lambda c: c.position[0]):
        arm = side(c.position[1])
        target = bin_of[c.color]
        expected[c.id] = target
        if bin_side[target] == arm:
            phase1[arm] += [Action("pick", arm, c.id), Action("place_in", arm, c.id, target)]
        else:
            x, y = relays[arm].pop(0)
            other = bin_side[target]
            phase1[arm] += [Action("pick", arm, c.id), Action("place_on_table", arm, c.id, position=(x, y, 0.02))]
            phase2[other] += [Action("pick", other, c.id), Action("place_in", other, c.id, target)]
    for arm in ("left", "right"):
        phase1[arm].append(Action("home", arm))
        if phase2[arm]:
            phase2[arm].append(Action("home", arm))
    actions: list[Action] = []
    step = 0
    for phase in (phase1, phase2):
        for k in range(max(len(phase["left"]), len(phase["right"]))):
            for arm in ("left", "right"):
                if k < len(phase[arm]):
                    a = phase[arm][k]
                    actions.append(Action(a.action, a.arm, a.object, a.target, a.position, step))
            step += 1
    return actions, expected


def stacking_plan(world: World) -> tuple[list[Action], dict[str, str]]:
    """Actions and the expected final state for a stacking world (tower on the centre line)."""
    cubes = list(world.cubes)
    base = cubes[0]
    arm = side(base.position[1])
    actions = [Action("pick", arm, base.id),
               Action("place_on_table", arm, base.id, position=(TOWER[0], TOWER[1], 0.02)),
               Action("home", arm)]
    expected = {base.id: "table"}
    below = base.id
    for c in cubes[1:]:
        arm = side(c.position[1])
        actions += [Action("pick", arm, c.id), Action("place_on", arm, c.id, below), Action("home", arm)]
        expected[c.id] = below
        below = c.id
    return actions, expected


def run_episode(task: str, seed: int, video_dir: str | None = None) -> dict[str, Any]:
    from sim.executor import execute_actions
    from sim.session import SimConfig, SimSession
    from sim.video import VideoConfig
    world = random_world(task, seed)
    actions, expected = (sorting_plan if task == "sorting" else stacking_plan)(world)
    video = None
    if video_dir is not None:
        video = VideoConfig(os.path.join(video_dir, f"{task}-{seed}.mp4"))
    config = SimConfig(seed=seed, video=video)
    t0 = time.perf_counter()
    with SimSession(world, config) as session:
        setup_s = time.perf_counter() - t0
        t1 = time.perf_counter()
        report = execute_actions(world, actions, config, expected_final_state=expected, session=session)
        run_s = time.perf_counter() - t1
    failed = report.get("failed_action")
    pos = report["positions"]
    offsets = [max(abs(pos[c][0] - pos[below][0]), abs(pos[c][1] - pos[below][1]))
               for c, below in expected.items() if below in pos and c in pos]
    return {
        "task": task, "seed": seed, "video": video is not None,
        "ok": bool(report["ok"]),
        "failure": (f"{failed['failure']}: {failed['detail']}" if failed
                    else "; ".join(report.get("task_failures", [])) or None),
        "actions": len(actions),
        "sim_s": report["timings"]["sim_ms"] / 1000.0,
        "wall_s": run_s, "setup_s": setup_s,
        "transit_planning_ms": report["timings"]["transit_planning_ms"],
        "ik_total_ms": report["timings"]["ik_total_ms"], "ik_calls": report["timings"]["ik_calls"],
        "grasp_retries": report["grasp_retries"], "weld_fallback_uses": report["weld_fallback_uses"],
        "final_state": report["final_state"], "expected": expected,
        "stack_offsets_m": offsets,
    }


def ik_compare(n: int = 60, seed: int = 0) -> dict[str, Any]:
    """DLS (sim.ik) against mink on the same top-down targets in the reachable region."""
    import numpy as np
    from sim.context import NOMINAL, NOMINAL_YAW
    from sim.geometry import REACH
    from sim.ik import DlsIk, POS_TOL, ROT_TOL, rotation_error, top_down_rotation
    from sim.planning import CollisionChecker
    from sim.scene import build_index, make_scene, to_sim
    world = random_world("sorting", 0)
    env = make_scene(world)
    index = build_index(env)
    model, data = env.sim.model._model, env.sim.data._data
    checker = CollisionChecker(model, index)
    rng = np.random.default_rng(seed)
    targets = []
    for _ in range(n):
        arm = "left" if rng.random() < 0.5 else "right"
        box = REACH[arm]
        p = (rng.uniform(*box.x), rng.uniform(*box.y), rng.uniform(0.02, 0.14))
        targets.append((arm, to_sim(p), NOMINAL_YAW[arm] + rng.choice([0.0, math.pi / 2])))
    out: dict[str, Any] = {"targets": n}
    # DLS
    times, ok, valid = [], 0, 0
    solvers = {arm: DlsIk(model, index.arms[arm], NOMINAL[arm]) for arm in ("left", "right")}
    for arm, p, yaw in targets:
        checker.configure(arm, data.qpos.copy())
        r = solvers[arm].solve(p, top_down_rotation(yaw), data.qpos.copy(), seeds=[NOMINAL[arm]],
                               restarts=10, rng=rng, is_valid=checker.is_valid)
        times.append(r.elapsed_ms)
        ok += r.ok
    out["dls"] = {"success": ok / n, "median_ms": statistics.median(times),
                  "p95_ms": sorted(times)[int(0.95 * (n - 1))], "collision_checked": True}
    # mink: differential IK by QP on the full model, integrated to convergence, one seed (nominal)
    try:
        import mink
    except ImportError as exc:  # pragma: no cover
        out["mink"] = {"error": str(exc)}
        return out
    times, ok, valid = [], 0, 0
    for arm, p, yaw in targets:
        ix = index.arms[arm]
        q0 = data.qpos.copy()
        q0[ix.qpos_adr] = NOMINAL[arm]
        t = time.perf_counter()
        cfg = mink.Configuration(model, q0)
        site = mujoco_name(model, ix.site_id)
        task = mink.FrameTask(site, "site", position_cost=1.0, orientation_cost=0.5, lm_damping=1e-3)
        task.set_target(mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(top_down_rotation(yaw)), p))
        posture = mink.PostureTask(model, cost=1e-3)
        posture.set_target(q0)
        limits = [mink.ConfigurationLimit(model)]
        converged = False
        for _ in range(150):
            vel = mink.solve_ik(cfg, [task, posture], 0.1, "quadprog", 1e-3, limits=limits)
            cfg.integrate_inplace(vel, 0.1)
            pos = cfg.get_transform_frame_to_world(site, "site")
            e_p = float(np.linalg.norm(pos.translation() - p))
            e_r = float(np.linalg.norm(rotation_error(top_down_rotation(yaw), pos.rotation().as_matrix())))
            if e_p < POS_TOL and e_r < ROT_TOL:
                converged = True
                break
        q = cfg.q[ix.qpos_adr].copy()
        checker.configure(arm, data.qpos.copy())
        good = converged and checker.is_valid(q)
        times.append((time.perf_counter() - t) * 1e3)
        ok += good
        valid += converged
    out["mink"] = {"success": ok / n, "converged": valid / n, "median_ms": statistics.median(times),
                   "p95_ms": sorted(times)[int(0.95 * (n - 1))], "collision_checked": True,
                   "note": "single seed (nominal posture); collisions checked after convergence"}
    env.close()
    return out


def mujoco_name(model: Any, site_id: int) -> str:
    import mujoco
    return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, site_id)


def pct(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    s = sorted(values)
    return s[min(len(s) - 1, int(round(q * (len(s) - 1))))]


def summarize(episodes: list[dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for task in ("sorting", "stacking"):
        for video in (False, True):
            eps = [e for e in episodes if e["task"] == task and e["video"] == video]
            if not eps:
                continue
            plan = [ms for e in eps for ms in e["transit_planning_ms"]]
            ik_calls = sum(e["ik_calls"] for e in eps)
            out[f"{task}{'+video' if video else ''}"] = {
                "episodes": len(eps),
                "success_rate": sum(e["ok"] for e in eps) / len(eps),
                "failures": [f"seed {e['seed']}: {e['failure']}" for e in eps if not e["ok"]],
                "transit_plans": len(plan),
                "planning_median_ms": statistics.median(plan) if plan else None,
                "planning_p95_ms": pct(plan, 0.95),
                "ik_ms_per_call": sum(e["ik_total_ms"] for e in eps) / max(1, ik_calls),
                "sim_s_median": statistics.median(e["sim_s"] for e in eps),
                "wall_s_median": statistics.median(e["wall_s"] for e in eps),
                "setup_s_median": statistics.median(e["setup_s"] for e in eps),
                "real_time_factor_median": statistics.median(e["sim_s"] / e["wall_s"] for e in eps),
                "stack_offset_max_cm": (None if not any("stack_offsets_m" in e for e in eps) else
                                        100 * max((o for e in eps for o in e["stack_offsets_m"]), default=0.0)),
                "grasp_retries": sum(e["grasp_retries"] for e in eps),
                "weld_fallback_uses": sum(e["weld_fallback_uses"] for e in eps),
            }
    return out


def markdown(summary: dict[str, Any], ik: dict[str, Any] | None, meta: dict[str, Any]) -> str:
    lines = ["# sim benchmark: sorting and stacking on the simulated Baxter", "",
             f"Generated by `bench/sim_tasks.py` on {meta['date']} ({meta['machine']}); "
             f"{meta['seeds']} seeds per task without video, {meta['video_seeds']} with video "
             "(480x360, every 2nd control step, osmesa). Wall time excludes scene set-up "
             "(reported separately)." + (f" Merged: {meta['merged']}." if meta.get("merged") else ""), "",
             "| run | episodes | success | planning median / p95 [ms] | IK [ms/call] | sim [s] | wall [s] | "
             "sim/wall | set-up [s] | retries | weld |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, s in summary.items():
        lines.append(f"| {name} | {s['episodes']} | {s['success_rate'] * 100:.0f}% | "
                     f"{s['planning_median_ms']:.1f} / {s['planning_p95_ms']:.1f} | {s['ik_ms_per_call']:.2f} | "
                     f"{s['sim_s_median']:.1f} | {s['wall_s_median']:.1f} | {s['real_time_factor_median']:.2f}x | "
                     f"{s['setup_s_median']:.1f} | {s['grasp_retries']} | {s['weld_fallback_uses']} |")
    lines.append("")
    for name, s in summary.items():
        if name.startswith("stacking") and s["stack_offset_max_cm"] is not None:
            lines.append(f"- {name}: largest stack offset {s['stack_offset_max_cm']:.2f} cm (limit 1.5 cm)")
        if s["failures"]:
            lines.append(f"- {name} failures: " + "; ".join(s["failures"]))
    if ik:
        lines += ["", "## IK: DLS (sim.ik) vs mink", "",
                  f"{ik['targets']} random top-down targets in the reachable region (both arms, z 2-14 cm), "
                  "success = converged within 2 mm / 0.02 rad and collision-free.", "",
                  "| solver | success | median [ms] | p95 [ms] | notes |", "|---|---|---|---|---|",
                  f"| DLS + restarts | {ik['dls']['success'] * 100:.0f}% | {ik['dls']['median_ms']:.1f} | "
                  f"{ik['dls']['p95_ms']:.1f} | up to 10 restarts, every solution collision-checked |"]
        if "success" in ik.get("mink", {}):
            m = ik["mink"]
            lines.append(f"| mink (quadprog) | {m['success'] * 100:.0f}% (converged {m['converged'] * 100:.0f}%) | "
                         f"{m['median_ms']:.1f} | {m['p95_ms']:.1f} | {m['note']} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--video-seeds", type=int, default=3)
    ap.add_argument("--tasks", default="sorting,stacking")
    ap.add_argument("--no-ik", action="store_true")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    ap.add_argument("--merge", action="store_true",
                    help="keep the episodes (and IK figures) of an earlier run in --out for runs not repeated now")
    args = ap.parse_args(argv)
    episodes = []
    tasks = args.tasks.split(",")
    for task in tasks:
        for seed in range(args.seeds):
            e = run_episode(task, seed)
            episodes.append(e)
            print(f"{task} seed {seed}: {'ok' if e['ok'] else 'FAIL ' + str(e['failure'])} "
                  f"sim {e['sim_s']:.1f}s wall {e['wall_s']:.1f}s", file=sys.stderr, flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        for task in tasks:
            for seed in range(args.video_seeds):
                e = run_episode(task, seed, video_dir=tmp)
                episodes.append(e)
                print(f"{task} seed {seed} +video: {'ok' if e['ok'] else 'FAIL ' + str(e['failure'])} "
                      f"sim {e['sim_s']:.1f}s wall {e['wall_s']:.1f}s", file=sys.stderr, flush=True)
    ik = None if args.no_ik else ik_compare()
    out = Path(args.out)
    meta = {"date": time.strftime("%Y-%m-%d"), "machine": f"{platform.machine()}, {os.cpu_count()} cores",
            "seeds": args.seeds, "video_seeds": args.video_seeds}
    if args.merge and (out / "sim_tasks.json").exists():
        old = json.loads((out / "sim_tasks.json").read_text())
        redone = {(e["task"], e["video"]) for e in episodes}
        new_count = len(episodes)
        episodes = [e for e in old["episodes"] if (e["task"], e["video"]) not in redone] + episodes
        ik = ik if ik is not None else old.get("ik")
        if new_count:
            runs = ", ".join(f"{t}{'+video' if v else ''}" for t, v in sorted(redone))
            meta = dict(old["meta"], merged=f"{runs} re-run on {meta['date']}")
        else:
            meta = old["meta"]
    summary = summarize(episodes)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out / "sim_tasks.json", {"meta": meta, "summary": summary, "ik": ik, "episodes": episodes})
    atomic_write_text(out / "sim_tasks.md", markdown(summary, ik, meta))
    print(markdown(summary, ik, meta))
    return 0


if __name__ == "__main__":
    sys.exit(main())
