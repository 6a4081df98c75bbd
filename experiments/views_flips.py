"""Which score tells a human scan's view from the opposite one? (issue 12; a diagnosis on validation)

    python experiments/views_flips.py run [--shard i/n]   # resumable
    python experiments/views_flips.py summary             # -> reports/eval/nested/views_flips.json

On the protocol's human test scans the single-view step is bimodal: a right fit gives 0.5-0.65, a
wrong one (front for back) 0.02-0.04. Here fresh training-side human scans (TOSCA david, michael,
victoria, engine scans with the test sets' partiality, 6 each, seed 1300; never drawn before) get
every continued fit of :func:`mmpartial.views.fit_views` with its region's IoU and these scores, the
lowest taken as the choice: ``fit`` (the step's own: trimmed 6-D distances, both ways), ``plane`` (the
trimmed point-to-plane residuals, both ways), ``hks`` (the mean absolute log-HKS difference, 3 small
times, of each interior partial vertex and its nearest full vertex; each shape's own Neumann LBO),
and ``fit + hks`` (their rank sum). Recorded: the IoU each score's choice gets, and the best fit's
(a bound). Nothing is chosen here; a score that beats ``fit`` by 0.05 on these scans would go to a
rule of its own on other draws.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "reports" / "generalisation"))

from experiments.records import done, pending, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "views_flips_per_pair.jsonl"
SUMMARY = OUT / "views_flips.json"
HUMANS = ("david", "michael", "victoria")
TIMES = (0.002, 0.005, 0.01)  # unit-area shapes
SCORES = ("fit", "plane", "hks", "fit+hks")


def scans():
    from validate import SETTINGS

    from mmpartial.cache import OperatorCache
    from mmpartial.data.partiality import PartialitySettings
    from mmpartial.data.sources import engine_pairs, load_subjects

    data = REPO.parent / "shared" / "data"
    real = load_subjects(data / "tosca" / "tosca_hires_76.tar.xz", None, 6000, OperatorCache(), subjects=HUMANS)
    return engine_pairs(real, 6, 1300, kinds=("scan",), settings=PartialitySettings.from_dict(SETTINGS),
                        null_share=0.0)


def log_hks(bundle, k=64):
    ev, phi = bundle.spectrum(k, "lbo", "neumann")
    return np.log(np.stack([(phi ** 2 * np.exp(-ev * t)).sum(axis=1) for t in TIMES], axis=1) + 1e-300)


def run(spec: str) -> None:
    from scipy.spatial import cKDTree

    from mmpartial.cache import OperatorCache, operator_bundle
    from mmpartial.graph import adjacency, dilate
    from mmpartial.operators import lumped_mass, vertex_normals
    from mmpartial.pipeline import normalize_pair
    from mmpartial.scores import iou
    from mmpartial.views import fit_views

    cache = OperatorCache()
    finished = done(LINES, "name")
    with LINES.open("a") as f:
        for s in pending(scans(), spec, finished, lambda s: (s.name,)):
            p_n, f_n, _ = normalize_pair(s.partial, s.full)
            mass = lumped_mass(s.full.V, s.full.F)
            fits = fit_views(p_n.V, p_n.F, f_n.V, f_n.F)
            bp, bf = operator_bundle(p_n, cache=cache), operator_bundle(f_n, cache=cache)
            hp, hf = log_hks(bp), log_hks(bf)
            interior = ~dilate(bp.boundary, adjacency(p_n.F, p_n.n_vertices), 3)
            Nf, Np = vertex_normals(f_n.V, f_n.F), vertex_normals(p_n.V, p_n.F)
            tree_f = cKDTree(f_n.V)
            rows = []
            for m in fits:
                X = p_n.V @ m.rotation.T + m.translation
                d, j = tree_f.query(X)
                keep = d <= np.quantile(d, 0.8)
                plane = np.abs(np.einsum("ij,ij->i", X - f_n.V[j], Nf[j]))[keep].mean()
                seen = np.flatnonzero(m.region)
                d2, j2 = cKDTree(X).query(f_n.V[seen])
                keep2 = d2 <= np.quantile(d2, 0.8)
                plane2 = np.abs(np.einsum("ij,ij->i", f_n.V[seen] - X[j2], Np[j2] @ m.rotation.T))[keep2].mean()
                sel = interior & (d <= np.quantile(d, 0.8))
                hks = float(np.abs(hp[sel] - hf[j[sel]]).mean()) if sel.any() else np.inf
                rows.append({"iou": iou(m.region, s.gt_full, mass), "fit": m.score, "plane": float(plane + plane2),
                             "hks": hks})
            for key in ("fit", "hks"):
                order = np.argsort([r[key] for r in rows])
                for rank, i in enumerate(order):
                    rows[i][f"rank_{key}"] = rank
            for r in rows:
                r["fit+hks"] = r["rank_fit"] + r["rank_hks"] + 1e-3 * r["rank_fit"]
            line = {"name": s.name, "share": fits[0].fraction, "best": max(r["iou"] for r in rows),
                    "all_ones": iou(np.ones_like(s.gt_full), s.gt_full, mass), "fits": rows,
                    **{k: rows[int(np.argmin([r[k] for r in rows]))]["iou"] for k in SCORES}}
            print(json.dumps(line), file=f, flush=True)
            print(s.name, {k: round(line[k], 3) for k in (*SCORES, "best", "all_ones")}, flush=True)


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    out = {"command": "python experiments/views_flips.py run && python experiments/views_flips.py summary",
           "n": len(rows), **{k: float(np.mean([r[k] for r in rows])) for k in (*SCORES, "best", "all_ones", "share")}}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary))
