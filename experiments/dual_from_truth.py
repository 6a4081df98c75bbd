"""Where does the dual refinement take the *true* region, per partiality kind? (issue 13; issue 12: scans)

    python experiments/dual_from_truth.py run [--shard i/n]     # resumable
    python experiments/dual_from_truth.py summary              # -> reports/eval/nested/dual_from_truth.json

From the network's masks the refinement lowers scans from 0.36 to 0.25, and their regions shrink
and move (``area_weight.py``, ``dual_area_cut.py``). Started from the true region it keeps 0.90 on
noise-free cuts (``spectral_calibration.py``). This starts it from the truth on the noisy pairs of
``experiments/pair_sets.py`` (all kinds, with noise, as the out-of-distribution sets): if scans keep
their truth, the scan failure is the starting point (the basin the network's mask lies in); if they
leave it, the cost's minimum for a single-view scan is not at its true place. Nothing is chosen
here. Per pair: ``dual_from_truth_per_pair.jsonl``.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.pair_sets import samples  # noqa: E402
from experiments.records import done, pending, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "dual_from_truth_per_pair.jsonl"
SUMMARY = OUT / "dual_from_truth.json"


def run(spec: str) -> None:
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou

    finished = done(LINES, "name")
    cfg = PipelineConfig(init="given", refine="dual", union=False)
    with LINES.open("a") as f:
        for name, kind, _, partial, full, gt in pending(samples("noisy"), spec, finished, lambda t: (t[0],)):
            mass = lumped_mass(full.V, full.F)
            t0 = time.perf_counter()
            r = localize_pair(partial, full, cfg, init_mask=gt, gt_mask=gt)
            row = {"name": name, "kind": kind, "iou": iou(r.mask, gt, mass),
                   "area_over_truth": float(mass[r.mask].sum() / mass[gt].sum()),
                   "truth_mask_cost": r.refined.gt_mask_cost, "refined_mask_cost": r.refined.mask_cost,
                   "seconds": time.perf_counter() - t0}
            print(json.dumps(row), file=f, flush=True)
            print(name, kind, round(row["iou"], 3), round(row["area_over_truth"], 2), flush=True)


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    kinds = sorted({r["kind"] for r in rows})
    out = {"command": "python experiments/dual_from_truth.py run && python experiments/dual_from_truth.py summary",
           "pairs": "experiments/pair_sets.py noisy", "n": len(rows), "iou": float(np.mean([r["iou"] for r in rows])),
           "per_kind": {k: {"n": sum(r["kind"] == k for r in rows),
                            "iou": float(np.mean([r["iou"] for r in rows if r["kind"] == k])),
                            "median_area_over_truth": float(np.median([r["area_over_truth"] for r in rows if r["kind"] == k])),
                            "refined_cheaper_than_truth": int(sum(r["refined_mask_cost"] < r["truth_mask_cost"]
                                                                  for r in rows if r["kind"] == k))}
                         for k in kinds}}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


def main(argv=None) -> int:
    return run_summary_main(__doc__, run, summary, argv)


if __name__ == "__main__":
    raise SystemExit(main())
