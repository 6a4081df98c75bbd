"""The rigid fit's image as one more candidate of the axiomatic search (issue 13: the search, not the cost)

    python experiments/rigid_candidate.py run --set procedural4|real2 [--shard i/n]   # resumable
    python experiments/rigid_candidate.py summary    # -> reports/eval/nested/rigid_candidate.json

The shipped axiomatic path (``mmpartial localize --init multistart``) places a pair by the rigid fit's
image only where the fit is tight; elsewhere the region proposals' search chooses among spectral
half-spaces and geodesic balls by the dual-spectra cost, and on CUTS the true region is often
cheaper than its choice. The loose rigid fit's image is a candidate of another kind (extrinsic, it
keeps handedness). Here it is refined like a proposal and enters the final choice by the same rule
(the lowest final cost); no network anywhere, so the TOSCA validation poses are as unbiased as the
procedural subjects.

Pairs: the 84 fresh validation pairs of ``experiments/articulated_tied.py`` (seed 1600: ``procedural4``,
6 new procedural subjects; ``real2``, TOSCA poses, partial and full in different poses). Per pair: the
shipped axiomatic path (``shipped``), the proposals' choice and its cost, the rigid image refined and
its cost, the unrefined rigid image and the trivial baselines.

Rule, written before the run (it decides whether a later session builds this into
:func:`mmpartial.proposals.proposal_search`; nothing changes here): worth building if the candidate
rule beats the shipped path by >= 0.02 over the 84 pairs and loses on neither set by more than 0.01.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "reports" / "generalisation"))

from experiments.records import done, pending, run_summary_main, write_summary  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "rigid_candidate_per_pair.jsonl"
SUMMARY = OUT / "rigid_candidate.json"
SETS = ("procedural4", "real2")


def record(which: str, s) -> dict:
    from mmpartial.align import Refiner, RefineConfig
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import normalize_pair
    from mmpartial.proposals import proposal_search, refine_proposal
    from mmpartial.scores import iou
    from mmpartial.views import ViewConfig, fit_region, match_view, single_view, view_region, working_copies

    t0 = time.perf_counter()
    vc = ViewConfig()
    mass = lumped_mass(s.full.V, s.full.F)
    p_n, f_n, _ = normalize_pair(s.partial, s.full)
    p_w, f_w = working_copies(p_n, f_n, vc)
    share, camera = single_view(p_w.V, p_w.F, vc)
    fit = match_view(p_w.V, p_w.F, f_w.V, f_w.F, vc, camera=(share, camera))
    rigid = fit_region(p_n.V, p_n.F, f_n, fit, vc)
    refiner = Refiner(p_n, f_n, RefineConfig())
    search = proposal_search(refiner)
    res = refine_proposal(refiner, refiner.work.mask_to_work(rigid))
    refined, _ = refiner.to_mask(res.x)
    tight = fit.score <= vc.gate(f_n.n_vertices)
    single = share >= vc.detect_fraction
    if tight:
        shipped = rigid
    elif single:
        shipped = fit.region if f_w is f_n else view_region(f_n.V, f_n.F, fit.camera)
    else:
        shipped = search.mask
    return {"set": which, "name": s.name, "kind": s.meta["kind"], "score": fit.score, "share": share,
            "placed": "rigid" if tight else "view" if single else None,
            "shipped": iou(shipped, s.gt_full, mass), "proposals": iou(search.mask, s.gt_full, mass),
            "proposals_cost": search.cost, "rigid": iou(rigid, s.gt_full, mass),
            "rigid_refined": iou(refined, s.gt_full, mass), "rigid_refined_cost": res.cost,
            "all_ones": iou(np.ones_like(s.gt_full), s.gt_full, mass), "seconds": time.perf_counter() - t0}


def run(which: str, spec: str) -> None:
    from experiments.articulated_tied import fresh_pairs

    items = list(fresh_pairs(which))
    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for s in pending(items, spec, finished, lambda s: (which, s.name)):
            row = record(which, s)
            print(json.dumps(row), file=f, flush=True)
            print(which, s.name, {k: round(row[k], 3) for k in ("shipped", "proposals", "rigid", "rigid_refined")},
                  flush=True)


def candidate(r: dict) -> float:
    """The shipped path with the refined rigid image among the search's candidates (lowest final cost)."""
    if r["placed"] is not None:
        return r["shipped"]
    return r["rigid_refined"] if r["rigid_refined_cost"] < r["proposals_cost"] else r["proposals"]


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]

    def block(rs):
        return {"n": len(rs), "candidate": float(np.mean([candidate(r) for r in rs])),
                **{k: float(np.mean([r[k] for r in rs])) for k in ("shipped", "proposals", "rigid", "rigid_refined",
                                                                    "all_ones")},
                "rigid_chosen": sum(r["placed"] is None and r["rigid_refined_cost"] < r["proposals_cost"] for r in rs),
                "placed": sum(r["placed"] is not None for r in rs)}

    per_set = {s: block([r for r in rows if r["set"] == s]) for s in SETS}
    out = {"command": "python experiments/rigid_candidate.py run --set procedural4|real2; ... summary",
           "all": block(rows), "per_set": per_set,
           "per_kind": {k: block([r for r in rows if r["kind"] == k]) for k in ("cut", "holes", "scan", "mixed")}}
    a = out["all"]
    rule = {"+0.02 over the shipped path": a["candidate"] >= a["shipped"] + 0.02,
            **{f"{s} >= shipped - 0.01": per_set[s]["candidate"] >= per_set[s]["shipped"] - 0.01 for s in SETS}}
    return write_summary(out, rule, rows, SUMMARY)


if __name__ == "__main__":
    sys.exit(run_summary_main(__doc__, run, summary, sets=SETS))
