"""Run every benchmark in turn (``make bench``); each writes its own bench/results/<name>.{md,json}.

    .venv/bin/python bench/run_all.py                     # all of them (a few hours on 2 cores)
    .venv/bin/python bench/run_all.py compile_synth grounder

A benchmark that fails does not stop the others; the exit code is 1 if any failed. Extra
options for one benchmark are not taken here: run its script directly (each has ``--help``).
"""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: Cheapest first, so a short session still gets the quick results.
ORDER = ("compile_synth", "grounder", "gr1_synthesis", "sim_tasks", "e2e")


def main(argv: list[str]) -> int:
    wanted = argv or list(ORDER)
    unknown = [w for w in wanted if w not in ORDER]
    if unknown:
        print(f"run_all: error: unknown benchmark(s) {', '.join(unknown)}; choose from {', '.join(ORDER)}",
              file=sys.stderr)
        return 2
    failed = []
    for name in wanted:
        t0 = time.monotonic()
        print(f"== bench/{name}.py", flush=True)
        try:
            rc = subprocess.call([sys.executable, str(HERE / f"{name}.py")])
        except KeyboardInterrupt:
            print("run_all: interrupted; results written so far are kept", file=sys.stderr)
            return 130
        print(f"== bench/{name}.py: exit {rc} after {time.monotonic() - t0:.0f} s", flush=True)
        if rc != 0:
            failed.append(name)
    if failed:
        print(f"run_all: failed: {', '.join(failed)}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
