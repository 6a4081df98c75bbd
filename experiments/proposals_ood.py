"""The region-proposal search out of distribution, alone and beside the network (issues 12 and 13).

    python experiments/proposals_ood.py run --set procedural|noisy|clean [--shard i/n]   # resumable
    python experiments/proposals_ood.py summary      # -> reports/eval/nested/proposals_ood.json

``experiments/proposals.py`` chose the proposal search (binary candidate regions ranked by their
dual-spectra cost, the cheapest 8 refined) over the paper's multi-start on the nested validation
cuts. Here it meets the engine's partial shapes of every kind (:mod:`experiments.pair_sets`: the
procedural subjects, the noisy pairs of all subjects, the clean nested cuts). Variants, fixed before
any run:

* ``default``: the default pipeline (expected-IoU network mask ∪ ZoomOut);
* ``proposals``: ``--init multistart`` (now the proposal search), no network;
* ``cheaper``: of those two regions the one of lower binary-mask cost (``Refiner.mask_cost``; no
  ground truth);
* ``union``: both regions.

The rule, written before any run (the one of ``dual_after_default.py``): a variant replaces the
default pipeline if it is at least 0.02 above it on ``procedural`` and on ``noisy`` and at most 0.005
below on ``clean``. Per pair: ``proposals_ood_per_pair.jsonl``.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.pair_sets import initializer, samples  # noqa: E402
from experiments.records import done, pending, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "proposals_ood_per_pair.jsonl"
SUMMARY = OUT / "proposals_ood.json"
SETS = ("procedural", "noisy", "clean")
GAIN, LOSS = 0.02, 0.005
VARIANTS = ("proposals", "cheaper", "union")
KEYS = ("default", *VARIANTS, "all_ones", "random_region")


def run(which: str, spec: str) -> None:
    from mmpartial.align import RefineConfig, Refiner
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair, normalize_pair
    from mmpartial.scores import iou, trivial_baselines

    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for name, kind, ckpt, partial, full, gt in pending(samples(which), spec, finished, lambda t: (which, t[0])):
            mass = lumped_mass(full.V, full.F)
            t0 = time.perf_counter()
            d = localize_pair(partial, full, PipelineConfig(second_opinion="off"), initializer=initializer(ckpt))
            t1 = time.perf_counter()
            p = localize_pair(partial, full, PipelineConfig(init="multistart", refine="dual", union=False))
            t2 = time.perf_counter()
            r = Refiner(*normalize_pair(partial, full)[:2], RefineConfig())
            cost = {"default": r.mask_cost(d.mask), "proposals": r.mask_cost(p.mask)}
            cheaper = d.mask if cost["default"] <= cost["proposals"] else p.mask
            base = trivial_baselines(gt, mass=mass, F=full.F, V=full.V)
            row = {"set": which, "name": name, "kind": kind, "default": iou(d.mask, gt, mass),
                   "proposals": iou(p.mask, gt, mass), "cheaper": iou(cheaper, gt, mass),
                   "union": iou(d.mask | p.mask, gt, mass), "all_ones": base["all_ones_iou"],
                   "random_region": base["random_region_iou"], "mask_cost": cost,
                   "seconds": {"default": t1 - t0, "proposals": t2 - t1}}
            print(json.dumps(row), file=f, flush=True)
            print(which, name, kind, {k: round(row[k], 3) for k in KEYS}, flush=True)


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    out = {"command": "python experiments/proposals_ood.py run --set procedural|noisy|clean && ... summary",
           "sets": {}}
    for which in SETS:
        rs = [r for r in rows if r["set"] == which]
        if rs:
            kinds = sorted({r["kind"] for r in rs})
            out["sets"][which] = {
                "n": len(rs), **{k: float(np.mean([r[k] for r in rs])) for k in KEYS},
                "median_seconds": {k: float(np.median([r["seconds"][k] for r in rs])) for k in ("default", "proposals")},
                "per_kind": {kd: {"n": sum(r["kind"] == kd for r in rs),
                                  **{k: float(np.mean([r[k] for r in rs if r["kind"] == kd])) for k in KEYS}}
                             for kd in kinds}}
    s = out["sets"]
    out["rule"] = f"a variant replaces the default if +{GAIN} on procedural and noisy and >= -{LOSS} on clean"
    out["passed"] = [v for v in VARIANTS if set(s) == set(SETS)
                     and s["procedural"][v] - s["procedural"]["default"] >= GAIN
                     and s["noisy"][v] - s["noisy"]["default"] >= GAIN and s["clean"][v] - s["clean"]["default"] >= -LOSS]
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


def main(argv=None) -> int:
    return run_summary_main(__doc__, run, summary, argv, sets=SETS)


if __name__ == "__main__":
    raise SystemExit(main())
