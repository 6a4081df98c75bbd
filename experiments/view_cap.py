"""The view step's decimation cap on full shapes (``ViewConfig.max_full_vertices``), on validation

    python experiments/view_cap.py run [--shard i/n]   # resumable
    python experiments/view_cap.py summary             # -> reports/eval/nested/view_cap.json

Session 11 chose tau and adopted the gate with fits of the undecimated full shapes; on the 32 clean
nested validation cuts (SHREC'16 null shapes, 10 000 vertices) the gate gave 0.907 there
(``rigid_gate.json``). The pipeline then got a speed cap, fitting copies decimated to 8000 vertices,
and gives 0.875 on the same cuts (``articulated_fit.json``, clean_guard; 20 placed against 22): a
coarser copy scores the same fit higher. The step is now about 2.3x faster (``bench/results/views.json``).

On those 32 cuts (the nested fold-0 checkpoint), the default pipeline with the cap at 8000 and at
12 000 (no decimation of these shapes): IoU, what placed each pair, the view step's seconds.

Rule, written before the run: the cap becomes 12 000 if the mean IoU rises by >= 0.01 and the median
view-step time at most doubles.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.articulated_fit import guard_pairs  # noqa: E402
from experiments.records import done, pending, run_summary_main, write_summary  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "view_cap_per_pair.jsonl"
SUMMARY = OUT / "view_cap.json"
CAPS = (8000, 12000)


def run(spec: str) -> None:
    from mmpartial.inference import make_initializer
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou
    from mmpartial.views import ViewConfig

    pairs = list(guard_pairs())
    nets = {c: make_initializer(c) for c in {c for _, c in pairs}}
    finished = done(LINES, "name")
    with LINES.open("a") as f:
        for s, ckpt in pending(pairs, spec, finished, lambda it: (it[0].name,)):
            t0 = time.perf_counter()
            mass = lumped_mass(s.full.V, s.full.F)
            row = {"name": s.name, "n_vertices": [s.partial.n_vertices, s.full.n_vertices],
                   "all_ones": iou(np.ones_like(s.gt_full), s.gt_full, mass)}
            for cap in CAPS:
                r = localize_pair(s.partial, s.full, PipelineConfig(second_opinion="off", view=ViewConfig(max_full_vertices=cap)),
                                  initializer=nets[ckpt])
                row[str(cap)] = {"iou": iou(r.mask, s.gt_full, mass), "placed": r.views_region,
                                 "score": r.view_fit_score, "views_s": r.seconds["views"]}
            row["seconds"] = time.perf_counter() - t0
            print(json.dumps(row), file=f, flush=True)
            print(s.name, {c: round(row[str(c)]["iou"], 3) for c in CAPS}, flush=True)


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    out = {"command": "python experiments/view_cap.py run; python experiments/view_cap.py summary", "n": len(rows),
           "all_ones": float(np.mean([r["all_ones"] for r in rows])), "caps": {}}
    for c in map(str, CAPS):
        out["caps"][c] = {"iou": float(np.mean([r[c]["iou"] for r in rows])),
                          "placed_rigid": sum(r[c]["placed"] == "rigid" for r in rows),
                          "placed_view": sum(r[c]["placed"] == "view" for r in rows),
                          "median_views_s": float(np.median([r[c]["views_s"] for r in rows]))}
    lo, hi = out["caps"][str(CAPS[0])], out["caps"][str(CAPS[1])]
    return write_summary(out, {"+0.01 mean IoU": hi["iou"] >= lo["iou"] + 0.01,
                               "view step at most 2x slower": hi["median_views_s"] <= 2 * lo["median_views_s"]},
                         rows, SUMMARY)


if __name__ == "__main__":
    sys.exit(run_summary_main(__doc__, run, summary))
