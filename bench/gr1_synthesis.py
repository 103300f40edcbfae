"""GR(1) synthesis benchmark: ``ltl`` against omega (same process) and slugs' reference figures.

Usage::

    .venv/bin/python bench/gr1_synthesis.py            # everything (tens of minutes)
    .venv/bin/python bench/gr1_synthesis.py --quick    # small sizes only, no ablation
    .venv/bin/python bench/gr1_synthesis.py --only genbuf_20,jcss12_3 --no-omega

Writes ``bench/results/gr1_synthesis.{json,md}`` and prints the table. Parts:

1. GenBuf N in {2..10, 15, 20, 30, 40} and AMBA jcss12 N in {2..5}: realizability time
   (parse + encode + fixpoint) and strategy time (symbolic strategy, since the explicit
   machines of these specs are huge) for ``ltl``; the same for omega's
   ``omega.games.gr1`` (translation + ``solve_streett_game`` + ``is_realizable``, then
   ``make_streett_transducer``); the ratio to omega and to the slugs figures in
   ``shared/benchmarks/gr1/README.md`` (wall-clock, realizability only).
2. A synthetic robot-like spec (sorting n cubes with two arms, completion signals,
   arriving cubes, memory propositions, an ordering constraint), the kind the language
   side compiles: parse + realizability + explicit controller + independent check.
3. Ablation on a few specs: what each fixpoint and BDD technique buys.

Times are milliseconds of wall-clock (``perf_counter``) unless a column says CPU. The
machine is shared (2 cores), so the load average is recorded with the results.
"""
from __future__ import annotations

import argparse
import contextlib
import importlib.util
import io
import json
import os
import platform
import signal
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ltl.check import check_controller  # noqa: E402
from ltl.encoding import Encoding  # noqa: E402
from ltl.fixpoint import solve  # noqa: E402
from ltl.game import build_game  # noqa: E402
from ltl.slugs import load_spec, read_structuredslugs  # noqa: E402
from ltl.strategy import Strategy  # noqa: E402
from ltl.synthesis import synthesize  # noqa: E402

BENCH = Path(os.environ.get("GR1_BENCHMARKS", ROOT.parent / "shared" / "benchmarks" / "gr1"))
RESULTS = ROOT / "bench" / "results"

#: slugs (C++, CUDD 3.0, realizability only), seconds, from the benchmarks README
SLUGS_S = {"genbuf_10": 0.7, "genbuf_20": 4.5, "genbuf_30": 12.1, "genbuf_40": 46.1,
           "jcss12_2": 1.0, "jcss12_3": 17.1, "jcss12_4": 80.7, "jcss12_5": 269.0}
GENBUF = [2, 3, 4, 5, 6, 7, 8, 9, 10, 15, 20, 30, 40]
JCSS = [2, 3, 4, 5]


def _omega_bridge():
    """The Spec -> omega translation lives with the tests (tests/ltl/omega_bridge.py)."""
    path = ROOT / "tests" / "ltl" / "omega_bridge.py"
    spec = importlib.util.spec_from_file_location("omega_bridge", path)
    mod = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(mod)
    return mod


class Timeout(Exception):
    pass


@contextlib.contextmanager
def time_limit(seconds: float | None):
    if not seconds:
        yield
        return

    def handler(signum, frame):
        raise Timeout()
    old = signal.signal(signal.SIGALRM, handler)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def spec_path(name: str) -> Path:
    family = "genbuf" if name.startswith("genbuf") else "amba-jcss12"
    return BENCH / family / f"{name}.slugsin"


# ============================================================== part 1: benchmarks

