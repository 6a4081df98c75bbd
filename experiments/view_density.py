"""Does the rigid fit's score survive a coarser mesh? (issue 13's density item, on validation pairs)

    python experiments/view_density.py run --set procedural|noisy [--shard i/n]   # resumable
    python experiments/view_density.py summary     # -> reports/eval/nested/view_density.json

The view step's score (:func:`mmpartial.views.match_view`) is a trimmed mean of nearest-*vertex*
distances: on a coarse full shape the nearest vertex is farther from any point, so the same fit
scores higher and the gate (``rigid_score``, tau, chosen at full resolution) places fewer pairs. On
CUTS with the full shapes at 10 % of their vertices the default pipeline lost 0.051 against full
resolution (``views_gated.json``; a test reading, which chose nothing here), and 3 of its 15 rigid
placements. The remedy tried: fit midpoint-subdivided copies of meshes below a vertex count
(:func:`mmpartial.decimate.densify`: the same surface, more vertices; ``ViewConfig.min_full_vertices``
2000 and ``min_partial_vertices`` 400, the fit's sample size), fixed before this run.

On the 104 procedural and noisy validation pairs tau was chosen on, both shapes decimated to 10 % of
their vertices as the density study does (:func:`mmpartial.data.decimated.decimated_sample`, ground
truth transferred), each pair is fitted plain (``off``) and on densified copies (``densify``):
single-view share, score, the gate's decision (score <= tau) and the rigid image's IoU on the
decimated full shape. The full-resolution score is the committed one (``scan_views_per_pair.jsonl``,
the same fit).

Rule, written before the run: ``densify`` becomes the default if (1) no validation pair at full
resolution has a mesh below the two minimums (tau's calibration untouched), (2) at 10 % its gate
decisions agree with the full-resolution ones on more of the 104 pairs than ``off``'s, and (3) it
places at most 5 pairs at 10 % that full resolution does not place.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.pair_sets import as_sample, samples  # noqa: E402
from experiments.records import done, pending, run_summary_main, write_summary  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "view_density_per_pair.jsonl"
SUMMARY = OUT / "view_density.json"
FULL_RES = OUT / "scan_views_per_pair.jsonl"
SETS = ("procedural", "noisy")
FRACTION = 0.1
VARIANTS = {"off": {}, "densify": {"min_partial_vertices": 400, "min_full_vertices": 2000}}


def fit(partial, full, gt, mass, overrides: dict) -> dict:
    """Share, score, the gate's decision and the rigid image's IoU of one pair (normalised meshes)."""
    from mmpartial.scores import iou
    from mmpartial.views import ViewConfig, fit_region, match_view, single_view, working_copies

    vc = ViewConfig.from_dict(overrides)
    p_w, f_w = working_copies(partial, full, vc)
    camera = single_view(p_w.V, p_w.F, vc)
    m = match_view(p_w.V, p_w.F, f_w.V, f_w.F, vc, camera=camera)
    return {"share": m.fraction, "score": m.score, "placed": bool(m.score <= vc.rigid_score),
            "rigid": iou(fit_region(partial.V, partial.F, full, m, vc), gt, mass),
            "n_fit": [p_w.n_vertices, f_w.n_vertices]}


def run(which: str, spec: str) -> None:
    from mmpartial.data.decimated import decimated_sample
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import normalize_pair
    from mmpartial.scores import iou

    full_res = {r["name"]: r for r in map(json.loads, FULL_RES.open()) if r["set"] == which}
    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for name, kind, _, partial, full, gt in pending(list(samples(which)), spec, finished,
                                                        lambda it: (which, it[0])):
            t0 = time.perf_counter()
            n = partial.n_vertices
            s = as_sample(name, kind, partial, full, gt)
            d = decimated_sample(s, FRACTION)
            p_n, f_n, _ = normalize_pair(d.partial, d.full)
            mass = lumped_mass(d.full.V, d.full.F)
            row = {"set": which, "name": name, "kind": kind, "n_vertices": [n, full.n_vertices],
                   "n_decimated": [d.partial.n_vertices, d.full.n_vertices],
                   "score_full_res": full_res[name]["score"], "all_ones": iou(np.ones_like(d.gt_full), d.gt_full, mass)}
            for v, overrides in VARIANTS.items():
                row[v] = fit(p_n, f_n, d.gt_full, mass, overrides)
            row["seconds"] = time.perf_counter() - t0
            print(json.dumps(row), file=f, flush=True)
            print(which, name, kind, round(row["score_full_res"], 4),
                  {v: round(row[v]["score"], 4) for v in VARIANTS}, flush=True)


def summary() -> dict:
    from mmpartial.views import ViewConfig

    tau = ViewConfig().rigid_score
    rows = [json.loads(line) for line in LINES.open()]
    placed_full = [r["score_full_res"] <= tau for r in rows]
    lo = VARIANTS["densify"]
    out = {"command": "python experiments/view_density.py run --set procedural|noisy; ... summary",
           "fraction": FRACTION, "tau": tau, "n": len(rows), "placed_full_res": int(sum(placed_full)),
           "below_minimums_at_full_res": int(sum(r["n_vertices"][0] < lo["min_partial_vertices"]
                                                 or r["n_vertices"][1] < lo["min_full_vertices"] for r in rows)),
           "all_ones": float(np.mean([r["all_ones"] for r in rows])), "variants": {}}
    for v in VARIANTS:
        placed = [r[v]["placed"] for r in rows]
        on = [r for r, p in zip(rows, placed) if p]
        out["variants"][v] = {
            "settings": VARIANTS[v],
            "placed": int(sum(placed)),
            "agree_with_full_res": int(sum(a == b for a, b in zip(placed, placed_full))),
            "placed_not_at_full_res": int(sum(a and not b for a, b in zip(placed, placed_full))),
            "not_placed_but_at_full_res": int(sum(b and not a for a, b in zip(placed, placed_full))),
            "mean_score": float(np.mean([r[v]["score"] for r in rows])),
            "mean_abs_score_change": float(np.mean([abs(r[v]["score"] - r["score_full_res"]) for r in rows])),
            "rigid_iou_of_placed": float(np.mean([r[v]["rigid"] for r in on])) if on else None,
            "all_ones_of_placed": float(np.mean([r["all_ones"] for r in on])) if on else None,
        }
    a, b = out["variants"]["off"], out["variants"]["densify"]
    return write_summary(out, {"(1) no pair below the minimums at full resolution": out["below_minimums_at_full_res"] == 0,
                               "(2) more decisions agree than off": b["agree_with_full_res"] > a["agree_with_full_res"],
                               "(3) at most 5 placed that full resolution does not": b["placed_not_at_full_res"] <= 5},
                         rows, SUMMARY)


if __name__ == "__main__":
    sys.exit(run_summary_main(__doc__, run, summary, sets=SETS))
