"""An acceptance test for the dual refinement by how far it moved the mask (issue 13, item 4: "an
acceptance test that is not a coin toss").

    python experiments/dual_acceptance.py run --set validation [--shard i/n]   # resumable
    python experiments/dual_acceptance.py run --set cuts [--shard i/n]         # only after validation chose
    python experiments/dual_acceptance.py summary                             # -> reports/eval/nested/dual_acceptance.json

The cost safeguard (keep the network's mask unless the refined binary mask costs less) keeps the
network's mask in few shapes: its masks cost more than almost any refined mask. On CUTS the refinement
loses mostly where it moves a good mask far. This rule uses no cost and no ground truth: keep the
refined mask only if its area-weighted IoU with the network's mask is at least ``tau``; otherwise keep
the network's. ``tau`` is chosen on the 32 nested validation pairs (engine cuts of the null shapes,
nested fold-0 checkpoint) among ``TAUS`` (``tau`` > 1: never refine), by mean IoU; CUTS (120 shapes,
each fold's nested checkpoint, as README's nested table) only reports it. The rule for a CUTS run,
written before any run: the chosen ``tau`` must beat both the plain refinement and the network on
validation by at least ``MIN_GAIN``. Per pair: ``dual_acceptance_per_pair.jsonl``.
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
LINES = OUT / "dual_acceptance_per_pair.jsonl"
SUMMARY = OUT / "dual_acceptance.json"
TAUS = (0.0, 0.5, 0.6, 0.7, 0.8, 0.9, 1.01)
MIN_GAIN = 0.01


def run(which: str, spec: str) -> None:
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou

    finished = done(LINES, "set", "name")
    cfg = PipelineConfig(second_opinion="off", refine="dual", mask_rule="threshold", union=False)
    pairs = samples("clean" if which == "validation" else which)
    with LINES.open("a") as f:
        for name, _, ckpt, partial, full, gt in pending(pairs, spec, finished, lambda t: (which, t[0])):
            init = initializer(ckpt)
            mass = lumped_mass(full.V, full.F)
            t0 = time.perf_counter()
            r = localize_pair(partial, full, cfg, initializer=init)
            row = {"set": which, "name": name, "checkpoint": str(Path(ckpt).relative_to(REPO)),
                   "network_iou": iou(r.start, gt, mass), "dual_iou": iou(r.mask, gt, mass),
                   "agreement": iou(r.mask, r.start, mass), "all_ones_iou": iou(np.ones_like(gt), gt, mass),
                   "seconds": time.perf_counter() - t0}
            print(json.dumps(row), file=f, flush=True)
            print(which, name, round(row["network_iou"], 3), round(row["dual_iou"], 3), round(row["agreement"], 3),
                  flush=True)


def accepted(rows: list, tau: float) -> float:
    return float(np.mean([r["dual_iou"] if r["agreement"] >= tau else r["network_iou"] for r in rows]))


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    out = {"command": "python experiments/dual_acceptance.py run --set validation|cuts && ... summary",
           "taus": list(TAUS), "sets": {}}
    for which in ("validation", "cuts"):
        rs = [r for r in rows if r["set"] == which]
        if not rs:
            continue
        out["sets"][which] = {"n": len(rs), "network_iou": float(np.mean([r["network_iou"] for r in rs])),
                              "dual_iou": float(np.mean([r["dual_iou"] for r in rs])),
                              "all_ones_iou": float(np.mean([r["all_ones_iou"] for r in rs])),
                              "median_agreement": float(np.median([r["agreement"] for r in rs])),
                              "by_tau": {str(t): accepted(rs, t) for t in TAUS},
                              "refined_kept": {str(t): int(sum(r["agreement"] >= t for r in rs)) for t in TAUS}}
    val = out["sets"]["validation"]
    tau = max(TAUS, key=lambda t: (val["by_tau"][str(t)], -t))
    out["chosen_tau"] = tau
    out["rule"] = (f"tau chosen on validation by mean IoU; a CUTS run only if it beats both the plain refinement "
                   f"and the network there by {MIN_GAIN}")
    out["cuts_run_warranted"] = bool(val["by_tau"][str(tau)] >= max(val["dual_iou"], val["network_iou"]) + MIN_GAIN)
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


def allowed(which: str):
    if which == "cuts" and not json.loads(SUMMARY.read_text()).get("cuts_run_warranted"):
        return "the validation rule did not warrant a CUTS run"
    return None


def main(argv=None) -> int:
    return run_summary_main(__doc__, run, summary, argv, sets=("validation", "cuts"), allowed=allowed)


if __name__ == "__main__":
    raise SystemExit(main())
