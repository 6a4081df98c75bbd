"""Would a camera's view be a better candidate for a scan? (issues 12 and 13; a diagnosis)

    python experiments/proposals_views.py run [--shard i/n]   # resumable
    python experiments/proposals_views.py summary             # -> reports/eval/nested/proposals_views.json

The proposal search (``mmpartial.proposals``) loses on single-view scans (0.23-0.33 on the validation
pairs, ``proposals_ood.py``): its candidates are half-spaces and balls, while a scan is the side of
the body that faces a camera. Here the scan and mixed pairs of the procedural and noisy validation
sets (:mod:`experiments.pair_sets`) get 40 more candidates: the vertices of the working full shape
that a camera sees from 40 directions on a Fibonacci sphere (the partiality engine's depth buffer,
:func:`mmpartial.data.partiality.scan_faces`), each cut to its largest piece, scored by the same
binary-mask cost. Recorded per pair: the best IoU among the usual candidates and among the views
(bounds, by ground truth), and the IoU of the cheapest candidate with and without the views. Nothing
is chosen here: it says whether such candidates are worth building.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.pair_sets import samples  # noqa: E402
from experiments.records import done, pending, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "proposals_views_per_pair.jsonl"
SUMMARY = OUT / "proposals_views.json"
N_VIEWS = 40
KEYS = ("best_usual", "best_view", "cheapest_usual", "cheapest_with_views", "all_ones")


def view_regions(mesh, n_views: int):
    """[(name, (n,) bool)]: the vertices of ``mesh``'s faces seen from ``n_views`` directions, each cut to
    its largest edge-connected piece (:func:`mmpartial.views.view_region`)."""
    from mmpartial.operators import face_areas
    from mmpartial.views import fibonacci_sphere, view_region

    areas = face_areas(mesh.V, mesh.F)
    out = []
    for j, d in enumerate(fibonacci_sphere(n_views)):
        m = view_region(mesh.V, mesh.F, d, areas)
        if m.any():
            out.append((f"view{j}", m))
    return out


def run(spec: str) -> None:
    from mmpartial.align import RefineConfig, Refiner
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import normalize_pair
    from mmpartial.proposals import proposals
    from mmpartial.scores import iou

    finished = done(LINES, "set", "name")
    items = [("procedural", t) for t in samples("procedural")] + [("noisy", t) for t in samples("noisy")]
    items = [(s, t) for s, t in items if t[1] in ("scan", "mixed")]
    with LINES.open("a") as f:
        for which, (name, kind, _, partial, full, gt) in pending(items, spec, finished, lambda it: (it[0], it[1][0])):
            mass = lumped_mass(full.V, full.F)
            p_n, f_n, _ = normalize_pair(partial, full)
            r = Refiner(p_n, f_n, RefineConfig())

            def score(work_mask):
                m = r.work.values_to_full(work_mask.astype(np.float64)) >= 0.5
                return r.work_mask_cost(work_mask), iou(m, gt, mass)

            usual = [score(p.work_mask) for p in proposals(r)]
            views = [score(m) for _, m in view_regions(r.work.mesh, N_VIEWS)]
            row = {"set": which, "name": name, "kind": kind, "best_usual": max(u[1] for u in usual),
                   "best_view": max(v[1] for v in views), "cheapest_usual": min(usual)[1],
                   "cheapest_with_views": min(usual + views)[1], "cheapest_is_view": min(views) < min(usual),
                   "all_ones": iou(np.ones_like(gt), gt, mass)}
            print(json.dumps(row), file=f, flush=True)
            print(which, name, {k: round(row[k], 3) for k in KEYS}, flush=True)


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    out = {"command": "python experiments/proposals_views.py run && python experiments/proposals_views.py summary",
           "n_views": N_VIEWS, "per_kind": {}}
    for kind in ("scan", "mixed"):
        rs = [r for r in rows if r["kind"] == kind]
        if rs:
            out["per_kind"][kind] = {"n": len(rs), **{k: float(np.mean([r[k] for r in rs])) for k in KEYS},
                                     "cheapest_is_view": int(sum(r["cheapest_is_view"] for r in rs))}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary))
