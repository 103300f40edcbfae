"""End-to-end benchmark of ``lang2ltl run`` on corpus monologues (outside CI; takes a while, no video).

    .venv/bin/python bench/e2e.py                      # the first 20 test-split entries of each task
    .venv/bin/python bench/e2e.py --per-task 2 --out /tmp/b

Entries: the first ``--per-task`` ids (sorted) of each task in ``corpora/splits/test.txt``,
each on its corpus world, with the shipped model and the parser's own sentence
segmentation (the learned segmenter: ``lang2ltl run`` sees a text, not the corpus's sentences). For every entry:

- **grounding success**: the model's groundings, compiled, synthesized and run by the
  symbolic executor, give the corpus's expected outcome (the whole final state,
  conflicting sentences, or missing object) -- no simulator;
- **sim success**: the corpus's *labelled* groundings, run in the loop on the simulated
  Baxter (``lang2ltl run`` with a grounder that returns the labels), end in the expected
  final state with the task checks passing. Only entries that expect a final state;
- **end-to-end success**: ``lang2ltl run`` on the text (whole text, then streaming)
  ends as the corpus expects: exit 0 with the expected final state (for the cubes that
  appeared) and aligned stacks, exit 3 naming the expected sentences, or exit 2 for the
  expected missing object;
- **time from the start of input to the first arm motion**, with sentences paced one
  every 2 s (CONTRACTS, "Streaming measurements"), streaming against waiting for the
  whole text, and the wall time of each episode.

Results go to ``bench/results/e2e.{json,md}``; partial results are saved after every entry.
"""
from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import sim  # noqa: E402,F401  (GL backend default)
from corpora.format import load_corpus  # noqa: E402
from lang2ltl.default_model import default_grounder  # noqa: E402
from lang2ltl.evaluate import outcome_matches  # noqa: E402
from lang2ltl.groundings import Groundings, SentenceGroundings  # noqa: E402
from lang2ltl.io import atomic_write_json, atomic_write_text  # noqa: E402
from lang2ltl.parse import Parser  # noqa: E402
from lang2ltl.runner import Episode, RunOptions  # noqa: E402
from lang2ltl.symbols import parse_symbol  # noqa: E402


class LabelGrounder:
    """Returns an entry's labelled root groundings (for the sim-only success rate)."""

    def __init__(self, entry, world):
        self.roots = [frozenset(parse_symbol(t, world) for t in s.root.symbols) for s in entry.sentences]
        self.texts = [entry.sentence_text(i) for i in range(len(entry.sentences))]

    def ground(self, parse, world):
        sents = tuple(SentenceGroundings(i, t, r) for i, (t, r) in enumerate(zip(self.texts, self.roots)))
        return Groundings(parse.text, sents), [SimpleNamespace(root=r) for r in self.roots]


def grounding_ok(entry, world, roots, texts) -> bool:
    """The model's groundings give the expected outcome symbolically. Stricter than
    ``lang2ltl.evaluate.outcome_matches`` on final states: every cube of the expectation is compared,
    and an arriving cube that no goal moves counts as staying on the table where it arrives."""
    from lang2ltl.errors import Lang2LtlError
    from lang2ltl.pipeline import evaluate
    if entry.expected.final_state is None:
        return bool(outcome_matches(entry, world, roots, texts))
    try:
        out = evaluate(world, roots, texts, None, check=False, find_core=False)
    except Lang2LtlError:
        return False
    if not out.realizable or out.run is None:
        return False
    got = dict(out.run.final_state)
    for c in world.cubes:
        if c.id not in got and c.arrives_at_ms is not None:
            got[c.id] = "table"
    return got == dict(entry.expected.final_state)


def select(per_task: int) -> list:
    ids = [line.strip() for line in (ROOT / "corpora/splits/test.txt").read_text().splitlines() if line.strip()]
    entries = {e.id: e for e in load_corpus()}
    out = []
    for task in ("sorting", "stacking"):
        out += sorted((entries[i] for i in ids if entries[i].task == task), key=lambda e: e.id)[:per_task]
    return out


def expected_ok(entry, report: dict) -> bool:
    """Whether a run ended as the corpus expects."""
    exp = entry.expected
    code = report["exit_code"]
    if exp.missing_object is not None:
        return code == 2 and "there is no" in report["message"]
    if exp.unrealizable is not None:
        return code == 3 and sorted(report["core"]) == sorted(f"[s{i}]" for i in exp.unrealizable)
    if report["final_state"] is None or code not in (0, 4):
        return False
    present = {c: s for c, s in report["final_state"].items() if c not in report["not_arrived"]}
    if any(exp.final_state.get(c) != s for c, s in present.items()):
        return False
    judgement = report.get("judgement") or {}
    return not judgement.get("task_failures")


