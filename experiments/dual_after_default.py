"""The dual refinement started from the default pipeline's region (issues 12 and 13).

    python experiments/dual_after_default.py run --set procedural|noisy|clean [--shard i/n]   # resumable
    python experiments/dual_after_default.py summary      # -> reports/eval/nested/dual_after_default.json

``dual_from_truth.py``: from the true region the dual refinement keeps 0.84 on noisy engine pairs
(scans 0.825), while from the network's threshold mask it collapses scans; the start decides. The
default pipeline's region (expected-IoU mask ∪ ZoomOut) is larger and better than the threshold mask
out of distribution. Two variants, fixed before any run: the dual refinement from that region
(``then_dual``), and its union with that region (``then_dual_union``). The rule, written before any
run: a variant replaces the default pipeline if it is at least 0.02 above it on ``procedural`` and on
``noisy`` and at most 0.005 below on ``clean`` (:mod:`experiments.pair_sets`). Per pair:
``dual_after_default_per_pair.jsonl``.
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
LINES = OUT / "dual_after_default_per_pair.jsonl"
SUMMARY = OUT / "dual_after_default.json"
SETS = ("procedural", "noisy", "clean")
GAIN, LOSS = 0.02, 0.005
KEYS = ("default", "then_dual", "then_dual_union", "all_ones")


def run(which: str, spec: str) -> None:
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou

    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for name, kind, ckpt, partial, full, gt in pending(samples(which), spec, finished, lambda t: (which, t[0])):
            init = initializer(ckpt)
            mass = lumped_mass(full.V, full.F)
            t0 = time.perf_counter()
            d = localize_pair(partial, full, PipelineConfig(second_opinion="off"), initializer=init)
            r = localize_pair(partial, full, PipelineConfig(init="given", refine="dual", union=False), init_mask=d.mask)
            row = {"set": which, "name": name, "kind": kind, "default": iou(d.mask, gt, mass),
                   "then_dual": iou(r.mask, gt, mass), "then_dual_union": iou(r.mask | d.mask, gt, mass),
                   "all_ones": iou(np.ones_like(gt), gt, mass), "seconds": time.perf_counter() - t0}
            print(json.dumps(row), file=f, flush=True)
            print(which, name, {k: round(row[k], 3) for k in KEYS}, flush=True)


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    out = {"command": "python experiments/dual_after_default.py run --set procedural|noisy|clean && ... summary",
           "sets": {}}
    for which in SETS:
        rs = [r for r in rows if r["set"] == which]
        if rs:
            kinds = sorted({r["kind"] for r in rs})
            out["sets"][which] = {"n": len(rs), **{k: float(np.mean([r[k] for r in rs])) for k in KEYS},
                                  "per_kind": {kd: {k: float(np.mean([r[k] for r in rs if r["kind"] == kd])) for k in KEYS}
                                               for kd in kinds}}
    s = out["sets"]
    passed = [v for v in ("then_dual", "then_dual_union") if set(s) == set(SETS)
              and s["procedural"][v] - s["procedural"]["default"] >= GAIN and s["noisy"][v] - s["noisy"]["default"] >= GAIN
              and s["clean"][v] - s["clean"]["default"] >= -LOSS]
    out["rule"] = f"a variant replaces the default if +{GAIN} on procedural and noisy and >= -{LOSS} on clean"
    out["passed"] = passed
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


def main(argv=None) -> int:
    return run_summary_main(__doc__, run, summary, argv, sets=SETS)


if __name__ == "__main__":
    raise SystemExit(main())
