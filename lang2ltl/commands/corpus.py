"""``lang2ltl corpus``: validate, measure, extend and inspect the corpora."""
from __future__ import annotations

import json
import sys

HELP = "corpus tools: validate, stats, add (bracket notation), show, annotate, splits"


def add_arguments(p) -> None:
    sub = p.add_subparsers(dest="corpus_command", metavar="ACTION")
    v = sub.add_parser("validate", help="check entries (schema, world, symbols, spans, expected outcome); exit 1 on problems")
    v.add_argument("paths", nargs="*", help="corpus files or directories (default: the shipped corpus)")
    v.add_argument("--no-outcome", action="store_true", help="skip compiling and executing the labels")
    s = sub.add_parser("stats", help="counts per task, split, source and phenomenon, and diversity measures")
    s.add_argument("paths", nargs="*")
    s.add_argument("--json", action="store_true")
    a = sub.add_parser("add", help="convert bracket-notation blocks, validate them, and add them to the corpus")
    a.add_argument("files", nargs="+")
    a.add_argument("--replace", action="store_true", help="replace entries with the same id")
    a.add_argument("--dry-run", action="store_true", help="validate only")
    a.add_argument("--no-outcome", action="store_true", help="with --dry-run: skip compiling the labels")
    a.add_argument("--out", help="JSONL file to add to (default: corpora/<task>.jsonl)")
    sh = sub.add_parser("show", help="print entries in bracket notation")
    sh.add_argument("ids", nargs="+")
    an = sub.add_parser("annotate", help="propose a bracket skeleton for a text in a world, for an author to correct")
    an.add_argument("world")
    an.add_argument("text")
    sp = sub.add_parser("splits", help="rewrite the split files from splits/worlds.json and splits/lexical.json")
    sp.add_argument("--words", nargs="*", help="held-out words for the lexical split")


def run(args) -> int:
    cmd = getattr(args, "corpus_command", None)
    if cmd is None:
        print("lang2ltl corpus: error: choose validate, stats, add, show, annotate or splits", file=sys.stderr)
        return 2
    return {"validate": _validate, "stats": _stats, "add": _add, "show": _show, "annotate": _annotate,
            "splits": _splits}[cmd](args)


def _progress(total: int, desc: str):
    from tqdm import tqdm
    return tqdm(total=total, desc=desc, unit="entry", file=sys.stderr, disable=not sys.stderr.isatty())


def _validate(args) -> int:
    from corpora.format import load_corpus
    from corpora.validate import validate
    entries = load_corpus(args.paths or None)
    bar = _progress(len(entries), "validating")
    problems = validate(entries, outcome=not args.no_outcome, progress=lambda: bar.update(1))
    bar.close()
    for p in problems:
        print(p)
    print(f"{len(entries)} entries, {len(problems)} problem(s)", file=sys.stderr)
    return 1 if problems else 0


def _stats(args) -> int:
    from corpora.format import load_corpus
    from corpora.stats import compute
    stats = compute(load_corpus(args.paths or None))
    if args.json:
        print(json.dumps(stats, indent=2))
        return 0
    for k, v in stats.items():
        if isinstance(v, dict):
            print(f"{k}:")
            for kk, vv in v.items():
                print(f"  {kk}: {vv}")
        elif isinstance(v, list):
            print(f"{k}:")
            for item in v:
                print(f"  {item}")
        else:
            print(f"{k}: {v}")
    return 0


def _add(args) -> int:
    from corpora.format import CORPUS_DIR, from_bracket, load_corpus, write_jsonl
    from corpora.validate import validate
    from lang2ltl.io import read_text_file
    new = []
    for f in args.files:
        new += from_bracket(read_text_file(f, "bracket file"), f)
    if args.no_outcome and not args.dry_run:
        print("lang2ltl corpus add: error: --no-outcome only checks (use it with --dry-run)", file=sys.stderr)
        return 2
    problems = validate(new, outcome=not args.no_outcome)
    for p in problems:
        print(p)
    if problems:
        print(f"{len(problems)} problem(s); nothing added", file=sys.stderr)
        return 1
    if args.dry_run:
        print(f"{len(new)} entries valid", file=sys.stderr)
        return 0
    existing = load_corpus()
    new_ids = {e.id for e in new}
    clash = [e.id for e in existing if e.id in new_ids]
    if clash and not args.replace:
        print(f"lang2ltl corpus add: error: ids already in the corpus: {', '.join(clash)} (use --replace)",
              file=sys.stderr)
        return 2
    from pathlib import Path
    targets = {}
    for e in new:
        targets.setdefault((Path(args.out) if args.out else CORPUS_DIR / f"{e.task}.jsonl").resolve(), []).append(e)
    by_file: dict[Path, list] = {}
    for e in existing:
        by_file.setdefault(Path(e.file).resolve(), []).append(e)
    for path, add in targets.items():
        keep = [e for e in load_corpus([path]) if e.id not in new_ids] if path.exists() else []
        write_jsonl(path, sorted(keep + add, key=lambda e: e.id))
    for f, entries in by_file.items():  # --replace: drop replaced ids from the other files
        if f in targets or not any(e.id in new_ids for e in entries):
            continue
        write_jsonl(f, [e for e in entries if e.id not in new_ids])
    print(f"added {len(new)} entries", file=sys.stderr)
    return 0


def _show(args) -> int:
    from corpora.format import load_corpus, to_bracket
    by_id = {e.id: e for e in load_corpus()}
    missing = [i for i in args.ids if i not in by_id]
    if missing:
        print(f"lang2ltl corpus show: error: no entry {', '.join(missing)}", file=sys.stderr)
        return 2
    print("\n\n".join(to_bracket(by_id[i]) for i in args.ids))
    return 0


def _annotate(args) -> int:
    from corpora.annotate import propose
    from corpora.format import resolve_world
    print(propose(resolve_world(args.world), args.text))
    return 0


def _splits(args) -> int:
    from corpora.format import load_corpus
    from corpora.splits import write_splits
    out = write_splits(load_corpus(), args.words)
    for k, v in out.items():
        print(f"{k}: {len(v)} entries")
    return 0
