"""Region proposals re-ranked by a rigid fit of the partial onto each candidate region (issue 13, item 3:
the axiomatic multi-start at 0.70 on CUTS).

    python experiments/proposals_fit.py run --set validation|poses [--shard i/n]   # resumable
    python experiments/proposals_fit.py summary   # -> reports/eval/multistart/proposals_fit.json

Why. The 10 cheapest proposals by the dual-spectra cost hold a region of IoU 0.80 on average
(validation and fresh TOSCA pose cuts; ``proposals_metric_per_pair.jsonl``), the cheapest one 0.68:
among a few intrinsically similar regions the spectra cannot choose, and neither could two further
intrinsic invariants (distance signatures, ``proposals_metric.json``; boundary loops and length,
``proposals_boundary.json``). Extrinsic shape can: the rear half of a quadruped has the spectrum of
its front half but not its geometry. A rigid fit sees that, and rotations keep handedness, so it
also tells mirror images apart; articulation (the partial in another pose) blurs it, which is why it
is a second opinion inside the cost's shortlist, not a replacement for the cost.

Fit (:func:`region_fit`): 300 partial points (working mesh, with vertex normals) onto the candidate
region's vertices on the working full shape, from 24 starts (the principal frames of both point
sets aligned, under the 24 proper signed permutations of the axes; centroids on each other), 15
steps of the view step's trimmed point-to-plane ICP on positions and weighted normals
(``mmpartial.views._icp``, its ``trim`` and ``normal_weight``); score: the view step's trimmed
two-way distance (partial to region plus region to partial) of the best start. Units: the pair
normalised to a unit-area full shape.

Rules (unrefined; fixed before any number of this script was computed): ``cost`` (the cheapest);
``fit@K`` (of the K cheapest by cost, the one of smallest fit score) and ``rank@K`` (of the K
cheapest, the smallest sum of cost rank and fit rank), K in (5, 10, 20). Bar, as for the two
studies before: a rule goes on to a refined stage, and then to CUTS, only if it beats ``cost`` by at
least +0.03 over the 64 pairs together and is not below ``cost`` on either set. If several pass, the
best over the 64. Sets: those of ``proposals_metric.py`` (the 32 nested validation cuts; 32 fresh
TOSCA pose cuts, seed 2600).
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.proposals_metric import SETS, ranked_proposals, samples  # noqa: E402
from experiments.records import done, pending, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "multistart"
LINES = OUT / "proposals_fit_per_pair.jsonl"
SUMMARY = OUT / "proposals_fit.json"
KS = (5, 10, 20)
N_POINTS = 300
STEPS = 15
BAR = 0.03


def region_fit(P: np.ndarray, NP: np.ndarray, Q: np.ndarray, NQ: np.ndarray, w: float, trim: float) -> float:
    """The fit score of partial points ``P`` (k, 3) with normals ``NP`` onto region points ``Q`` (m, 3)
    with normals ``NQ`` (module docstring; since moved to :func:`mmpartial.region_fit.fit_score`, the same
    computation); ``w`` the normal weight, ``trim`` the kept share."""
    from mmpartial.region_fit import fit_score

    return fit_score(P, NP, Q, NQ, w, trim, STEPS)


def run_pair(name, partial, full, gt) -> dict:
    from mmpartial.operators import vertex_normals
    from mmpartial.scores import iou, trivial_baselines
    from mmpartial.views import ViewConfig

    r, props, mass, t_prop = ranked_proposals(partial, full)
    vc = ViewConfig()
    rng = np.random.default_rng(0)
    pw, wm = r.partial_work, r.work.mesh
    ip = rng.choice(pw.n_vertices, min(N_POINTS, pw.n_vertices), replace=False)
    P, NP = pw.V[ip], vertex_normals(pw.V, pw.F)[ip]
    Nw = vertex_normals(wm.V, wm.F)

    def fit(work_mask):
        idx = np.flatnonzero(work_mask)
        idx = idx[rng.choice(idx.size, min(N_POINTS, idx.size), replace=False)]
        return region_fit(P, NP, wm.V[idx], Nw[idx], vc.normal_weight, vc.trim)

    t1 = time.perf_counter()
    cands = []
    for j, p in enumerate(props):
        full_mask = r.work.values_to_full(p.work_mask.astype(np.float64)) >= 0.5
        c = {"c": p.name, "cost": p.cost, "iou": iou(full_mask, gt, mass)}
        if j < max(KS):
            c["fit"] = fit(p.work_mask)
        cands.append(c)
    base = trivial_baselines(gt, mass=mass, F=full.F, V=full.V)
    return {"name": name, "all_ones": base["all_ones_iou"], "random_region": base["random_region_iou"],
            "truth_fit": fit(r.work.mask_to_work(gt)), "proposal_seconds": t_prop,
            "fit_seconds": time.perf_counter() - t1, "candidates": cands}


def run(which: str, spec: str) -> None:
    LINES.parent.mkdir(parents=True, exist_ok=True)
    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for name, partial, full, gt in pending(samples(which), spec, finished, lambda t: (which, t[0])):
            rec = {"set": which, **run_pair(name, partial, full, gt)}
            print(json.dumps(rec), file=f, flush=True)
            print(f"{which} {name}: cost pick {rule_iou(rec, 'cost'):.3f}, fit@10 {rule_iou(rec, 'fit@10'):.3f}, "
                  f"best@10 {max(x['iou'] for x in rec['candidates'][:10]):.3f}, {rec['fit_seconds']:.1f} s", flush=True)


def rule_iou(rec: dict, rule: str) -> float:
    """The IoU of ``rule``'s unrefined choice on one pair record (module docstring)."""
    c = rec["candidates"]  # cheapest first
    if rule == "cost":
        return c[0]["iou"]
    kind, k = rule.split("@")
    top = c[: int(k)]
    if kind == "oracle":
        return max(x["iou"] for x in top)
    if kind == "fit":
        return min(top, key=lambda x: x["fit"])["iou"]
    if kind == "rank":
        rf = np.argsort(np.argsort([x["fit"] for x in top]))
        return top[int(np.argmin(np.arange(len(top)) + rf))]["iou"]
    raise ValueError(rule)