def episode(entry, world, stream: bool, grounder, parser, seed: int, spans=None) -> dict:
    options = RunOptions(stream=stream, seed=seed)
    t = time.perf_counter()
    result = Episode(world, entry.text, options, None, None, f"corpus {entry.world_id}", grounder, parser,
                     spans=spans).execute()
    rep = result.report
    return {"exit_code": result.exit_code, "message": result.message, "ok": expected_ok(entry, rep),
            "judged_ok": result.exit_code == 0, "first_motion_ms": rep["input"]["first_motion_ms"],
            "whole_text_first_motion_ms": rep["input"].get("whole_text_first_motion_ms"),
            "wall_ms": round((time.perf_counter() - t) * 1000, 1), "sim_ms": (rep.get("sim") or {}).get(
                "timings", {}).get("sim_ms"), "actions": len(rep["actions"]), "replans": len(rep["replans"]),
            "final_state": rep["final_state"], "status": rep["status"]}


def run_entry(entry, grounder, parser, seed: int) -> dict[str, Any]:
    world = entry.world()
    parse = parser.parse(entry.text)
    _, results = grounder.ground(parse, world)
    roots, texts = [r.root for r in results], [s.text for s in parse.sentences]
    row: dict[str, Any] = {"id": entry.id, "task": entry.task, "world": entry.world_id,
                           "sentences": len(parse.sentences), "expects": entry.expected.kind,
                           "grounding_ok": grounding_ok(entry, world, roots, texts),
                           "groundings": [sorted(map(str, r)) for r in roots]}
    if entry.expected.final_state is not None:
        spans = [s.span for s in entry.sentences]
        row["sim"] = episode(entry, world, False, LabelGrounder(entry, world), parser, seed, spans)
    row["whole_text"] = episode(entry, world, False, grounder, parser, seed)
    row["stream"] = episode(entry, world, True, grounder, parser, seed)
    return row


def rate(rows, key) -> float | None:
    vals = [key(r) for r in rows]
    vals = [v for v in vals if v is not None]
    return round(sum(vals) / len(vals), 4) if vals else None