def run_ours(name: str) -> dict:
    """Realizability, then the strategy as BDD relations S_j (comparable to omega's transducer;
    the symbolic controller itself only needs the fixpoint's entries, ``controller_ms``)."""
    path = spec_path(name)
    w0, c0 = time.perf_counter(), time.process_time()
    spec = load_spec(path)
    parse_ms = (time.perf_counter() - w0) * 1e3
    r = synthesize(spec, explicit_limit=0, want_core=False)
    assert r.realizable, name
    w1 = time.perf_counter()
    strategy = r.controller.strategy
    for j in range(strategy.num_goals):
        strategy.relation(j)
    relations_ms = (time.perf_counter() - w1) * 1e3
    cpu_ms = (time.process_time() - c0) * 1e3
    return {"parse_ms": parse_ms, "realizability_ms": parse_ms + r.realizability_ms,
            "controller_ms": r.strategy_ms, "strategy_ms": r.strategy_ms + relations_ms, "cpu_ms": cpu_ms,
            "goal_rounds": r.stats.get("goal_rounds"), "order": r.stats.get("order")}


def run_omega(name: str, timeout: float) -> dict:
    from omega.games import gr1
    bridge = _omega_bridge()
    out: dict = {}
    spec = load_spec(spec_path(name))
    w0 = time.perf_counter()
    try:
        with time_limit(timeout), contextlib.redirect_stdout(io.StringIO()):
            aut = bridge.to_omega(spec)
            z, yij, xijk = gr1.solve_streett_game(aut)
            ok = gr1.is_realizable(z, aut)
        out["realizability_ms"] = (time.perf_counter() - w0) * 1e3
        assert ok, name
    except Timeout:
        out["realizability_ms"] = None
        out["timeout_s"] = timeout
        return out
    w1 = time.perf_counter()
    try:
        with time_limit(timeout), contextlib.redirect_stdout(io.StringIO()):
            gr1.make_streett_transducer(z, yij, xijk, aut)
        out["strategy_ms"] = (time.perf_counter() - w1) * 1e3
    except Timeout:
        out["strategy_ms"] = None
        out["timeout_s"] = timeout
    return out


# ============================================================== part 2: robot-like spec

