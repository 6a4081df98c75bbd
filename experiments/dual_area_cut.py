"""The dual refinement's mask at the partial's area (issue 13, item 4; issue 12: scans).

    python experiments/dual_area_cut.py run --set noisy|clean [--shard i/n]   # resumable
    python experiments/dual_area_cut.py run --set cuts [--shard i/n]          # only if a variant passed
    python experiments/dual_area_cut.py summary                              # -> reports/eval/nested/dual_area_cut.json

``area_weight.py``: refined scan regions shrink to a median 0.74 of the truth's area (cuts grow to
1.23), and a stronger area term does not stop it. The refined potential still *ranks* the vertices;
the mask is its threshold ``u < 0.65``. Two variants take the partial's area instead, a number the
user's pair gives (area(partial) / area(full), the same units): ``area``, the highest-quality
vertices holding that fraction (:func:`mmpartial.graph.area_cut`), and ``grow``, a connected region
of that fraction grown best-first from the best vertex (:func:`mmpartial.graph.grow_by_score`);
quality is ``1 - u``. One refinement per pair serves all three masks.

Sets: ``noisy`` (the 56 noisy pairs of ``refine_mode_noise.py``, shipped model), ``clean`` (the 32
nested validation pairs, nested fold-0 checkpoint); ``cuts`` (120, each fold's nested checkpoint)
only reports. The rule, written before any run: a variant goes to CUTS only if it beats the
threshold mask by at least ``GAIN`` on ``noisy`` and loses at most ``LOSS`` on ``clean``.
Per pair: ``dual_area_cut_per_pair.jsonl``.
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
LINES = OUT / "dual_area_cut_per_pair.jsonl"
SUMMARY = OUT / "dual_area_cut.json"
VARIANTS = ("area", "grow")
GAIN, LOSS = 0.02, 0.005


def run(which: str, spec: str) -> None:
    from mmpartial.graph import area_cut, grow_by_score
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou

    finished = done(LINES, "set", "name")
    cfg = PipelineConfig(second_opinion="off", refine="dual", mask_rule="threshold", union=False)
    with LINES.open("a") as f:
        for name, kind, ckpt, partial, full, gt in pending(samples(which), spec, finished, lambda t: (which, t[0])):
            init = initializer(ckpt)
            mass = lumped_mass(full.V, full.F)
            t0 = time.perf_counter()
            r = localize_pair(partial, full, cfg, initializer=init)
            frac = min(r.area_ratio, 1.0)
            masks = {"threshold": r.mask, "area": area_cut(r.quality, mass, frac),
                     "grow": grow_by_score(full.F, r.quality, mass, frac)}
            row = {"set": which, "name": name, "kind": kind, "network_iou": iou(r.start, gt, mass),
                   **{f"{k}_iou": iou(m, gt, mass) for k, m in masks.items()},
                   "area_ratio": r.area_ratio, "truth_area": float(mass[gt].sum() / mass.sum()),
                   "threshold_area": float(mass[r.mask].sum() / mass.sum()), "seconds": time.perf_counter() - t0}
            print(json.dumps(row), file=f, flush=True)
            print(which, name, {k: round(row[f"{k}_iou"], 3) for k in ("network", "threshold", *VARIANTS)}, flush=True)


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    out = {"command": "python experiments/dual_area_cut.py run --set noisy|clean|cuts && ... summary", "sets": {}}
    keys = ("network", "threshold", *VARIANTS)
    for which in ("noisy", "clean", "cuts"):
        rs = [r for r in rows if r["set"] == which]
        if not rs:
            continue
        kinds = sorted({r["kind"] for r in rs})
        out["sets"][which] = {"n": len(rs), **{k: float(np.mean([r[f"{k}_iou"] for r in rs])) for k in keys},
                              "per_kind": {kd: {k: float(np.mean([r[f"{k}_iou"] for r in rs if r["kind"] == kd]))
                                                for k in keys} for kd in kinds}}
    noisy, clean = out["sets"]["noisy"], out["sets"]["clean"]
    passed = [v for v in VARIANTS if noisy[v] - noisy["threshold"] >= GAIN and clean[v] - clean["threshold"] >= -LOSS]
    out["rule"] = f"a variant goes to CUTS only if +{GAIN} over the threshold mask on noisy and >= -{LOSS} on clean"
    out["passed"] = passed
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


def allowed(which: str):
    if which == "cuts" and not json.loads(SUMMARY.read_text()).get("passed"):
        return "no variant passed on validation: no CUTS run"
    return None


def main(argv=None) -> int:
    return run_summary_main(__doc__, run, summary, argv, sets=("noisy", "clean", "cuts"), allowed=allowed)


if __name__ == "__main__":
    raise SystemExit(main())
