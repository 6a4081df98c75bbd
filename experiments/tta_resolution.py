"""Test-time averaging over working resolutions (issue 12: robustness to meshing).

    python experiments/tta_resolution.py run --set procedural|noisy|clean [--shard i/n]   # resumable
    python experiments/tta_resolution.py summary       # -> reports/eval/nested/tta_resolution.json

The network sees a pair through one quadric decimation (its checkpoint's working resolution: 2000
full / 1000 partial vertices for the shipped and nested models), and docs/end_to_end.md measured its
sensitivity to decimation. Averaging its probabilities over several decimations of the same pair
(``FACTORS``: its own resolution and 0.8 and 1.2 times it, both shapes; fixed before any run, after a
first run had wrongly taken 2500 / 1500 as the network's own) is the standard test-time ensemble
against such sensitivity, and costs three network passes. Network-alone masks (threshold 0.5 and the expected-IoU
rule) of one pass and of the average, on training-side validation only:

* ``procedural``: engine partials of the 6 procedural subjects (``validate.py``'s synthetic set, 48
  pairs): subjects the shipped model never saw, the closest proxy for a user's own;
* ``noisy``: the 56 noisy pairs of ``refine_mode_noise.py`` (shipped model);
* ``clean``: the 32 nested validation pairs (nested fold-0 checkpoint; the CUTS-like guard).

The rule, written before any run: the average is worth adopting if its threshold-mask IoU is at least
0.02 above one pass on ``procedural``, 0.01 above on ``noisy`` and not below on ``clean``.
Per pair: ``tta_resolution_per_pair.jsonl``.
"""
from __future__ import annotations

import dataclasses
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
LINES = OUT / "tta_resolution_per_pair.jsonl"
SUMMARY = OUT / "tta_resolution.json"
FACTORS = (1.0, 0.8, 1.2)  # of the checkpoint's own working resolution; the first is its own
RULE = {"procedural": 0.02, "noisy": 0.01, "clean": 0.0}


def run(which: str, spec: str) -> None:
    from mmpartial.graph import expected_iou_cut
    from mmpartial.operators import lumped_mass
    from mmpartial.scores import iou

    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for name, kind, ckpt, partial, full, gt in pending(samples(which), spec, finished, lambda t: (which, t[0])):
            init = initializer(ckpt)
            base = init.settings
            mass = lumped_mass(full.V, full.F)
            t0 = time.perf_counter()
            probs = []
            for c in FACTORS:
                init.settings = dataclasses.replace(base, n_full=round(c * base.n_full), n_partial=round(c * base.n_partial))
                try:
                    probs.append(init.predict(partial, full).prob_full)
                finally:
                    init.settings = base
            one, avg = probs[0], np.mean(probs, axis=0)
            row = {"set": which, "name": name, "kind": kind,
                   "one_threshold": iou(one >= 0.5, gt, mass), "avg_threshold": iou(avg >= 0.5, gt, mass),
                   "one_eiou": iou(expected_iou_cut(one, mass), gt, mass),
                   "avg_eiou": iou(expected_iou_cut(avg, mass), gt, mass),
                   "all_ones_iou": iou(np.ones_like(gt), gt, mass), "seconds": time.perf_counter() - t0}
            print(json.dumps(row), file=f, flush=True)
            print(which, name, {k: round(v, 3) for k, v in row.items() if k.endswith(("threshold", "eiou"))}, flush=True)


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    keys = ("one_threshold", "avg_threshold", "one_eiou", "avg_eiou", "all_ones_iou")
    out = {"command": "python experiments/tta_resolution.py run --set procedural|noisy|clean && ... summary",
           "factors": list(FACTORS), "sets": {}}
    for which in RULE:
        rs = [r for r in rows if r["set"] == which]
        if rs:
            out["sets"][which] = {"n": len(rs), **{k: float(np.mean([r[k] for r in rs])) for k in keys}}
    gain = {k: v["avg_threshold"] - v["one_threshold"] for k, v in out["sets"].items()}
    out["rule"] = "average adopted if its threshold-mask gain is >= " + ", ".join(f"{v} on {k}" for k, v in RULE.items())
    out["adopted"] = bool(set(gain) == set(RULE) and all(gain[k] >= RULE[k] for k in RULE))
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


def main(argv=None) -> int:
    return run_summary_main(__doc__, run, summary, argv, sets=tuple(RULE))


if __name__ == "__main__":
    raise SystemExit(main())
