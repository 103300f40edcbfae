"""``lang2ltl simulate``: run an ACTIONS list on the simulated Baxter.

Exit codes: 0 when every action succeeds (and, with ``--expect``, the final
state and task checks pass); 4 naming the failing action and its reason; 2 for
bad input (unreadable or malformed files, unknown ids, a world that fails the
geometric checks, a video path in a missing directory, no GL backend for
video); 130 on Ctrl-C, after writing the partial video and a report that says
``"interrupted": true``.
"""
from __future__ import annotations

import argparse
import sys
from typing import Any

from . import video_size

HELP = "execute an ACTIONS list on the simulated Baxter (optionally with faults, video and a JSON report)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("world", metavar="WORLD.json", help="world file (CONTRACTS format)")
    parser.add_argument("actions", metavar="ACTIONS.json", help="ACTIONS list to execute")
    parser.add_argument("--faults", metavar="FAULTS.json",
                        help='scripted faults, e.g. [{"at_ms": 4000, "kind": "release", "arm": "left"}]')
    parser.add_argument("--video", metavar="OUT.mp4", help="record an mp4 of the episode")
    parser.add_argument("--contact-sheet", metavar="OUT.png", help="also write a PNG of key frames")
    parser.add_argument("--camera", default="overview", help="camera for the video (default: overview)")
    parser.add_argument("--size", default="480x360", metavar="WxH", help="video size in pixels (default 480x360)")
    parser.add_argument("--fps", type=int, default=10, help="video frame rate (default 10)")
    parser.add_argument("--render-every", type=int, default=2, metavar="K",
                        help="render every K-th 50 ms control step (default 2: real-time playback at 10 fps)")
    parser.add_argument("--report", metavar="OUT.json", help="write the JSON report here")
    parser.add_argument("--seed", type=int, default=0, help="random seed (IK restarts, OMPL)")
    parser.add_argument("--planner", default="RRTConnect", help="OMPL planner (default RRTConnect)")
    parser.add_argument("--planning-timeout", type=float, default=1.0, metavar="S",
                        help="planning time limit per motion in seconds (default 1.0)")
    parser.add_argument("--grasp-retries", type=int, default=1, help="retries of a failed grasp (default 1)")
    parser.add_argument("--weld-fallback", action="store_true",
                        help="allow a weld constraint when a friction grasp fails (counted in the report)")
    parser.add_argument("--sequential", action="store_true", help="never move both arms at once")
    parser.add_argument("--expect", metavar="STATE.json",
                        help="expected final state; its mismatches and task checks fail the run (exit 4)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _check_output(path: str) -> None:
    """An output path whose directory is missing is bad input, found before anything runs."""
    import os
    from pathlib import Path

    from lang2ltl.errors import BadInput
    parent = Path(path).parent if str(Path(path).parent) else Path(".")
    if not parent.is_dir():
        raise BadInput(f"{path}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise BadInput(f"{path}: directory {parent} is not writable")


def run(args: argparse.Namespace) -> int:
    from lang2ltl.actions import parse_actions
    from lang2ltl.errors import EXIT_EXECUTION_FAILED, EXIT_INTERRUPTED, BadInput
    from lang2ltl.io import atomic_write_json, load_json_file
    from lang2ltl.world import final_state_problems, load_world

    world = load_world(args.world)
    actions = parse_actions(load_json_file(args.actions, what="ACTIONS file"), world, args.actions)
    expected = None
    if args.expect:
        expected = load_json_file(args.expect, what="expected final state")
        if not isinstance(expected, dict):
            raise BadInput(f"{args.expect}: expected final state is a JSON object")
        problems = final_state_problems(world, expected)
        if problems:
            raise BadInput(f"{args.expect}: {problems[0]}")
    for out in (args.report, args.video, args.contact_sheet):
        if out:
            _check_output(out)
    if args.grasp_retries < 0:
        raise BadInput("--grasp-retries must be >= 0")
    if args.planning_timeout <= 0:
        raise BadInput("--planning-timeout must be positive")

    import sim  # noqa: F401  (sets the GL backend default before MuJoCo loads)
    from sim.events import load_faults
    from sim.geometry import validate_geometry
    from sim.planning import PLANNERS
    from sim.session import SimConfig, SimSession
    from sim.video import VideoConfig

    if args.planner not in PLANNERS:
        raise BadInput(f"--planner {args.planner!r}: known planners are {', '.join(PLANNERS)}")
    faults = load_faults(args.faults, world) if args.faults else []
    video = None
    if args.video or args.contact_sheet:
        if not args.video:
            raise BadInput("--contact-sheet needs --video")
        w, h = video_size(args.size)
        video = VideoConfig(args.video, camera=args.camera, width=w, height=h, fps=args.fps,
                            render_every=args.render_every, contact_sheet=args.contact_sheet)
        video.check()
    validate_geometry(world, args.world)
    config = SimConfig(seed=args.seed, video=video, grasp_retries=args.grasp_retries,
                       weld_fallback=args.weld_fallback, planner=args.planner,
                       planning_timeout_s=args.planning_timeout, concurrent=not args.sequential)

    report: dict[str, Any] | None = None
    code = 0
    session = SimSession(world, config, faults)
    bar = None
    try:
        if not args.no_progress:
            from tqdm import tqdm
            bar = tqdm(total=len(actions), desc="simulate", unit="action", file=sys.stderr,
                       disable=None, leave=False)
        from sim.executor import execute_actions

        def progress(res: Any) -> None:
            if bar is not None:
                bar.set_postfix_str(f"{res.action.describe()}: {'ok' if res.ok else res.failure}")
                bar.update(1)

        try:
            report = execute_actions(world, actions, config, faults, expected, on_result=progress,
                                     session=session)
        except KeyboardInterrupt:
            from lang2ltl import interrupts
            interrupts.clear()
            session.interrupted = True
            report = session.report()
            report["skipped"] = []
            code = EXIT_INTERRUPTED
    finally:
        if bar is not None:
            bar.close()
        session.close()
    assert report is not None
    if args.report:
        atomic_write_json(args.report, report)
    if code == EXIT_INTERRUPTED:
        print("lang2ltl simulate: interrupted; partial report" + (f" in {args.report}" if args.report else "")
              + (f" and video in {args.video}" if args.video else ""), file=sys.stderr)
        return code
    failed = report.get("failed_action")
    if failed:
        from lang2ltl.actions import parse_action
        act = parse_action(failed["action"])
        print(f"lang2ltl simulate: error: action failed: {act.describe()}: {failed['failure']}: "
              f"{failed['detail']}", file=sys.stderr)
        return EXIT_EXECUTION_FAILED
    if report.get("task_failures"):
        print(f"lang2ltl simulate: error: task check failed: {report['task_failures'][0]}"
              + (f" (+{len(report['task_failures']) - 1} more)" if len(report["task_failures"]) > 1 else ""),
              file=sys.stderr)
        return EXIT_EXECUTION_FAILED
    return 0