def robot_spec(n_cubes: int, arriving: int = 2) -> str:
    """Sort ``n_cubes`` cubes into the bin on each cube's side, one arm per side.

    Inputs: ``sensed_c`` per cube (stays sensed; the last ``arriving`` cubes are not
    sensed at the start), ``done_left`` / ``done_right`` completion signals (only for an
    action in progress; every action eventually completes). Outputs per cube: ``pick_c``,
    ``drop_c`` (held until done), memories ``held_c`` and ``placed_c``. One action per arm
    at a time, an ordering constraint (c1 after c0), and a goal per cube: placed or never
    sensed. Every property line carries a label, as the compiler's output does.
    """
    cubes = [f"c{k}" for k in range(n_cubes)]
    arm = {c: ("left" if k % 2 == 0 else "right") for k, c in enumerate(cubes)}
    lines = ["[INPUT]"] + [f"sensed_{c}" for c in cubes] + ["done_left", "done_right", "", "[OUTPUT]"]
    for c in cubes:
        lines += [f"pick_{c}", f"drop_{c}", f"held_{c}", f"placed_{c}"]
    lines += ["", "[ENV_INIT]"]
    lines += [("" if k < n_cubes - arriving else "!") + f"sensed_{c}" for k, c in enumerate(cubes)]
    lines += ["!done_left", "!done_right", "", "[ENV_TRANS]"]
    for c in cubes:
        lines += [f"# [e] {c} stays sensed", f"sensed_{c} -> sensed_{c}'"]
    acts = {a: " | ".join(f"pick_{c} | drop_{c}" for c in cubes if arm[c] == a) for a in ("left", "right")}
    for a in ("left", "right"):
        lines += [f"# [e] the {a} arm only completes what it does", f"done_{a}' -> ({acts[a]})"]
    lines += ["", "[ENV_LIVENESS]"]
    for a in ("left", "right"):
        lines += [f"# [e] every {a} action completes", f"!({acts[a]}) | done_{a}"]
    lines += ["", "[SYS_INIT]"] + [f"!pick_{c} & !drop_{c} & !held_{c} & !placed_{c}" for c in cubes]
    lines += ["", "[SYS_TRANS]"]
    for a in ("left", "right"):
        mine = [f"pick_{c}" for c in cubes if arm[c] == a] + [f"drop_{c}" for c in cubes if arm[c] == a]
        lines.append(f"# [s] one {a} action at a time")
        lines.append(" & ".join(f"!({p}' & {q}')" for k, p in enumerate(mine) for q in mine[k + 1:]) or "TRUE")
        held = " | ".join(f"held_{c}'" for c in cubes if arm[c] == a)
        picks = " | ".join(f"pick_{c}'" for c in cubes if arm[c] == a)
        lines += [f"# [s] the {a} gripper holds one cube", f"({held}) -> !({picks})"]
    for k, c in enumerate(cubes):
        a = arm[c]
        lines += [
            f"# [s{k}] pick {c} only when it is sensed and not placed",
            f"pick_{c}' -> (sensed_{c}' & !placed_{c}' & !held_{c}')",
            f"# [s{k}] keep picking {c} until done", f"(pick_{c} & !done_{a}') -> pick_{c}'",
            f"# [s{k}] drop {c} only when holding it", f"drop_{c}' -> held_{c}'",
            f"# [s{k}] keep dropping {c} until done", f"(drop_{c} & !done_{a}') -> drop_{c}'",
            f"# [s{k}] {c} is held after its pick completes",
            f"held_{c}' <-> ((held_{c} & !(drop_{c} & done_{a}')) | (pick_{c} & done_{a}'))",
            f"# [s{k}] {c} is placed after its drop completes",
            f"placed_{c}' <-> (placed_{c} | (drop_{c} & done_{a}'))",
            f"# [s{k}] stop once done", f"(pick_{c} & done_{a}') -> !pick_{c}'",
            f"# [s{k}] stop once dropped", f"(drop_{c} & done_{a}') -> !drop_{c}'",
        ]
    if n_cubes >= 2:
        lines += ["# [s_order] put c1 in its bin only after c0", "drop_c1' -> placed_c0"]
    lines += ["", "[SYS_LIVENESS]"]
    for k, c in enumerate(cubes):
        lines += [f"# [s{k}] put {c} in the {arm[c]} bin", f"placed_{c} | !sensed_{c}"]
    return "\n".join(lines) + "\n"


def compiled_robot_spec(world: str = "sort-29") -> str | None:
    """The project compiler's spec for sorting every cube of a corpus world into the bin on
    its side (one `place` grounding per cube), via ``lang2ltl compile``; None if that fails."""
    import subprocess
    import tempfile
    wpath = ROOT / "corpora" / "worlds" / f"{world}.json"
    if not wpath.exists():
        return None
    objects = json.loads(wpath.read_text())["objects"]
    sentences = [{"text": f"put {o['id']} in the {'left' if o['position'][1] > 0 else 'right'} bin",
                  "root": [f"place(object={o['id']},region=in({'left' if o['position'][1] > 0 else 'right'}_bin))"]}
                 for o in objects if o["type"] == "cube"]
    with tempfile.TemporaryDirectory() as tmp:
        g = Path(tmp) / "groundings.json"
        g.write_text(json.dumps({"sentences": sentences}))
        proc = subprocess.run([sys.executable, "-m", "lang2ltl", "compile", str(wpath), str(g), "--out", tmp],
                              capture_output=True, text=True, cwd=ROOT)
        spec = Path(tmp) / "spec.structuredslugs"
        if proc.returncode != 0 or not spec.exists():
            return None
        return spec.read_text()


