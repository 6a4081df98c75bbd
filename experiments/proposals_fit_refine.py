"""The rigid-fit choice of region proposals through the shipped search, refined or not, against the default
search (issue 13, item 3; stage 2 of ``proposals_fit.py``).

    python experiments/proposals_fit_refine.py run --set validation|poses [--shard i/n]   # resumable
    python experiments/proposals_fit_refine.py summary   # -> reports/eval/multistart/proposals_fit_refine.json

Stage 1 (``proposals_fit.py``, unrefined, the experiment's own code) passed its bar: of the 10 cheapest
proposals, the one the partial fits best rigidly, 0.756 against 0.676 for the cheapest on the 64
validation pairs. Here every pair runs :func:`mmpartial.proposals.proposal_search` (the library's
code, :mod:`mmpartial.region_fit`) three times, as ``RefineConfig.proposal_select`` says:

* ``cost``: the default search since session 10 (the 8 cheapest refined, the lowest final cost);
* ``fit``: of the 10 cheapest, the best rigid fit, not refined;
* ``fit-refined``: that proposal, refined by the dual alignment (defaults, stopping rule).

Rule, written before this script's first run: the better of ``fit`` and ``fit-refined`` over the 64
pairs becomes the default ``proposal_select`` if it beats ``cost`` by at least +0.02 over the 64 and
is at least ``cost`` - 0.005 on each set; otherwise the default stays. Only then is CUTS read, once,
with what ``mmpartial localize --init multistart`` runs (the gated rigid view step first), through
``reports/eval/multistart/run.sh``. Sets: those of ``proposals_metric.py`` (the 32 nested validation
cuts; 32 fresh TOSCA pose cuts, seed 2600).
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.proposals_metric import SETS, samples  # noqa: E402
from experiments.records import done, pending, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "multistart"
LINES = OUT / "proposals_fit_refine_per_pair.jsonl"
SUMMARY = OUT / "proposals_fit_refine.json"
SELECTS = ("cost", "fit", "fit-refined")
GAIN, FLOOR = 0.02, -0.005


def run_pair(name, partial, full, gt) -> dict:
    from mmpartial.align import RefineConfig, Refiner
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import normalize_pair
    from mmpartial.proposals import proposal_search
    from mmpartial.scores import iou, trivial_baselines

    mass = lumped_mass(full.V, full.F)
    p_n, f_n, _ = normalize_pair(partial, full)
    base = trivial_baselines(gt, mass=mass, F=full.F, V=full.V)
    rec = {"name": name, "all_ones": base["all_ones_iou"], "random_region": base["random_region_iou"]}
    for sel in SELECTS:
        t0 = time.perf_counter()
        res = proposal_search(Refiner(p_n, f_n, RefineConfig(mode="dual", proposal_select=sel)))
        rec[sel] = {"iou": iou(res.mask, gt, mass), "cost": res.cost, "seconds": time.perf_counter() - t0,
                    "chosen": next(s["start"] for s in res.starts if s["chosen"])}
    return rec


def run(which: str, spec: str) -> None:
    LINES.parent.mkdir(parents=True, exist_ok=True)
    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for name, partial, full, gt in pending(samples(which), spec, finished, lambda t: (which, t[0])):
            rec = {"set": which, **run_pair(name, partial, full, gt)}
            print(json.dumps(rec), file=f, flush=True)
            print(f"{which} {name}: " + ", ".join(f"{s} {rec[s]['iou']:.3f} ({rec[s]['seconds']:.0f} s)"
                                                  for s in SELECTS), flush=True)


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    out = {"command": "python experiments/proposals_fit_refine.py run --set validation && python "
                      "experiments/proposals_fit_refine.py run --set poses && python "
                      "experiments/proposals_fit_refine.py summary",
           "rule": {"gain": GAIN, "floor_per_set": FLOOR}, "sets": {}}
    for s in SETS:
        sel = [r for r in rows if r["set"] == s]
        if sel:
            out["sets"][s] = {"n": len(sel), "all_ones": float(np.mean([r["all_ones"] for r in sel])),
                              "random_region": float(np.mean([r["random_region"] for r in sel])),
                              **{k: float(np.mean([r[k]["iou"] for r in sel])) for k in SELECTS},
                              "median_seconds": {k: float(np.median([r[k]["seconds"] for r in sel])) for k in SELECTS}}
    out["all"] = {k: float(np.mean([r[k]["iou"] for r in rows])) for k in SELECTS}
    out["all"]["all_ones"] = float(np.mean([r["all_ones"] for r in rows]))
    if all(s in out["sets"] and out["sets"][s]["n"] >= 32 for s in SETS):
        best = max(SELECTS[1:], key=lambda k: out["all"][k])
        ok = out["all"][best] >= out["all"]["cost"] + GAIN and all(
            out["sets"][s][best] >= out["sets"][s]["cost"] + FLOOR for s in SETS)
        out["verdict"] = {"best": best, "iou": out["all"][best], "cost": out["all"]["cost"], "adopted": bool(ok)}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS))
