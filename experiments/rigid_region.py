"""The rigid fit's own image as the region, on fresh validation draws (issue 12; after ``rigid_zoomout.py``)

    python experiments/rigid_region.py run --set procedural2|real [--shard i/n]   # resumable
    python experiments/rigid_region.py summary    # -> reports/eval/nested/rigid_region.json

``rigid_zoomout.py`` recorded, beside its candidate (ZoomOut from the rigid fit's map), the region
that the ground-truth rule makes of the unrefined rigid map's image (``rigid``), and that unplanned
candidate scored far above the default pipeline on the pairs it had seen (cuts of the procedural
subjects 0.95 against 0.60). Its pairs cannot judge it, so this script draws *fresh* training-side
pairs, never used before: ``procedural2``, new procedural subjects (``synthetic_subjects(2)``, 8
engine partials each, seed 1200) and ``real``, engine partials of the 8 TOSCA subjects' poses (4 each,
seed 1200; the shipped model trained on these subjects' other draws, which flatters the network, not
the fit), all with the test sets' partiality (400-3000 vertices, noise 0.1 edge).

Per pair: the current default pipeline (``current``: the shipped model, expected-IoU mask ∪ ZoomOut,
with the single-view step), the same with ``views: off`` (``no_views``), the rigid fit
(:func:`mmpartial.views.match_view`) and its map's region (``rigid``, :func:`mmpartial.views.fit_region`:
each partial vertex to the nearest full vertex of the fitted partial by position and normal, then
:func:`mmpartial.data.groundtruth.region_from_image`), the fitted camera's view (``view``), the
single-view share, and the all-ones and random-region baselines.

Rule, written before the run. Candidates: R1 ``rigid`` for every pair; R2 ``view`` for single views
(share >= 0.85) and ``rigid`` for the rest. The better of the two on all fresh pairs is adopted as the
pipeline's region if it beats ``current`` by >= 0.03 mean over the fresh pairs, is at most 0.01 below
``current`` on the holes pairs, and on the 32 clean nested validation cuts (``rigid`` against the
default, ``rigid_zoomout_per_pair.jsonl``: same fit, same rule) at most 0.005 below.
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

from experiments.pair_sets import fresh_engine_pairs  # noqa: E402
from experiments.records import done, pending, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "rigid_region_per_pair.jsonl"
SUMMARY = OUT / "rigid_region.json"
CLEAN = OUT / "rigid_zoomout_per_pair.jsonl"
SETS = ("procedural2", "real")
SEED = 1200
SHARE = 0.85


def fresh_pairs(which: str):
    """The fresh engine samples of set ``which`` (module docstring), in a fixed order."""
    return fresh_engine_pairs(which == "procedural2", SEED, 2, 8, 4)


def run(which: str, spec: str) -> None:
    from mmpartial.inference import SHIPPED_DIR, make_initializer
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair, normalize_pair
    from mmpartial.scores import iou, trivial_baselines
    from mmpartial.views import fit_region, match_view

    net = make_initializer(SHIPPED_DIR / "default.ckpt")
    finished = done(LINES, "set", "name")
    items = list(fresh_pairs(which))
    with LINES.open("a") as f:
        for s in pending(items, spec, finished, lambda s: (which, s.name)):
            t0 = time.perf_counter()
            mass = lumped_mass(s.full.V, s.full.F)
            cur = localize_pair(s.partial, s.full, PipelineConfig(second_opinion="off"), initializer=net)
            off = cur if not cur.single_view else localize_pair(s.partial, s.full, PipelineConfig(second_opinion="off", views="off"),
                                                                 initializer=net)
            p_n, f_n, _ = normalize_pair(s.partial, s.full)
            fit = match_view(p_n.V, p_n.F, f_n.V, f_n.F)
            rigid = fit_region(p_n.V, p_n.F, f_n, fit)
            tb = trivial_baselines(s, mass=mass, seed=0, n_draws=5)
            row = {"set": which, "name": s.name, "kind": s.meta["kind"], "share": fit.fraction,
                   "current": iou(cur.mask, s.gt_full, mass), "no_views": iou(off.mask, s.gt_full, mass),
                   "rigid": iou(rigid, s.gt_full, mass), "view": iou(fit.region, s.gt_full, mass),
                   "all_ones": tb["all_ones_iou"], "random_region": tb["random_region_iou"],
                   "seconds": time.perf_counter() - t0}
            print(json.dumps(row), file=f, flush=True)
            print(which, s.name, {k: round(row[k], 3) for k in ("share", "current", "rigid", "view", "all_ones")},
                  flush=True)


def _mean(rows, key):
    return float(np.mean([r[key] for r in rows])) if rows else None


def candidates(rows) -> dict:
    return {"R1": [r["rigid"] for r in rows],
            "R2": [r["view"] if r["share"] >= SHARE else r["rigid"] for r in rows]}


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    keys = ("current", "no_views", "rigid", "view", "all_ones", "random_region")
    out = {"command": "python experiments/rigid_region.py run --set procedural2|real && "
                      "python experiments/rigid_region.py summary",
           "n": {s: sum(r["set"] == s for r in rows) for s in SETS},
           "all": {"n": len(rows), **{k: _mean(rows, k) for k in keys}},
           "per_set": {s: {k: _mean([r for r in rows if r["set"] == s], k) for k in keys} for s in SETS},
           "per_kind": {}}
    for k in ("cut", "holes", "scan", "mixed"):
        rs = [r for r in rows if r["kind"] == k]
        c = candidates(rs)
        out["per_kind"][k] = {"n": len(rs), **{x: _mean(rs, x) for x in keys},
                              **{n: float(np.mean(v)) for n, v in c.items() if v}}
    c = candidates(rows)
    out["candidates"] = {n: float(np.mean(v)) for n, v in c.items()}
    best = max(out["candidates"], key=out["candidates"].get)
    clean = [r for r in map(json.loads, CLEAN.open()) if r["set"] == "clean"]
    out["clean_cuts"] = {"n": len(clean), "rigid": _mean(clean, "rigid"), "default": _mean(clean, "default")}
    holes = out["per_kind"]["holes"]
    out["chosen"] = best
    out["passed"] = bool(out["candidates"][best] >= out["all"]["current"] + 0.03
                         and holes[best] >= holes["current"] - 0.01
                         and out["clean_cuts"]["rigid"] >= out["clean_cuts"]["default"] - 0.005)
    out["median_seconds"] = float(np.median([r["seconds"] for r in rows]))
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS))
