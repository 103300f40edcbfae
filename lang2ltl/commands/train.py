"""``lang2ltl train``: fit the grounding model (and the sentence segmenter) on annotated corpora (L-BFGS, scipy)."""
from __future__ import annotations

import json
import sys

HELP = "train the grounding model on corpus files (or rebuild the shipped default model)"


def add_arguments(p) -> None:
    p.add_argument("corpus", nargs="*", help="corpus JSONL files or directories (all their entries train)")
    p.add_argument("--out", help="where to write the model (JSON)")
    p.add_argument("--default", action="store_true",
                   help="rebuild the shipped model from the shipped corpus's train and dev splits")
    p.add_argument("--l2", type=float, default=None, help="L2 regularization weight")
    p.add_argument("--max-iter", type=int, default=None, help="L-BFGS iterations per round (default 60)")
    p.add_argument("--rounds", type=int, default=2, choices=(1, 2), help="training rounds (2: on predicted children)")
    p.add_argument("--segmenter-out", help="also learn the sentence segmenter from the same entries and write it "
                   "here (--default rebuilds the shipped one)")


def run(args) -> int:
    from lang2ltl.default_model import DEFAULT_MODEL_PATH, training_entries
    from lang2ltl.segment import DEFAULT_SEGMENTER_PATH
    from lang2ltl.train import L2, MAX_ITER, train

    if args.default:
        if args.corpus:
            print("lang2ltl train: error: --default trains on the shipped corpus; give no corpus paths",
                  file=sys.stderr)
            return 2
        entries = training_entries()
        out = args.out or str(DEFAULT_MODEL_PATH)
    else:
        if not args.corpus or not args.out:
            print("lang2ltl train: error: give corpus paths and --out (or --default)", file=sys.stderr)
            return 2
        from corpora.format import load_corpus
        entries = load_corpus(args.corpus)
        out = args.out
    if not entries:
        print("lang2ltl train: error: no training entries", file=sys.stderr)
        return 2
    model = train(entries, l2=L2 if args.l2 is None else args.l2, max_iter=args.max_iter or MAX_ITER, rounds=args.rounds)
    if args.default:
        model.meta["shipped"] = True
    from pathlib import Path
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    model.save(out)
    meta = {k: v for k, v in model.meta.items() if k != "entries"}
    seg_out = args.segmenter_out or (str(DEFAULT_SEGMENTER_PATH) if args.default else None)
    if seg_out:
        from lang2ltl.parse import load_pipeline
        from lang2ltl.segment import train_segmenter
        Path(seg_out).parent.mkdir(parents=True, exist_ok=True)
        train_segmenter(entries, load_pipeline()).save(seg_out)
        meta["segmenter"] = seg_out
    print(json.dumps({"model": out, "entries": len(entries), **meta}, indent=2))
    return 0
