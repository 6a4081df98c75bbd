"""Single-view scans found by a rigid fit of camera views (issue 12; ``mmpartial.views``)

    python experiments/scan_views.py run --set procedural|noisy|clean [--shard i/n]   # resumable
    python experiments/scan_views.py summary        # -> reports/eval/nested/scan_views.json

Session 10 found that on validation scans the best camera view of the full shape is a good region
(0.708) but that the spectral cost cannot pick it (0.219, ``proposals_views.json``): left and right
views are intrinsic mirror images. A rigid fit keeps handedness. Per pair this records the partial's
single-view share (:func:`mmpartial.views.single_view`) and the IoU of two regions of the fit of
:func:`mmpartial.views.match_view`: ``view`` (the full shape's view from the fitted camera, largest
piece) and ``near`` (full vertices within 2 mean full edge lengths of the fitted partial, largest
piece), beside the default pipeline's IoU on the same pair (``default``, from the committed
``proposals_ood_per_pair.jsonl``: same pairs, same code) and the all-ones mask. No network, nothing
trained.

Rule, written before the run. On the procedural (48) and noisy (56) training-side pairs, the
pipeline "the region of the fit where the partial is a single view (share >= s), else the default
pipeline" is scored for s in {0, 0.85, 0.9, 0.95, 0.98} and region in {view, near}; the best pair of
choices on procedural + noisy is kept. It is adopted as a pipeline step only if it beats the default
pipeline there by >= 0.02 mean over all 104 pairs and by >= 0.10 on the scan pairs, and loses at
most 0.005 on the 32 clean nested validation cuts. Test sets (the OOD protocol's, CUTS) only report
afterwards. (s = 0, the fit for every pair, was added after a look at 5 procedural pairs, where the
``near`` region of cuts and holes scored 0.61-0.85; nothing else was seen before the rule. A first
run of 32 procedural pairs with a point-to-point ICP, whose basin proved too narrow on a test blob,
was discarded (its per-kind means were looked at: scans 0.64 by the view against 0.45 for the
default on those 8): the fit then changed to point-to-plane on positions and normals, debugged
on the blob and the 8 procedural scans.)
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
LINES = OUT / "scan_views_per_pair.jsonl"
SUMMARY = OUT / "scan_views.json"
DEFAULTS = OUT / "proposals_ood_per_pair.jsonl"
SETS = ("procedural", "noisy", "clean")
SHARES = (0.0, 0.85, 0.9, 0.95, 0.98)
REGIONS = ("view", "near")


def near_region(Vp_fit: np.ndarray, full, radius_edges: float = 2.0) -> np.ndarray:
    """(n,) bool: full vertices within ``radius_edges`` mean full edge lengths of the fitted partial,
    largest edge-connected piece."""
    from scipy.spatial import cKDTree

    from mmpartial.graph import adjacency, components
    from mmpartial.operators import face_edge_lengths

    r = radius_edges * float(face_edge_lengths(full.V, full.F).mean())
    m = cKDTree(Vp_fit).query(full.V)[0] <= r
    if not m.any():
        return m
    labels = components(adjacency(full.F, full.n_vertices), m)
    return labels == np.bincount(labels[m]).argmax()


def run(which: str, spec: str) -> None:
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import normalize_pair
    from mmpartial.scores import iou
    from mmpartial.views import match_view

    defaults = {(r["set"], r["name"]): r for r in map(json.loads, DEFAULTS.open())}
    finished = done(LINES, "set", "name")
    items = list(samples(which))
    with LINES.open("a") as f:
        for name, kind, _, partial, full, gt in pending(items, spec, finished, lambda it: (which, it[0])):
            t0 = time.perf_counter()
            p_n, f_n, _ = normalize_pair(partial, full)
            mass = lumped_mass(full.V, full.F)
            fit = match_view(p_n.V, p_n.F, f_n.V, f_n.F)
            near = near_region(p_n.V @ fit.rotation.T + fit.translation, f_n)
            base = defaults[(which, name)]
            row = {"set": which, "name": name, "kind": kind, "share": fit.fraction, "score": fit.score,
                   "view": iou(fit.region, gt, mass), "near": iou(near, gt, mass),
                   "default": base["default"], "all_ones": iou(np.ones_like(gt), gt, mass),
                   "seconds": time.perf_counter() - t0}
            print(json.dumps(row), file=f, flush=True)
            print(which, name, kind, {k: round(row[k], 3) for k in ("share", "view", "near", "default", "all_ones")},
                  flush=True)


def _mean(rows, key):
    return float(np.mean([r[key] for r in rows])) if rows else None


def combined(rows, share: float, region: str) -> list[float]:
    return [r[region] if r["share"] >= share else r["default"] for r in rows]


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    choose = [r for r in rows if r["set"] in ("procedural", "noisy")]
    clean = [r for r in rows if r["set"] == "clean"]
    scans = [r for r in choose if r["kind"] == "scan"]
    grid = {}
    for s in SHARES:
        for reg in REGIONS:
            grid[f"{reg}@{s}"] = {
                "procedural+noisy": float(np.mean(combined(choose, s, reg))),
                "scan": float(np.mean(combined(scans, s, reg))) if scans else None,
                "clean": float(np.mean(combined(clean, s, reg))) if clean else None,
                "detected": {k: int(sum(r["share"] >= s for r in choose if r["kind"] == k))
                             for k in ("cut", "holes", "scan", "mixed")},
            }
    best = max(grid, key=lambda k: grid[k]["procedural+noisy"])
    base = {"procedural+noisy": _mean(choose, "default"), "scan": _mean(scans, "default"),
            "clean": _mean(clean, "default")}
    g = grid[best]
    passed = (g["procedural+noisy"] >= base["procedural+noisy"] + 0.02 and g["scan"] >= base["scan"] + 0.10
              and (g["clean"] is None or g["clean"] >= base["clean"] - 0.005))
    per_kind = {}
    for k in ("cut", "holes", "scan", "mixed"):
        rs = [r for r in choose if r["kind"] == k]
        per_kind[k] = {"n": len(rs), **{x: _mean(rs, x) for x in ("default", "view", "near", "all_ones", "share")}}
    out = {"command": "python experiments/scan_views.py run --set procedural|noisy|clean && "
                      "python experiments/scan_views.py summary",
           "n": {s: sum(r["set"] == s for r in rows) for s in SETS},
           "default": base, "all_ones": {"procedural+noisy": _mean(choose, "all_ones"),
                                         "scan": _mean(scans, "all_ones"), "clean": _mean(clean, "all_ones")},
           "grid": grid, "chosen": best, "passed": bool(passed), "per_kind": per_kind,
           "median_seconds": float(np.median([r["seconds"] for r in rows]))}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS))