def run_robot(n: int, reps: int, reorder: bool, text: str | None = None) -> dict:
    text = text or robot_spec(n, arriving=min(2, max(0, n - 2)))
    rows = []
    for _ in range(reps):
        w0 = time.perf_counter()
        spec = read_structuredslugs(text, f"robot_{n}")
        w1 = time.perf_counter()
        r = synthesize(spec, reorder=reorder)
        w2 = time.perf_counter()
        verdict = check_controller(spec, r.controller)
        w3 = time.perf_counter()
        assert r.realizable and verdict.ok, (n, verdict.reason)
        rows.append({"parse_ms": (w1 - w0) * 1e3, "realizability_ms": r.realizability_ms,
                     "strategy_ms": r.strategy_ms, "synth_ms": (w2 - w1) * 1e3, "check_ms": (w3 - w2) * 1e3,
                     "total_ms": (w2 - w0) * 1e3, "states": r.states})
    med = {k: statistics.median(row[k] for row in rows) for k in rows[0] if k != "states"}
    med["states"] = rows[0]["states"]
    med["variables"] = len(read_structuredslugs(text, "x").variables)
    return med


# ============================================================== part 3: ablation

def textbook_solve(game, recycle: bool, clip: bool, gauss_seidel: bool) -> tuple[object, int]:
    """The slugs-style three-nested loop with optional techniques (for the ablation only)."""
    bdd, enc = game.bdd, game.enc
    z = bdd.true
    memo: dict = {}
    steps = 0
    while True:
        z_old = z
        z_pass = z
        for j, goal in enumerate(game.sys_live):
            base = z_pass if gauss_seidel else z_old
            live = goal & enc.prime(base)
            y = bdd.false
            r = 0
            while True:
                target = live | enc.prime(y)
                y_next = y
                for i, env_goal in enumerate(game.env_live):
                    x = memo.get((j, r, i), bdd.true) if recycle else bdd.true
                    if clip:
                        x &= base
                    while True:
                        x_next = game.cox(target | (enc.prime(x) & ~env_goal))
                        steps += 1
                        if clip:
                            x_next &= base
                        if x_next == x:
                            break
                        x = x_next
                    memo[(j, r, i)] = x
                    y_next |= x
                r += 1
                if y_next == y:
                    break
                y = y_next
            z_pass = z_pass & y
        z = z_pass
        if z == z_old:
            return z, steps


class _PlainCox:
    """cox without conjoin-and-quantify: build sys_trans & target, then quantify.

    Holds the BDDs, not the game, so no reference cycle keeps a BDD manager alive."""

    def __init__(self, game):
        self.bdd, self.enc = game.bdd, game.enc
        self.sys_trans, self.env_trans = game.sys_trans, game.env_trans

    def __call__(self, target):
        u = self.bdd.exist(self.enc.post_out, self.sys_trans & target)
        return self.bdd.forall(self.enc.post_in, ~self.env_trans | u)


VARIANTS = {
    "textbook": dict(recycle=False, clip=False, gauss_seidel=False),
    "recycle": dict(recycle=True, clip=False, gauss_seidel=False),
    "recycle_clip": dict(recycle=True, clip=True, gauss_seidel=False),
    "recycle_clip_gs": dict(recycle=True, clip=True, gauss_seidel=True),
}


def ablation_row(label: str, spec, timeout: float, order: str = "auto", reorder: str | None = "default",
                 max_growth: float | None = None, variant: str = "ltl") -> dict:
    """Encode + fixpoint with one setting changed. ``reorder="default"`` is synthesize's policy
    (adaptive for a FORCE order, first-pass for the declared one); ``"always"`` leaves CUDD's
    automatic sifting on for the whole run (the textbook variants always run that way)."""
    w0, c0 = time.perf_counter(), time.process_time()
    try:
        with time_limit(timeout):
            enc = Encoding(spec, order=order)
            if max_growth is not None:
                enc.bdd.configure(max_growth=max_growth)
            game = build_game(enc)
            if reorder == "off":  # sifting during the build only
                enc.bdd.configure(reordering=False)
                reorder = None
            if reorder == "default":
                reorder = "adaptive" if enc.order == "force" else "first-pass"
            if variant == "ltl":
                ok = solve(game, record=True, reorder=None if reorder in (None, "always") else reorder).realizable
            else:
                if variant == "plain_cox":
                    game.cox = _PlainCox(game)  # type: ignore[method-assign]
                    variant = "recycle_clip_gs"
                z, _ = textbook_solve(game, **VARIANTS[variant])
                ok = game.init_ok(z)
        assert ok
        return {"label": label, "wall_ms": (time.perf_counter() - w0) * 1e3,
                "cpu_ms": (time.process_time() - c0) * 1e3}
    except Timeout:
        return {"label": label, "wall_ms": None, "cpu_ms": None, "timeout_s": timeout}


