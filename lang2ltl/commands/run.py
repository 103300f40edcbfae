"""``lang2ltl run``: say what the robot should do; it grounds, synthesizes, checks and does it on the simulated Baxter.

With no arguments: the built-in sorting world and monologue (``make run``). The
closed loop, streaming and judging live in :mod:`lang2ltl.runner` and
:mod:`lang2ltl.robot`; this module reads the arguments, checks the inputs that
can be checked before anything runs, and prints what the episode reports.
"""
from __future__ import annotations

import argparse
import sys
from typing import Any

from . import video_size

HELP = "run instructions end to end on the simulated Baxter: ground, synthesize, check, execute in the loop, judge"

_EPILOG = """\
examples:
  lang2ltl run                                   built-in sorting world and monologue, with a video
  lang2ltl run --task stacking --seed 3          built-in stacking monologue on a seeded random world
  lang2ltl run --world w.json "Put the red cube in the left bin." --stream
  echo "Stack the cubes." | lang2ltl run --task stacking -

exit codes: 0 success (the scene matches the prediction, stacks aligned), 2 bad input,
3 unrealizable (the sentences are named), 4 execution failed (the action or check and the
reason are named), 130 interrupted (partial video and report kept).
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.epilog = _EPILOG
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.add_argument("text", nargs="?", metavar="TEXT",
                   help="the instructions, or - to read them from stdin (default: the task's built-in monologue)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--world", metavar="W.json", help="world file (CONTRACTS format)")
    where.add_argument("--task", choices=("sorting", "stacking"),
                       help="a seeded random world for this task (feasible for the arms' reach)")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="seed of the random world and of the simulator (default 0)")
    p.add_argument("--stream", action="store_true",
                   help="ground and execute sentence by sentence as they arrive (one every --pace seconds)")
    p.add_argument("--pace", type=float, default=2.0, metavar="S",
                   help="seconds between sentences of the paced input (default 2)")
    p.add_argument("--out", metavar="DIR", help="run directory (default runs/<timestamp>-<task>; never overwritten)")
    p.add_argument("--video", metavar="OUT.mp4", help="video path (default: video.mp4 in the run directory)")
    p.add_argument("--no-video", action="store_true", help="do not render a video (much faster)")
    p.add_argument("--size", default="480x360", metavar="WxH", help="video size (default 480x360)")
    p.add_argument("--render-every", type=int, default=5, metavar="K",
                   help="render every K-th 50 ms control step (default 5)")
    p.add_argument("--fps", type=int, default=8, metavar="F", help="video frame rate (default 8: twice real time with K=5)")
    p.add_argument("--report", metavar="OUT.json", help="also write the report here")
    p.add_argument("--faults", metavar="FAULTS.json",
                   help='scripted faults, e.g. [{"kind": "release", "arm": "left"}] (see sim/README.md)')
    p.add_argument("--grasp-retries", type=int, default=1, metavar="N", help="skill-level retries of a failed grasp (default 1)")
    p.add_argument("--max-losses", type=int, default=1, metavar="N",
                   help="lost grasps per arm the controller must recover from (default 1)")
    p.add_argument("--max-sim", type=float, default=600.0, metavar="S",
                   help="longest episode in simulated seconds; later arrivals never happen (default 600)")
    p.add_argument("--weld-fallback", action="store_true", help="allow the simulator's weld grasp fallback")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _writable(path: str, what: str) -> None:
    import os
    from pathlib import Path

    from lang2ltl.errors import BadInput
    parent = Path(path).parent if str(Path(path).parent) else Path(".")
    if Path(path).is_dir():
        raise BadInput(f"{what} {path}: is a directory")
    if not parent.is_dir():
        raise BadInput(f"{what} {path}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise BadInput(f"{what} {path}: directory {parent} is not writable")


def run(args: argparse.Namespace) -> int:
    from lang2ltl.commands.plan import read_text
    from lang2ltl.demo import MONOLOGUES, default_demo, describe_world, task_world
    from lang2ltl.errors import EXIT_OK, BadInput
    from lang2ltl.io import atomic_write_json
    from lang2ltl.parse import check_text
    from lang2ltl.world import load_world

    for name, value, low in (("--grasp-retries", args.grasp_retries, 0), ("--max-losses", args.max_losses, 0),
                             ("--render-every", args.render_every, 1), ("--fps", args.fps, 1)):
        if value < low:
            raise BadInput(f"{name} must be >= {low}")
    if not args.pace > 0 or not args.max_sim > 0:
        raise BadInput("--pace and --max-sim must be positive")
    if args.no_video and args.video:
        raise BadInput("--video and --no-video cannot be used together")

    text = read_text(args.text) if args.text is not None else None
    if args.world:
        if text is None:
            raise BadInput("a world file needs instructions: give TEXT (or - to read them from stdin)")
        world, source, label = load_world(args.world), args.world, "world"
    elif args.task:
        text = text if text is not None else MONOLOGUES[args.task]
        world = task_world(args.task, args.seed, None if args.text is None else text)
        source, label = f"random {args.task} world (seed {args.seed})", args.task
    else:
        world, builtin = default_demo()
        text = text if text is not None else builtin
        source, label = "built-in sorting world", "sorting"
    check_text(text)

    import sim  # noqa: F401  (sets the GL backend default before MuJoCo loads)
    from sim.events import load_faults
    from sim.geometry import validate_geometry
    from sim.video import VideoConfig

    validate_geometry(world, source)  # before anything moves: an unreachable cube is bad input
    faults = tuple(load_faults(args.faults, world)) if args.faults else ()
    width, height = video_size(args.size)
    if args.video:
        _writable(args.video, "video")
        VideoConfig(args.video, width=width, height=height, fps=args.fps, render_every=args.render_every).check()
    if args.report:
        _writable(args.report, "report")

    from lang2ltl.runner import Episode, RunOptions, fresh_run_dir
    run_dir = fresh_run_dir(args.out, label)
    video = None
    if not args.no_video:
        video = VideoConfig(args.video or str(run_dir / "video.mp4"), width=width, height=height, fps=args.fps,
                            render_every=args.render_every)
    options = RunOptions(stream=args.stream, pace_ms=args.pace * 1000.0, max_losses=args.max_losses,
                         seed=args.seed, grasp_retries=args.grasp_retries, video=video, faults=faults,
                         max_sim_ms=args.max_sim * 1000.0, weld_fallback=args.weld_fallback)
    printer = ConsolePrinter(progress=not args.no_progress)
    printer.line(f"world: {source}: {describe_world(world)}")
    printer.line(f"run directory: {run_dir}")
    result = Episode(world, text, options, printer, run_dir, source).execute()
    if args.report:
        atomic_write_json(args.report, result.report)
    printer.close()
    if result.exit_code != EXIT_OK:
        if result.exit_code == 130:
            print(f"lang2ltl run: interrupted; partial report in {run_dir / 'report.json'}"
                  + (f" and video in {video.path}" if video else ""), file=sys.stderr)
        else:
            print(f"lang2ltl run: error: {result.message}", file=sys.stderr)
    return result.exit_code


class ConsolePrinter:
    """Prints each stage of an episode as it happens, with a progress bar over the actions."""

    def __init__(self, progress: bool = True, out: Any = None):
        self.out = out or sys.stdout
        self.progress = progress
        self.bar: Any = None
        self.done = 0
        self.world_ = None

    # output helpers
    def line(self, text: str) -> None:
        if self.bar is not None:
            self.bar.clear()
        print(text, file=self.out, flush=True)
        if self.bar is not None:
            self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    # Observer
    def world(self, world, source) -> None:
        self.world_ = world

    def sentence(self, index: int, text: str, at_ms: float) -> None:
        self.line(f"[s{index}] ({at_ms / 1000:.1f} s) {text}")

    def groundings(self, index: int, words: dict) -> None:
        for ph in words["phrases"]:
            self.line(f"  [s{index}] {ph}")
        self.line(f"  [s{index}] => {', '.join(words['root']) or '(nothing to do)'}")

    def plan(self, outcome, why: str) -> None:
        from lang2ltl.report import spec_size
        if outcome.compiled is None:
            return
        size = spec_size(outcome.compiled.spec)
        parts = [f"spec {size['inputs']} inputs, {size['outputs']} outputs, {size['conjuncts']} conjuncts"]
        if outcome.realizable is False:
            parts.append("unrealizable")
        else:
            parts.append(f"realizable ({outcome.timings.get('synth_ms', 0):.0f} ms)")
            parts.append(f"controller {getattr(outcome.controller, 'num_states', '?')} states")
            if outcome.check_ok is not None:
                parts.append("check passed" if outcome.check_ok else f"check FAILED ({outcome.check_reason})")
        self.line(f"plan ({why}): " + "; ".join(parts))

    def note(self, text: str) -> None:
        self.line(f"  note: {text}")

    def expected_actions(self, total: int) -> None:
        if self.bar is not None:
            self.bar.total = max(total, self.done)
            self.bar.refresh()

    def motion(self, at_ms: float, expected: int) -> None:
        self.line(f"first arm motion {at_ms / 1000:.1f} s after the start of input")
        if self.progress:
            from tqdm import tqdm
            self.bar = tqdm(total=max(expected, 1), desc="actions", unit="action", file=sys.stderr,
                            disable=None, leave=False)

    def action_started(self, rec) -> None:
        self.line(f"  step {rec.step}: {rec.action.describe()} ...")

    def action_finished(self, rec) -> None:
        self.done += 1
        status = "ok" if rec.ok else f"{rec.failure}"
        self.line(f"    {status}: {rec.detail} ({rec.sim_ms / 1000:.1f} s simulated, {rec.wall_ms / 1000:.1f} s wall)")
        if self.bar is not None:
            self.bar.total = max(self.bar.total or 0, self.done)
            self.bar.update(1)

    def finished(self, report: dict) -> None:
        self.close()
        fs = report.get("final_state")
        if fs is not None:
            self.line("final state: " + ", ".join(f"{k}: {v}" for k, v in sorted(fs.items())))
        if report.get("not_arrived"):
            self.line("never arrived: " + ", ".join(report["not_arrived"]))
        j = report.get("judgement")
        inp = report.get("input", {})
        if inp.get("first_motion_ms") is not None:
            extra = ""
            if report.get("mode") == "stream" and inp.get("whole_text_first_motion_ms") is not None:
                extra = f" (waiting for the whole text: about {inp['whole_text_first_motion_ms'] / 1000:.1f} s)"
            self.line(f"time to first motion: {inp['first_motion_ms'] / 1000:.1f} s{extra}")
        if report.get("video"):
            self.line(f"video: {report['video']['path']} ({report['video']['frames']} frames)")
        status = report.get("status")
        if status == "success":
            n = len(j["compared"]) if j else 0
            cubes = "the cube" if n == 1 else f"all {n} cubes"
            self.line(f"verdict: success: the scene matches the prediction for {cubes} that appeared, "
                      "and the task checks pass")
        elif j is not None and not j["ok"]:
            self.line("verdict: FAILED: " + "; ".join(j["mismatches"] + j["task_failures"]))
        else:
            self.line(f"verdict: {status}: {report.get('message', '')}")
