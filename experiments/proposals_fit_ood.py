"""The axiomatic search with the rigid-fit choice (session 15) beside the network, out of distribution
(issues 12 and 13): does it now earn a place in the default pipeline?

    python experiments/proposals_fit_ood.py run --set procedural|noisy|clean [--shard i/n]   # resumable
    python experiments/proposals_fit_ood.py summary      # -> reports/eval/nested/proposals_fit_ood.json

Session 10 measured the proposal search beside the pipeline of its time (``proposals_ood.py``: no
variant met the rule). Since then the pipeline has the gated rigid view step and the search chooses
among its proposals by a rigid fit (``RefineConfig.proposal_select: fit-refined``, chosen on other
validation pairs, ``proposals_fit_refine.py``). Variants, on the same training-side pair sets
(:mod:`experiments.pair_sets`, the shipped model; ``noisy`` without its repeats of ``procedural``
pairs, as session 13 asked):

* ``default``: the default pipeline (view step; else the expected-IoU network mask ∪ ZoomOut);
* ``proposals``: ``--init multistart`` (view step; else the proposal search), no network;
* ``cheaper``: of those two regions the one of lower binary-mask cost (``Refiner.mask_cost``);
* ``union``: both regions.

A pair the view step places has the same region in every variant (the second run is skipped).

The rule, written before any run (session 10's): a variant replaces the default pipeline if it is
at least 0.02 above it on ``procedural`` and on ``noisy`` and at most 0.005 below on ``clean``.
Per pair: ``proposals_fit_ood_per_pair.jsonl``.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.pair_sets import distinct_samples, initializer  # noqa: E402
from experiments.proposals_ood import GAIN, KEYS, LOSS, OUT, SETS, VARIANTS  # noqa: E402  (session 10's)
from experiments.records import done, pending, run_summary_main  # noqa: E402

LINES = OUT / "proposals_fit_ood_per_pair.jsonl"
SUMMARY = OUT / "proposals_fit_ood.json"


def default_and_search(partial, full, ckpt) -> tuple:
    """(default, search, seconds): the pipeline before step 7 (network of ``ckpt``) and ``--init multistart``
    (the same :class:`PairResult` where the view step placed the pair), with their wall times."""
    from mmpartial.pipeline import PipelineConfig, localize_pair

    t0 = time.perf_counter()
    d = localize_pair(partial, full, PipelineConfig(second_opinion="off"), initializer=initializer(ckpt))
    t1 = time.perf_counter()
    p = d if d.views_region is not None else localize_pair(
        partial, full, PipelineConfig(init="multistart", refine="dual", union=False))
    return d, p, {"default": t1 - t0, "proposals": time.perf_counter() - t1}


def run(which: str, spec: str) -> None:
    from mmpartial.align import RefineConfig, Refiner
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import normalize_pair
    from mmpartial.scores import iou, trivial_baselines

    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for name, kind, ckpt, partial, full, gt in pending(distinct_samples(which), spec, finished,
                                                           lambda t: (which, t[0])):
            mass = lumped_mass(full.V, full.F)
            d, p, seconds = default_and_search(partial, full, ckpt)
            p_n, f_n, _ = normalize_pair(partial, full)
            r = Refiner(p_n, f_n, RefineConfig())
            cost = {"default": r.mask_cost(d.mask), "proposals": r.mask_cost(p.mask)}
            cheaper = d.mask if cost["default"] <= cost["proposals"] else p.mask
            base = trivial_baselines(gt, mass=mass, F=full.F, V=full.V)
            rec = {"set": which, "name": name, "kind": kind, "placed": d.views_region,
                   "default": iou(d.mask, gt, mass), "proposals": iou(p.mask, gt, mass),
                   "cheaper": iou(cheaper, gt, mass), "union": iou(d.mask | p.mask, gt, mass),
                   "all_ones": base["all_ones_iou"], "random_region": base["random_region_iou"], "cost": cost,
                   "seconds": seconds}
            print(json.dumps(rec), file=f, flush=True)
            print(f"{which} {name} ({kind}, placed {d.views_region}): default {rec['default']:.3f}, proposals "
                  f"{rec['proposals']:.3f}, union {rec['union']:.3f}", flush=True)


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()] if LINES.is_file() else []
    out = {"command": "python experiments/proposals_fit_ood.py run --set procedural|noisy|clean && ... summary",
           "rule": {"gain": GAIN, "loss": LOSS}, "sets": {}}
    for s in SETS:
        rs = [r for r in rows if r["set"] == s]
        if rs:
            out["sets"][s] = {"n": len(rs), "placed_by_view_step": sum(r["placed"] is not None for r in rs),
                              **{k: float(np.mean([r[k] for r in rs])) for k in KEYS},
                              "per_kind": {kind: {"n": sum(r["kind"] == kind for r in rs),
                                                  **{k: float(np.mean([r[k] for r in rs if r["kind"] == kind]))
                                                     for k in KEYS}} for kind in sorted({r["kind"] for r in rs})}}
    if all(s in out["sets"] for s in SETS):
        st = out["sets"]
        verdict = {v: bool(st["procedural"][v] >= st["procedural"]["default"] + GAIN
                           and st["noisy"][v] >= st["noisy"]["default"] + GAIN
                           and st["clean"][v] >= st["clean"]["default"] - LOSS) for v in VARIANTS}
        out["verdict"] = verdict
        out["adopted"] = [v for v in VARIANTS if verdict[v]]
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS))
