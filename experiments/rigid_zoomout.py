"""The rigid view fit as ZoomOut's initial map, no network (issue 12; after ``scan_views.py``)

    python experiments/rigid_zoomout.py run --set procedural|noisy|clean [--shard i/n]   # resumable
    python experiments/rigid_zoomout.py summary    # -> reports/eval/nested/rigid_zoomout.json

``scan_views.py`` placed single-view scans by a rigid fit of camera views and kept the fitted
camera's view as the region. A rigid fit is wrong where the poses differ (limbs); ZoomOut (Melzi et
al. 2019) repairs an initial point map intrinsically. Here each partial vertex goes to the nearest
full vertex of the fitted partial (positions and normals, :func:`mmpartial.views.match_view`, the
same search for every kind of partial), the map is refined by ZoomOut on the pair's own Neumann LBO
eigenfunctions (:func:`mmpartial.fmaps.zoomout`, the pipeline's ZoomOut schedule: 16 -> 64 full
eigenfunctions by 4) and the region is the ground-truth rule applied to the refined image
(:func:`mmpartial.data.groundtruth.region_from_image`, as :class:`mmpartial.fmaps.ZoomOutRefiner`).
Recorded per pair: ``rigid`` (the same rule on the unrefined rigid map's image), ``zoomout``, the
single-view share, and from the committed ``scan_views_per_pair.jsonl`` the ``view`` region and the
default pipeline's IoU (``default``) of the same pair.

Rule, written before the run (training-side pairs only; test sets report afterwards):
(a) on the single-view pairs (share >= 0.85) of the procedural and noisy sets, ``zoomout`` replaces
    the view region if it beats it by >= 0.02 mean;
(b) on the other pairs of those sets, ``zoomout`` becomes the pipeline's region for them if it beats
    the default pipeline by >= 0.02 mean there and on the holes pairs alone loses at most 0.005, and on
    the clean nested cuts loses at most 0.005.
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
LINES = OUT / "rigid_zoomout_per_pair.jsonl"
SUMMARY = OUT / "rigid_zoomout.json"
VIEWS = OUT / "scan_views_per_pair.jsonl"
SETS = ("procedural", "noisy", "clean")
SHARE = 0.85
K_FULL, K_FULL_MAX, STEP, K_PARTIAL = 16, 64, 4, 96


def rigid_map(Vp_fit, Np_fit, full, w):
    """(n_p,) nearest full vertex of each fitted partial vertex (positions and weighted normals)."""
    from scipy.spatial import cKDTree

    from mmpartial.operators import vertex_normals

    tree = cKDTree(np.hstack([full.V, w * vertex_normals(full.V, full.F)]))
    return tree.query(np.hstack([Vp_fit, w * Np_fit]))[1]


def run(which: str, spec: str) -> None:
    from mmpartial.cache import OperatorCache, operator_bundle
    from mmpartial.data.groundtruth import region_from_image
    from mmpartial.fmaps import zoomout
    from mmpartial.operators import lumped_mass, vertex_normals
    from mmpartial.pipeline import normalize_pair
    from mmpartial.scores import iou
    from mmpartial.views import ViewConfig, match_view

    views = {(r["set"], r["name"]): r for r in map(json.loads, VIEWS.open())}
    cache = OperatorCache()
    finished = done(LINES, "set", "name")
    items = list(samples(which))
    with LINES.open("a") as f:
        for name, kind, _, partial, full, gt in pending(items, spec, finished, lambda it: (which, it[0])):
            t0 = time.perf_counter()
            p_n, f_n, _ = normalize_pair(partial, full)
            mass = lumped_mass(full.V, full.F)
            fit = match_view(p_n.V, p_n.F, f_n.V, f_n.F)
            w = ViewConfig().normal_weight  # the full shape has unit area after normalize_pair
            corr0 = rigid_map(p_n.V @ fit.rotation.T + fit.translation,
                              vertex_normals(p_n.V, p_n.F) @ fit.rotation.T, f_n, w)
            bf, bp = operator_bundle(f_n, cache=cache), operator_bundle(p_n, cache=cache)
            ef, vf = bf.spectrum(K_FULL_MAX, "lbo", "neumann")
            ep, vp = bp.spectrum(K_PARTIAL, "lbo", "neumann")
            corr, _ = zoomout(corr0, ef, vf, ep, vp, bp.mass, K_FULL, K_FULL_MAX, STEP)
            rigid = region_from_image(f_n, f_n.V[corr0], p_n.F)
            zo = region_from_image(f_n, f_n.V[corr], p_n.F)
            base = views[(which, name)]
            row = {"set": which, "name": name, "kind": kind, "share": fit.fraction,
                   "rigid": iou(rigid, gt, mass), "zoomout": iou(zo, gt, mass), "view": base["view"],
                   "default": base["default"], "all_ones": base["all_ones"],
                   "seconds": time.perf_counter() - t0}
            print(json.dumps(row), file=f, flush=True)
            print(which, name, kind, {k: round(row[k], 3) for k in ("share", "rigid", "zoomout", "view", "default")},
                  flush=True)


def _mean(rows, key):
    return float(np.mean([r[key] for r in rows])) if rows else None


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    choose = [r for r in rows if r["set"] in ("procedural", "noisy")]
    single = [r for r in choose if r["share"] >= SHARE]
    other = [r for r in choose if r["share"] < SHARE]
    holes = [r for r in other if r["kind"] == "holes"]
    clean = [r for r in rows if r["set"] == "clean"]
    keys = ("rigid", "zoomout", "view", "default", "all_ones")
    part = {"single_view": single, "other": other, "other_holes": holes, "clean": clean}
    out = {"command": "python experiments/rigid_zoomout.py run --set procedural|noisy|clean && "
                      "python experiments/rigid_zoomout.py summary",
           "n": {s: sum(r["set"] == s for r in rows) for s in SETS},
           **{k: {"n": len(v), **{x: _mean(v, x) for x in keys}} for k, v in part.items()},
           "per_kind": {k: {"n": len(v), **{x: _mean(v, x) for x in keys}}
                        for k in ("cut", "holes", "scan", "mixed") for v in [[r for r in choose if r["kind"] == k]]}}
    out["rule_a_passed"] = bool(single) and out["single_view"]["zoomout"] >= out["single_view"]["view"] + 0.02
    out["rule_b_passed"] = (bool(other) and out["other"]["zoomout"] >= out["other"]["default"] + 0.02
                            and out["other_holes"]["zoomout"] >= out["other_holes"]["default"] - 0.005
                            and (not clean or out["clean"]["zoomout"] >= out["clean"]["default"] - 0.005))
    out["median_seconds"] = float(np.median([r["seconds"] for r in rows]))
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS))