def summarize(rows: list[dict]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, sel in (("sorting", [r for r in rows if r["task"] == "sorting"]),
                      ("stacking", [r for r in rows if r["task"] == "stacking"]), ("all", rows)):
        if not sel:
            continue
        fm_whole = [r["whole_text"]["first_motion_ms"] for r in sel if r["whole_text"]["first_motion_ms"]]
        fm_stream = [r["stream"]["first_motion_ms"] for r in sel if r["stream"]["first_motion_ms"]]
        g = rate(sel, lambda r: int(r["grounding_ok"]))
        s = rate(sel, lambda r: int(r["sim"]["ok"]) if "sim" in r else None)
        e = rate(sel, lambda r: int(r["whole_text"]["ok"]))
        out[name] = {
            "entries": len(sel), "grounding_success": g, "sim_success": s, "e2e_success": e,
            "e2e_stream_success": rate(sel, lambda r: int(r["stream"]["ok"])),
            "product_grounding_sim": round(g * s, 4) if g is not None and s is not None else None,
            "first_motion_whole_text_ms": _stats(fm_whole), "first_motion_stream_ms": _stats(fm_stream),
            # Wall and simulated time of the episodes in which the robot moved.
            "wall_whole_text_ms": _stats([r["whole_text"]["wall_ms"] for r in sel if r["whole_text"]["actions"]]),
            "wall_stream_ms": _stats([r["stream"]["wall_ms"] for r in sel if r["stream"]["actions"]]),
            "sim_whole_text_ms": _stats([r["whole_text"]["sim_ms"] for r in sel if r["whole_text"]["actions"]]),
        }
    return out


def _stats(v: list[float]) -> dict[str, float] | None:
    if not v:
        return None
    v = sorted(v)
    return {"median": round(statistics.median(v), 1), "mean": round(statistics.fmean(v), 1),
            "p95": round(v[min(len(v) - 1, int(round(0.95 * (len(v) - 1))))], 1), "n": len(v)}


def markdown(summary: dict, rows: list[dict], meta: dict) -> str:
    def pct(x):
        return "n/a" if x is None else f"{100 * x:.0f}%"

    def sec(d, k="median"):
        return "n/a" if not d else f"{d[k] / 1000:.1f}"

    lines = ["# End-to-end benchmark (`bench/e2e.py`)", "",
             f"{meta['entries']} test-split monologues ({meta['per_task']} per task, first by id), their corpus "
             f"worlds, the shipped model, no video. Input paced one sentence every {meta['pace_ms'] / 1000:.0f} s; "
             f"machine: {meta['machine']}; total {meta['total_s'] / 60:.1f} min; code {meta['commit']}, model "
             f"sha256 {meta['model_sha256']}.", "",
             "| task | entries | grounding | sim (labels) | grounding x sim | e2e (whole text) | e2e (streaming) "
             "| first motion, whole text [s] | first motion, streaming [s] | wall / episode, whole text [s] "
             "| wall / episode, streaming [s] | simulated / episode [s] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, s in summary.items():
        lines.append(f"| {name} | {s['entries']} | {pct(s['grounding_success'])} | {pct(s['sim_success'])} | "
                     f"{pct(s['product_grounding_sim'])} | {pct(s['e2e_success'])} | {pct(s['e2e_stream_success'])} | "
                     f"{sec(s['first_motion_whole_text_ms'])} | {sec(s['first_motion_stream_ms'])} | "
                     f"{sec(s['wall_whole_text_ms'])} | {sec(s['wall_stream_ms'])} | "
                     f"{sec(s['sim_whole_text_ms'])} |")
    lines += ["", "Times are medians; first motion over the episodes in which the robot moved, wall and simulated "
              "time per episode likewise (wall includes scene set-up, grounding and synthesis). Grounding: the model's groundings give the corpus's expected outcome "
              "symbolically. Sim: the labelled groundings run in the loop reach the expected final state "
              "(entries that expect one). e2e: `lang2ltl run` on the text ends as the corpus expects (final state "
              "and aligned stacks, or exit 3 with the expected sentences, or exit 2 for a missing object).", "",
              "| id | expects | grounding | sim | e2e whole | e2e stream | exit (whole/stream) | first motion whole / "
              "stream [s] | wall whole / stream [s] |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        w, st = r["whole_text"], r["stream"]
        fm = "/".join("-" if x is None else f"{x / 1000:.1f}" for x in (w["first_motion_ms"], st["first_motion_ms"]))
        lines.append(f"| {r['id']} | {r['expects']} | {'ok' if r['grounding_ok'] else 'no'} | "
                     f"{'ok' if r.get('sim', {}).get('ok') else ('-' if 'sim' not in r else 'no')} | "
                     f"{'ok' if w['ok'] else 'no'} | {'ok' if st['ok'] else 'no'} | {w['exit_code']}/{st['exit_code']} | "
                     f"{fm} | {w['wall_ms'] / 1000:.1f} / {st['wall_ms'] / 1000:.1f} |")
    failures = [r for r in rows if not r["whole_text"]["ok"] or not r["stream"]["ok"] or
                ("sim" in r and not r["sim"]["ok"])]
    if failures:
        lines += ["", "Failures (exit code and message):", ""]
        for r in failures:
            for k in ("sim", "whole_text", "stream"):
                if k in r and not r[k]["ok"]:
                    lines.append(f"- {r['id']} {k}: exit {r[k]['exit_code']}: {r[k]['message'] or r[k]['status']}")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--per-task", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    grounder, parser = default_grounder(), Parser()
    entries = select(args.per_task)
    rows = []
    t0 = time.perf_counter()
    import hashlib
    import subprocess
    from lang2ltl.default_model import DEFAULT_MODEL_PATH
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    meta = {"per_task": args.per_task, "entries": len(entries), "seed": args.seed, "pace_ms": 2000.0,
            "commit": commit, "model_sha256": hashlib.sha256(DEFAULT_MODEL_PATH.read_bytes()).hexdigest()[:12],
            "ids": [e.id for e in entries],
            "machine": f"{platform.machine()}, {platform.python_version()}, {__import__('os').cpu_count()} cores"}
    for k, e in enumerate(entries):
        row = run_entry(e, grounder, parser, args.seed)
        rows.append(row)
        print(f"[{k + 1}/{len(entries)}] {e.id}: grounding {'ok' if row['grounding_ok'] else 'no'}, "
              f"sim {row.get('sim', {}).get('ok', '-')}, e2e {row['whole_text']['ok']}/{row['stream']['ok']}, "
              f"first motion {row['whole_text']['first_motion_ms']}/{row['stream']['first_motion_ms']} ms, "
              f"wall {row['whole_text']['wall_ms'] / 1000:.0f}/{row['stream']['wall_ms'] / 1000:.0f} s", flush=True)
        meta["total_s"] = time.perf_counter() - t0
        atomic_write_json(out / "e2e.json", {"meta": meta, "summary": summarize(rows), "entries": rows})
    summary = summarize(rows)
    meta["total_s"] = time.perf_counter() - t0
    atomic_write_json(out / "e2e.json", {"meta": meta, "summary": summary, "entries": rows})
    atomic_write_text(out / "e2e.md", markdown(summary, rows, meta))
    print(markdown(summary, rows, meta))
    return 0


if __name__ == "__main__":
    sys.exit(main())
