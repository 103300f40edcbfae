"""Human-readable output and the files a compile or plan writes (every file atomically)."""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Sequence

from .errors import BadInput
from .io import atomic_write_json, atomic_write_text
from .pipeline import Outcome


def describe_symbol(sym, world) -> str:
    """Words for a grounding: ``r2 (the red cube)``, ``in left_bin``, ``place r1 in left_bin``."""
    if sym.kind == "object" and sym.id in world:
        o = world.get(sym.id)
        what = f"the {o.color + ' ' if o.color else ''}{o.type}"
        return f"{sym.id} ({what})"
    if sym.kind == "all" and sym.get("type", "cube") == "cube" and not sym.get("rel") and not sym.get("except"):
        colour = sym.get("colour")
        ids = [c.id for c in world.cubes if colour is None or c.color == colour]
        if ids:
            return f"{sym} (the {colour + ' ' if colour else ''}cubes: {', '.join(ids)})"
    return str(sym)


def sentence_in_words(sg, world) -> dict[str, Any]:
    """One sentence's groundings in words: ``{"sentence", "root", "phrases": ['"it" -> r2 (the red cube)'], ...}``."""
    phrases = []
    for p in sg.phrases[1:]:  # phrases[0] is the root, shown as the sentence's instructions
        if not p.symbols:
            continue
        phrases.append(f'"{p.text}" -> ' + ", ".join(describe_symbol(x, world) for x in sorted(p.symbols, key=str)))
    return {"sentence": sg.text, "root": sorted(str(x) for x in sg.root), "phrases": phrases,
            "probability": sg.probability}


def spec_size(spec) -> dict[str, int]:
    """Inputs, outputs and conjuncts of a spec."""
    return {"inputs": len(spec.env_vars), "outputs": len(spec.sys_vars),
            "conjuncts": sum(len(getattr(spec, s)) for s in ("env_init", "sys_init", "env_trans", "sys_trans",
                                                             "env_liveness", "sys_liveness"))}


def print_outcome(outcome: Outcome, texts: Sequence[str], out=None) -> None:
    import sys
    out = out or sys.stdout
    spec = outcome.compiled.spec if outcome.compiled else None
    if spec is not None:
        n_in, n_out = len(spec.env_vars), len(spec.sys_vars)
        n_conj = sum(len(getattr(spec, s)) for s in ("env_init", "sys_init", "env_trans", "sys_trans",
                                                     "env_liveness", "sys_liveness"))
        print(f"spec: {n_in} inputs, {n_out} outputs, {n_conj} conjuncts", file=out)
    for note in (outcome.task.notes if outcome.task else ()):
        print(f"  note: {note}", file=out)
    if outcome.realizable is False:
        print("realizable: no", file=out)
        return
    print(f"realizable: yes ({outcome.timings.get('synth_ms', 0):.0f} ms); controller: "
          f"{getattr(outcome.controller, 'num_states', '?')} states", file=out)
    if outcome.check_ok is not None:
        print(f"check: {'passed' if outcome.check_ok else 'FAILED'} ({outcome.check_reason})", file=out)
    if outcome.run is not None:
        for a in outcome.run.actions:
            print(f"  step {a.step}: {a.describe()}", file=out)
        print("final state: " + ", ".join(f"{k}: {v}" for k, v in sorted(outcome.run.final_state.items())), file=out)


def write_outputs(directory: str | os.PathLike, outcome: Outcome, report: dict[str, Any]) -> Path:
    """spec.structuredslugs, controller.json, controller.dot, actions.json and report.json in ``directory``."""
    d = Path(directory)
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BadInput(f"{d}: cannot create output directory: {exc.strerror}") from None
    if outcome.compiled is not None:
        atomic_write_text(d / "spec.structuredslugs", outcome.spec_text)
    ctrl = outcome.controller
    if ctrl is not None and hasattr(ctrl, "to_json"):
        atomic_write_json(d / "controller.json", ctrl.to_json(), indent=None)
        atomic_write_text(d / "controller.dot", ctrl.to_dot())
    if outcome.run is not None:
        atomic_write_json(d / "actions.json", [a.to_json() for a in outcome.run.actions])
    atomic_write_json(d / "report.json", report)
    return d
