"""Re-ranking the cheapest region proposals by a sharper cost (issue 13, item 3).

    python experiments/proposals_sharp.py run --set validation [--shard i/n]   # resumable
    python experiments/proposals_sharp.py summary    # -> reports/eval/multistart/proposals_sharp.json
    python experiments/proposals_sharp.py run --set cuts --shard i/n          # only if validation passes

The proposal search (``experiments/proposals.py``) ranks about 200 candidate regions by their
binary-mask cost at the working resolution (1500 vertices, k = 20 per metric); the best candidate by
ground truth averages 0.81 on CUTS while the chosen one scores 0.64. Session 8's region descent
found the cost's minima nearest the truth with k = 40 at 4000 working vertices. Here the 20 cheapest
candidates are re-ranked by that sharper binary-mask cost (:meth:`mmpartial.align.Refiner.mask_cost`
of a second refiner, ``n_work`` 4000, ``k`` 40; no optimisation). Rules, fixed before any number:

* ``sharp``: the candidate of lowest sharp cost, not refined;
* ``sharp_refined``: that candidate refined by the working-resolution refiner (defaults).

Compared on the same pairs with the chosen rule of ``proposals.py`` (its records). The bar for a CUTS
run, fixed before: +0.02 over that rule on the 32 nested validation pairs.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.proposals import LINES as PROPOSAL_LINES  # noqa: E402
from experiments.proposals import samples  # noqa: E402
from experiments.records import done, pending, run_summary_main, validation_gate  # noqa: E402

SETS = ("validation", "cuts")
OUT = REPO / "reports" / "eval" / "multistart"
LINES = OUT / "proposals_sharp_per_pair.jsonl"
SUMMARY = OUT / "proposals_sharp.json"
N_RERANK = 20
SHARP = {"n_work": 4000, "k": 40}
BAR = 0.02
RULES = ("sharp", "sharp_refined")


def run_pair(name, partial, full, gt) -> dict:
    from mmpartial.align import RefineConfig, Refiner
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import normalize_pair
    from mmpartial.proposals import proposals, refine_proposal
    from mmpartial.scores import iou

    mass = lumped_mass(full.V, full.F)
    p_n, f_n, _ = normalize_pair(partial, full)
    t0 = time.perf_counter()
    r = Refiner(p_n, f_n, RefineConfig())
    sharp = Refiner(p_n, f_n, RefineConfig(**SHARP))
    top = proposals(r)[:N_RERANK]
    cands = []
    for p in top:
        m = r.work.values_to_full(p.work_mask.astype(np.float64)) >= 0.5
        cands.append({"c": p.name, "cost": p.cost, "sharp_cost": sharp.mask_cost(m), "iou": iou(m, gt, mass)})
    best = min(range(len(top)), key=lambda i: cands[i]["sharp_cost"])
    res = refine_proposal(r, top[best].work_mask)
    mask, _ = r.to_mask(res.x)
    return {"name": name, "candidates": cands, "sharp": cands[best]["iou"], "sharp_refined": iou(mask, gt, mass),
            "seconds": time.perf_counter() - t0}


def run(which: str, spec: str) -> None:
    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for name, partial, full, gt in pending(samples(which), spec, finished, lambda t: (which, t[0])):
            rec = {"set": which, **run_pair(name, partial, full, gt)}
            print(json.dumps(rec), file=f, flush=True)
            print(which, name, round(rec["sharp"], 3), round(rec["sharp_refined"], 3), f"{rec['seconds']:.0f} s", flush=True)


def summary() -> dict:
    from experiments.proposals import rule_iou

    chosen = json.loads((OUT / "proposals.json").read_text())["chosen"]["rule"]
    base = {(r["set"], r["name"]): r for r in map(json.loads, PROPOSAL_LINES.open())}
    rows = [json.loads(line) for line in LINES.open()]
    out = {"command": "python experiments/proposals_sharp.py run --set validation && ... summary",
           "sharp": SHARP, "n_rerank": N_RERANK, "compared_with": chosen, "bar": BAR, "sets": {}}
    for s in SETS:
        rs = [r for r in rows if r["set"] == s]
        if rs:
            out["sets"][s] = {"n": len(rs), **{k: float(np.mean([r[k] for r in rs])) for k in RULES},
                              chosen: float(np.mean([rule_iou(base[(s, r["name"])], chosen) for r in rs])),
                              "oracle_top": float(np.mean([max(c["iou"] for c in r["candidates"]) for r in rs])),
                              "median_seconds": float(np.median([r["seconds"] for r in rs]))}
    v = out["sets"].get("validation")
    if v and v["n"] >= 32:
        best = max(RULES, key=lambda k: v[k])
        out["chosen"] = {"rule": best, "passes": v[best] >= v[chosen] + BAR}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS,
                                      allowed=validation_gate(SUMMARY, "chosen", "passes")))
