"""``lang2ltl eval``: score a grounding model on corpus entries of a split."""
from __future__ import annotations

import json
import sys

HELP = "score the grounder on corpus splits: exact match, outcomes, per phrase and phenomenon, time"


def add_arguments(p) -> None:
    p.add_argument("corpus", nargs="*", help="corpus files or directories (default: the shipped corpus)")
    p.add_argument("--split", default="test", choices=("test", "dev", "lexical", "all"),
                   help="which entries to score; 'all' scores every entry of the corpus given (for example "
                        "corpora/phrasings, which no split lists)")
    p.add_argument("--model", help="model file (default: the shipped model)")
    p.add_argument("--folds", type=int, default=None, help="cross-validate within train and dev, folds by world")
    p.add_argument("--beam", type=int, default=None)
    p.add_argument("--mode", default="hmdcg", choices=("dcg", "hdcg", "mdcg", "hmdcg"))
    p.add_argument("--json", action="store_true")
    p.add_argument("--plot", metavar="PNG", help="write a learning curve (accuracy against training size)")
    p.add_argument("--no-outcomes", action="store_true", help="skip the final-state comparison (faster)")


def run(args) -> int:
    from corpora.format import load_corpus
    from corpora.splits import load_splits, training_ids
    from lang2ltl.default_model import default_grounder
    from lang2ltl.evaluate import evaluate_entries, fold_evaluation, learning_curve
    from tqdm import tqdm

    entries = load_corpus(args.corpus or None)
    splits = load_splits(missing_ok=True)
    if args.folds:
        pool = [e for e in entries if e.id in set(training_ids(entries))]
        report = fold_evaluation(pool, args.folds, beam=args.beam, mode=args.mode)
    else:
        wanted = set(splits.get(args.split, []))
        chosen = list(entries) if args.split == "all" else [e for e in entries if e.id in wanted]
        if not chosen:
            print(f"lang2ltl eval: error: the {args.split} split has no entries here", file=sys.stderr)
            return 2
        grounder = default_grounder(args.beam, args.mode, args.model)
        bar = tqdm(total=len(chosen), desc=f"eval {args.split}", unit="monologue", file=sys.stderr,
                   disable=not sys.stderr.isatty())
        rep = evaluate_entries(grounder, chosen, outcomes=not args.no_outcomes, progress=lambda: bar.update(1),
                               lexical_words=splits.get("lexical_words") if args.split == "lexical" else None)
        bar.close()
        report = rep.to_json()
        if args.no_outcomes:  # not measured, rather than a misleading 0
            report["final_state_accuracy"] = report["final_state_accuracy_segmented"] = None
        report["split"] = args.split
        report["model"] = args.model or "shipped"
    if args.plot:
        pool = [e for e in entries if e.id in set(training_ids(entries))]
        test = [e for e in entries if e.id in set(splits.get("test", []))]
        learning_curve(pool, test, args.plot, beam=args.beam, mode=args.mode)
        report["plot"] = args.plot
    if args.json:
        print(json.dumps({k: v for k, v in report.items() if k != "errors"}, indent=2))
    else:
        for k, v in report.items():
            if k in ("errors",):
                continue
            print(f"{k}: {'skipped (--no-outcomes)' if v is None else v}")
    return 0