ABLATION = [
    ("textbook loop (X from TRUE, one z per pass), sifting always on", dict(variant="textbook", reorder="always")),
    ("+ recycle X from the previous pass", dict(variant="recycle", reorder="always")),
    ("+ clip X to z", dict(variant="recycle_clip", reorder="always")),
    ("+ Gauss-Seidel z", dict(variant="recycle_clip_gs", reorder="always")),
    ("  the same, but cox without and_exists/or_forall", dict(variant="plain_cox", reorder="always")),
    ("ltl.fixpoint (+ goal worklist, early Y stop), sifting always on", dict(reorder="always")),
    ("ltl defaults (auto order; sifting adaptive for FORCE, first pass for declared)", dict()),
    ("defaults, but sifting in the first pass only", dict(reorder="first-pass")),
    ("defaults, but adaptive sifting", dict(reorder="adaptive")),
    ("defaults, but declared order", dict(order="declared")),
    ("defaults, but FORCE order", dict(order="force")),
    ("defaults, but CUDD's max_growth 1.2", dict(max_growth=1.2)),
    ("defaults, but no sifting after the build", dict(reorder="off")),
]


def ablation_spec(name: str):
    if name.startswith("robot_"):
        return read_structuredslugs(robot_spec(int(name.split("_")[1])), name)
    return load_spec(spec_path(name))


# ============================================================== reporting

def fmt(ms: float | None, digits: int = 0) -> str:
    if ms is None:
        return "timeout"
    return f"{ms:,.{digits}f}"


def ratio(a: float | None, b: float | None) -> str:
    if a is None or b is None or b == 0:
        return "-"
    return f"{a / b:.1f}x"


NOTES = [
    "Targets (issue 2): realizability at least 2x faster than slugs for genbuf_20+ and jcss12_3+, "
    "genbuf_40 under 20 s, faster than omega at every size. Read the ratios against the load average: "
    "the machine was shared with other heavy jobs, which inflates wall-clock times (slugs' figures come "
    "from an unloaded machine of the same kind).",
    "The ablation table is one run per cell on a loaded machine; differences under about 30% are noise "
    "(the rows 'ltl defaults' and 'defaults, but adaptive sifting' are the same setting for compiler_8 "
    "and differ 2x). Robust findings: recycling + clipping + Gauss-Seidel z cut GenBuf 20 from 3.0 s to "
    "1.1 s and AMBA 3 from 3.2 s to 1.2 s; the goal worklist and early Y stop take AMBA 3 to 0.8 s; "
    "and_exists/or_forall instead of building sys_trans & target halves the cox on GenBuf; CUDD's "
    "default max_growth 1.2 costs GenBuf 20 about 3x against 1.05; no sifting during the fixpoint "
    "costs AMBA 3 7x but helps the compiler's robot spec; FORCE ordering helps robot specs 2-3x and "
    "hurts GenBuf 30 (measured separately: 7-10 s against 3.3 s CPU), hence the automatic choice.",
    "Keeping every iterate's BDDs during sifting made GenBuf 40 four times slower (16 s against 4 s), "
    "so the fixpoint keeps them only while it is not sifting and recomputes the rest afterwards.",
    "ltl's strategy column includes building the per-goal relations S_j as BDDs, to compare with "
    "omega's transducer; the symbolic controller itself only needs the fixpoint's entries.",
]


