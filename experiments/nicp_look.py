"""A look: non-rigid ICP after the rigid fit, for partials in another pose (issue 12; no rule, nothing chosen)

    python experiments/nicp_look.py run       # resumable
    python experiments/nicp_look.py summary   # -> reports/eval/nested/nicp_look.json

The rigid fit's image is nearly exact where partial and full shape share a pose and poor where they do
not (real TOSCA poses: 0.460, ``rigid_region.json``); the piecewise-rigid refinement
(:mod:`mmpartial.articulate`, no smoothness between patches) met its validation rule and lost on CUTS
(session 12). The field's standard answer to "the template in another pose" is a smooth non-rigid
registration: Amberg et al.'s optimal-step non-rigid ICP, in trimesh (``trimesh.registration.nricp_amberg``,
already a dependency). Here the partial (quadric-decimated to 1500 vertices, moved by the view step's
rigid fit, :func:`mmpartial.views.match_view`) is deformed onto the full shape's working copy by a
stiffness schedule, each original partial vertex follows its nearest decimated vertex, and the region is
the image of the moved partial (:func:`mmpartial.views.fit_region`, the ground-truth rule). Schedules
(stiffness, landmark weight 0, normal weight, iterations; distance threshold in trimesh's
source-normalised units):

* ``stiff``: 50, 20, 5, 2 (threshold 0.05); ``stiff_long``: the same, then 0.5;
* ``soft``: 50, 10, 2, 0.5, 0.1, 0.02 (threshold 0.1); ``softest``: 10, 1, 0.1, 0.01 (threshold 0.1).

Pairs: 16 engine partials of the real TOSCA subjects (2 a subject, partial and full in different poses,
seed 4400, drawn for this look only and never to be used again). A look, not a study: no rule was
written, the result decides only whether a study is worth its time.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "reports" / "generalisation"))

from experiments.records import done, pending, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "nicp_look_per_pair.jsonl"
SUMMARY = OUT / "nicp_look.json"
SEED = 4400
SCHEDULES = {
    "stiff": ([[50, 0, 0.5, 10], [20, 0, 0.5, 10], [5, 0, 0.5, 10], [2, 0, 0.5, 10]], 0.05),
    "stiff_long": ([[50, 0, 0.5, 10], [20, 0, 0.5, 10], [5, 0, 0.5, 10], [2, 0, 0.5, 10], [0.5, 0, 0.5, 10]], 0.05),
    "soft": ([[50, 0, 0.5, 10], [10, 0, 0.5, 10], [2, 0, 0.5, 10], [0.5, 0, 0.5, 10], [0.1, 0, 0.5, 10],
              [0.02, 0, 0.5, 10]], 0.1),
    "softest": ([[10, 0, 0.5, 15], [1, 0, 0.5, 15], [0.1, 0, 0.5, 15], [0.01, 0, 0.0, 15]], 0.1),
}
KEYS = ("rigid", *SCHEDULES, "all_ones", "random_region")


class Deformed:
    """A rigid fit followed by per-vertex displacements: ``move`` as :class:`mmpartial.views.ViewMatch`'s,
    each point displaced as its nearest vertex of the decimated partial ``Vr`` (k, 3, rigidly moved),
    which the registration took to ``Vd`` (k, 3) with normals ``Nd`` (k, 3)."""

    def __init__(self, fit, Vr: np.ndarray, Vd: np.ndarray, Nd: np.ndarray):
        from scipy.spatial import cKDTree

        self.fit, self.tree, self.d, self.N = fit, cKDTree(Vr), Vd - Vr, Nd

    def move(self, V: np.ndarray, N: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        X = self.fit.move(V, N)[0]
        i = self.tree.query(X)[1]
        return X + self.d[i], self.N[i]


def record(s) -> dict:
    import trimesh
    from trimesh.registration import nricp_amberg

    from mmpartial.decimate import simplify
    from mmpartial.operators import lumped_mass, vertex_normals
    from mmpartial.pipeline import normalize_pair
    from mmpartial.scores import iou, trivial_baselines
    from mmpartial.views import ViewConfig, fit_region, match_view, single_view, working_copies

    t0 = time.perf_counter()
    vc, mass = ViewConfig(), lumped_mass(s.full.V, s.full.F)
    p_n, f_n, _ = normalize_pair(s.partial, s.full)
    p_w, f_w = working_copies(p_n, f_n, vc)
    fit = match_view(p_w.V, p_w.F, f_w.V, f_w.F, vc, camera=single_view(p_w.V, p_w.F, vc))
    row = {"name": s.name, "kind": s.meta["kind"], "fit_score": fit.score,
           "rigid": iou(fit_region(p_n.V, p_n.F, f_n, fit, vc), s.gt_full, mass)}
    p_s = simplify(p_n, 1500)
    Vr = p_s.V @ fit.rotation.T + fit.translation
    seconds = {}
    for name, (steps, threshold) in SCHEDULES.items():
        t1 = time.perf_counter()
        src = trimesh.Trimesh(Vr.copy(), p_s.F.copy(), process=False)   # nricp normalises its inputs in place
        tgt = trimesh.Trimesh(f_w.V.copy(), f_w.F.copy(), process=False)
        Vd = np.asarray(nricp_amberg(src, tgt, steps=steps, distance_threshold=threshold))
        moved = Deformed(fit, Vr, Vd, vertex_normals(Vd, p_s.F))
        row[name] = iou(fit_region(p_n.V, p_n.F, f_n, moved, vc), s.gt_full, mass)
        seconds[name] = time.perf_counter() - t1
    tb = trivial_baselines(s, mass=mass, seed=0, n_draws=5)
    return {**row, "all_ones": tb["all_ones_iou"], "random_region": tb["random_region_iou"],
            "seconds": {**seconds, "total": time.perf_counter() - t0}}


def run(spec: str) -> None:
    from experiments.pair_sets import fresh_engine_pairs

    finished = done(LINES, "name")
    with LINES.open("a") as f:
        for s in pending(fresh_engine_pairs(False, SEED, 0, 0, 2), spec, finished, lambda s: (s.name,)):
            row = record(s)
            print(json.dumps(row), file=f, flush=True)
            print(s.name, {k: round(row[k], 3) for k in KEYS}, flush=True)


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    mean = lambda rs, k: float(np.mean([r[k] for r in rs]))  # noqa: E731
    out = {"command": "python experiments/nicp_look.py run && python experiments/nicp_look.py summary",
           "n": len(rows), **{k: mean(rows, k) for k in KEYS},
           "per_kind": {kd: {"n": sum(r["kind"] == kd for r in rows), **{k: mean([r for r in rows if r["kind"] == kd], k)
                                                                         for k in KEYS}}
                        for kd in sorted({r["kind"] for r in rows})},
           "better_than_rigid_by_0.01": {k: sum(r[k] > r["rigid"] + 0.01 for r in rows) for k in SCHEDULES},
           "worse_than_rigid_by_0.01": {k: sum(r[k] < r["rigid"] - 0.01 for r in rows) for k in SCHEDULES},
           "median_seconds": {k: float(np.median([r["seconds"][k] for r in rows])) for k in (*SCHEDULES, "total")}}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary))
