"""Region proposals ranked by the dual-spectra cost, as the axiomatic search (issue 13, item 3).

    python experiments/proposals.py run --set validation [--shard i/n]   # resumable
    python experiments/proposals.py summary    # -> reports/eval/multistart/proposals.json
    python experiments/proposals.py run --set cuts --shard i/n           # only after validation chose

The paper's multi-start optimises 41 soft geodesic balls to convergence and then chooses (25 s a
shape; CUTS 0.597, nested validation 0.644 with SHOT). Recorded starts showed that the choice fails
more than the starts, and that the binary-mask cost of the true region is often below the chosen
one's. This scores ~200 *binary* candidate regions of the partial's area
(:func:`mmpartial.proposals.proposals`: spectral half-spaces in the commute-time embedding and
geodesic balls) by that cost, without optimising them, and refines only the cheapest ``K``.

Per pair: every candidate's cost and IoU (IoU for evaluation only), and for the 8 cheapest the
refined result (final cost, refined binary-mask cost, IoU). Rules, fixed before any refined number
(the candidate costs and IoUs of validation had been looked at once, in a diagnostic run of the same
candidates):

* ``proposal``: the cheapest candidate, not refined;
* ``refined_cost@K``: the K cheapest refined, the lowest final optimisation cost;
* ``refined_mask_cost@K``: the K cheapest refined, the lowest binary-mask cost among the K candidates
  and their K refined masks (refinement is kept only where it lowers that cost);

K in (1, 3, 5, 8). The rule is chosen on ``validation`` (the 32 nested validation pairs: engine plane
cuts of the SHREC'16 null shapes, no CUTS partial) and is run on ``cuts`` only if it reaches 0.70
there and at least the full search's SHOT + 0.03 (0.674) on the same pairs.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.records import done, pending, run_summary_main, validation_gate  # noqa: E402

SETS = ("validation", "cuts")
OUT = REPO / "reports" / "eval" / "multistart"
LINES = OUT / "proposals_per_pair.jsonl"
SUMMARY = OUT / "proposals.json"
N_REFINED = 8
KS = (1, 3, 5, 8)
VALIDATION_BAR = 0.70
SHOT_VALIDATION = 0.644  # the full search with SHOT on the same 32 pairs (selection.json)


def samples(which):
    from experiments.multistart_selection import samples as ms_samples

    yield from ms_samples(which)


def run_pair(name, partial, full, gt, mode="dual") -> dict:
    from mmpartial.align import RefineConfig, Refiner
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import normalize_pair
    from mmpartial.proposals import proposals, refine_proposal
    from mmpartial.scores import iou, trivial_baselines

    mass = lumped_mass(full.V, full.F)
    p_n, f_n, _ = normalize_pair(partial, full)
    t0 = time.perf_counter()
    r = Refiner(p_n, f_n, RefineConfig(mode=mode))
    props = proposals(r)
    t_prop = time.perf_counter() - t0

    def to_full(work_mask):
        return r.work.values_to_full(work_mask.astype(np.float64)) >= 0.5

    cands = [{"c": p.name, "cost": p.cost, "iou": iou(to_full(p.work_mask), gt, mass)} for p in props]
    refined = []
    for p, c in zip(props[:N_REFINED], cands):
        t1 = time.perf_counter()
        res = refine_proposal(r, p.work_mask)
        mask, _ = r.to_mask(res.x)
        refined.append({"c": p.name, "proposal_cost": p.cost, "proposal_iou": c["iou"], "cost": res.cost,
                        "mask_cost": r.mask_cost(mask), "iou": iou(mask, gt, mass), "n_iter": res.n_iter,
                        "seconds": time.perf_counter() - t1})
    base = trivial_baselines(gt, mass=mass, F=full.F, V=full.V)
    return {"name": name, "mode": mode, "all_ones": base["all_ones_iou"], "random_region": base["random_region_iou"],
            "gt_mask_cost": r.mask_cost(gt), "proposal_seconds": t_prop, "seconds": time.perf_counter() - t0,
            "candidates": cands, "refined": refined}


def run(which: str, spec: str) -> None:
    LINES.parent.mkdir(parents=True, exist_ok=True)
    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for name, partial, full, gt in pending(samples(which), spec, finished, lambda t: (which, t[0])):
            rec = {"set": which, **run_pair(name, partial, full, gt)}
            print(json.dumps(rec), file=f, flush=True)
            best = max(x["iou"] for x in rec["refined"])
            print(f"{which} {name}: proposal {rec['candidates'][0]['iou']:.3f}, best refined {best:.3f}, "
                  f"{rec['seconds']:.0f} s", flush=True)


def rule_iou(rec: dict, rule: str) -> float:
    """The IoU of ``rule``'s choice on one pair record (see the module docstring)."""
    if rule == "proposal":
        return rec["candidates"][0]["iou"]
    name, k = rule.split("@")
    top = rec["refined"][: int(k)]
    if name == "refined_cost":
        return min(top, key=lambda x: x["cost"])["iou"]
    if name == "refined_mask_cost":
        options = [(x["proposal_cost"], x["proposal_iou"]) for x in top] + [(x["mask_cost"], x["iou"]) for x in top]
        return min(options)[1]
    if name == "oracle_candidates":
        return max(x["iou"] for x in rec["candidates"])
    if name == "oracle_refined":
        return max(x["iou"] for x in top)
    raise ValueError(rule)


RULES = ["proposal"] + [f"{r}@{k}" for r in ("refined_cost", "refined_mask_cost") for k in KS]
BOUNDS = ["oracle_candidates@0", "oracle_refined@8"]


def summarise(rows: list) -> dict:
    out = {"n": len(rows), "all_ones": float(np.mean([r["all_ones"] for r in rows])),
           "random_region": float(np.mean([r["random_region"] for r in rows])),
           "median_seconds": {f"refine {k}": float(np.median([r["proposal_seconds"] + sum(x["seconds"] for x in
                                                              r["refined"][:k]) for r in rows])) for k in KS}}
    out["median_seconds"]["proposals only"] = float(np.median([r["proposal_seconds"] for r in rows]))
    out["rules"] = {rule: float(np.mean([rule_iou(r, rule) for r in rows])) for rule in RULES}
    out["bounds"] = {rule.split("@")[0]: float(np.mean([rule_iou(r, rule) for r in rows])) for rule in BOUNDS}
    return out


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    out = {"command": "python experiments/proposals.py run --set validation && python experiments/proposals.py "
                      "run --set cuts && python experiments/proposals.py summary",
           "validation_bar": {"iou": VALIDATION_BAR, "over_shot": SHOT_VALIDATION + 0.03}, "sets": {}}
    for s in SETS:
        sel = [r for r in rows if r["set"] == s and r["mode"] == "dual"]
        if sel:
            out["sets"][s] = summarise(sel)
    val = out["sets"].get("validation")
    if val and val["n"] >= 32:
        best = max(RULES, key=lambda k: val["rules"][k])
        out["chosen"] = {"rule": best, "validation_iou": val["rules"][best],
                         "passes": val["rules"][best] >= max(VALIDATION_BAR, SHOT_VALIDATION + 0.03)}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS,
                                      allowed=validation_gate(SUMMARY, "chosen", "passes")))