def render(results: dict) -> str:
    out = ["# GR(1) synthesis benchmark", ""]
    meta = results["meta"]
    out.append(f"Machine: {meta['machine']}, Python {meta['python']}, {meta['cpus']} CPUs; "
               f"load average {meta['load_before']} before, {meta['load_after']} after "
               f"(a shared machine: other work ran at the same time). Run: `{meta['command']}`.")
    out.append("")
    out.append("## GenBuf and AMBA (jcss12)")
    out.append("")
    out.append("Realizability = parse + encode + fixpoint (ltl), translation + `solve_streett_game` + "
               "`is_realizable` (omega). Strategy = the symbolic controller plus the per-goal strategy "
               "relations built as BDDs (ltl; the controller alone needs only the fixpoint's iterates), "
               "`make_streett_transducer` (omega). *omega / ltl* and *slugs / ltl* are speed-ups of ltl "
               "(higher is better); slugs figures are realizability only, from the benchmarks README. "
               "CPU = ltl's process time for both phases.")
    out.append("")
    out.append("| spec | ltl realizability ms | ltl strategy ms | ltl CPU ms | omega realizability ms | "
               "omega strategy ms | omega / ltl (realiz.) | omega / ltl (strategy) | slugs s | slugs / ltl |")
    out.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for row in results["benchmarks"]:
        ours, om = row["ltl"], row.get("omega") or {}
        slugs = SLUGS_S.get(row["spec"])
        out.append(f"| {row['spec']} | {fmt(ours['realizability_ms'])} | {fmt(ours['strategy_ms'])} | "
                   f"{fmt(ours['cpu_ms'])} | {fmt(om.get('realizability_ms')) if om else '-'} | "
                   f"{fmt(om.get('strategy_ms')) if om else '-'} | "
                   f"{ratio(om.get('realizability_ms'), ours['realizability_ms'])} | "
                   f"{ratio(om.get('strategy_ms'), ours['strategy_ms'])} | "
                   f"{slugs if slugs else '-'} | "
                   f"{ratio(slugs * 1e3 if slugs else None, ours['realizability_ms'])} |")
    if results.get("robot"):
        out += ["", "## Robot-like specs (sorting n cubes with two arms)", "",
                "Median of the runs. Total = parse + synthesize (realizability + explicit controller); "
                "the independent check is extra.", "",
                "| spec | cubes | variables | reordering | parse ms | realizability ms | explicit controller ms | "
                "total ms | check ms | states |", "|---|---:|---:|---|---:|---:|---:|---:|---:|---:|"]
        for row in results["robot"]:
            out.append(f"| {row['kind']} | {row['cubes']} | {row['variables']} | "
                       f"{'default' if row['reorder'] else 'off'} | "
                       f"{fmt(row['parse_ms'], 1)} | {fmt(row['realizability_ms'], 1)} | "
                       f"{fmt(row['strategy_ms'], 1)} | {fmt(row['total_ms'], 1)} | {fmt(row['check_ms'], 1)} | "
                       f"{row['states']} |")
    if results.get("ablation"):
        out += ["", "## What each technique buys (realizability only)", "",
                "Encode + fixpoint, one run each (wall ms / CPU ms).", ""]
        names = list(results["ablation"])
        out.append("| variant | " + " | ".join(names) + " |")
        out.append("|---|" + "---:|" * len(names) + "")
        labels = [r["label"] for r in results["ablation"][names[0]]]
        for k, label in enumerate(labels):
            cells = []
            for n in names:
                r = results["ablation"][n][k]
                cells.append("timeout" if r["wall_ms"] is None else f"{r['wall_ms']:,.0f} / {r['cpu_ms']:,.0f}")
            out.append(f"| {label} | " + " | ".join(cells) + " |")
    notes = list(results.get("notes", []))
    if any((row.get("omega") or {}).get("reused") for row in results["benchmarks"]):
        notes.insert(0, "omega's figures were reused from an earlier run of this script on the same machine "
                        "(`--omega-from`; omega does not change, and one full omega run takes about an hour).")
    notes += NOTES
    out += ["", "## Notes", ""] + [f"- {n}" for n in notes]
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes only, no ablation")
    ap.add_argument("--only", help="comma-separated spec names (genbuf_N, jcss12_N)")
    ap.add_argument("--no-omega", action="store_true")
    ap.add_argument("--no-ablation", action="store_true")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per omega phase and ablation run")
    ap.add_argument("--out", default=str(RESULTS), help="results directory")
    ap.add_argument("--omega-from", metavar="JSON",
                    help="reuse omega's figures from an earlier results file (omega does not change)")
    args = ap.parse_args(argv)

    names = [f"genbuf_{n}" for n in GENBUF] + [f"jcss12_{n}" for n in JCSS]
    if args.quick:
        names = [n for n in names if n in ("genbuf_2", "genbuf_5", "genbuf_10", "jcss12_2")]
    if args.only:
        names = args.only.split(",")
    results: dict = {"meta": {
        "machine": platform.machine(), "python": platform.python_version(), "cpus": os.cpu_count(),
        "load_before": " ".join(f"{x:.2f}" for x in os.getloadavg()),
        "command": "python bench/gr1_synthesis.py " + " ".join(argv if argv is not None else sys.argv[1:]),
    }, "benchmarks": [], "robot": [], "ablation": {}, "notes": []}

    earlier = {}
    if args.omega_from:
        earlier = {r["spec"]: r.get("omega") for r in json.loads(Path(args.omega_from).read_text())["benchmarks"]}
    for name in names:
        ours = run_ours(name)
        row = {"spec": name, "ltl": ours}
        if earlier.get(name):
            row["omega"] = dict(earlier[name], reused=True)
        elif not args.no_omega:
            row["omega"] = run_omega(name, args.timeout)
        results["benchmarks"].append(row)
        om = row.get("omega")
        omega_text = (f"omega {fmt(om.get('realizability_ms')):>9} ms  {fmt(om.get('strategy_ms')):>9} ms"
                      if om else "omega not run")
        print(f"{name:10s} ltl realizability {fmt(ours['realizability_ms']):>9} ms  strategy "
              f"{fmt(ours['strategy_ms']):>9} ms | {omega_text}", flush=True)

    robots: list[tuple[str, int, str | None]] = []
    compiled = compiled_robot_spec()
    if compiled is not None:
        robots.append(("compiler (sort-29)", 8, compiled))
    else:
        results["notes"].append("the project compiler's spec could not be generated (lang2ltl compile failed)")
    robots += [("synthetic", n, None) for n in ([2, 4] if args.quick else [4, 6, 8])]
    for kind, n, text in robots:
        for reorder in (True, False):
            row = run_robot(n, reps=3 if args.quick else 7, reorder=reorder, text=text)
            row.update(kind=kind, cubes=n, reorder=reorder)
            results["robot"].append(row)
            print(f"robot {kind} {n} cubes reorder={reorder}: total {row['total_ms']:.1f} ms "
                  f"(realizability {row['realizability_ms']:.1f}, controller {row['strategy_ms']:.1f}), "
                  f"{row['states']} states", flush=True)

    if not (args.quick or args.no_ablation):
        for name in ("genbuf_20", "jcss12_3", "robot_8", "compiler_8"):
            if name == "compiler_8":
                if compiled is None:
                    continue
                spec = read_structuredslugs(compiled, name)
            else:
                spec = ablation_spec(name)
            rows = []
            for label, opts in ABLATION:
                row = ablation_row(label, spec, args.timeout, **opts)
                rows.append(row)
                print(f"ablation {name}: {label}: {fmt(row['wall_ms'])} ms", flush=True)
            results["ablation"][name] = rows

    results["meta"]["load_after"] = " ".join(f"{x:.2f}" for x in os.getloadavg())
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "gr1_synthesis.json").write_text(json.dumps(results, indent=1) + "\n")
    text = render(results)
    (out / "gr1_synthesis.md").write_text(text)
    print()
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