RULES = ["cost"] + [f"{kind}@{k}" for kind in ("fit", "rank") for k in KS]


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    out = {"command": "python experiments/proposals_fit.py run --set validation && python "
                      "experiments/proposals_fit.py run --set poses && python experiments/proposals_fit.py summary",
           "bar": BAR, "sets": {}}
    for s in SETS:
        sel = [r for r in rows if r["set"] == s]
        if sel:
            out["sets"][s] = {
                "n": len(sel), "all_ones": float(np.mean([r["all_ones"] for r in sel])),
                "random_region": float(np.mean([r["random_region"] for r in sel])),
                "oracle": {f"@{k}": float(np.mean([rule_iou(r, f"oracle@{k}") for r in sel])) for k in KS},
                "rules": {k: float(np.mean([rule_iou(r, k) for r in sel])) for k in RULES},
                "truth_fits_better_than_cost_pick": int(sum(r["truth_fit"] < r["candidates"][0]["fit"] for r in sel)),
                "median_fit_seconds": float(np.median([r["fit_seconds"] for r in sel]))}
    out["all"] = {k: float(np.mean([rule_iou(r, k) for r in rows])) for k in RULES}
    if all(s in out["sets"] and out["sets"][s]["n"] >= 32 for s in SETS):
        ok = [k for k in RULES[1:] if out["all"][k] >= out["all"]["cost"] + BAR
              and all(out["sets"][s]["rules"][k] >= out["sets"][s]["rules"]["cost"] for s in SETS)]
        best = max(ok, key=lambda k: out["all"][k]) if ok else max(RULES[1:], key=lambda k: out["all"][k])
        out["verdict"] = {"best_rule": best, "iou": out["all"][best], "passes": bool(ok)}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS))
