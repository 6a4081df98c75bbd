"""Does the dual refinement collapse scans by shrinking them, and does a stronger area term stop it? (issue 13)

    python experiments/area_weight.py run [--shard i/n]    # resumable
    python experiments/area_weight.py summary             # -> reports/eval/nested/area_weight.json

``refine_mode_noise.py``: the dual refinement lowers single-view scans from 0.36 to 0.25 with or
without noise. A scan's Dirichlet spectrum is high for its area (a long silhouette boundary,
occlusion holes); a smooth potential cannot cut such holes, but it can raise its eigenvalues by
shrinking the region, against only the area term ``w (area(region) / area(partial) - 1)^2`` with
``w = RefineConfig.area_weight = 1``. This records the refined region's area beside the partial's
and the truth's, with ``w`` = 1 (default) and 10 (fixed before any run), on

* ``noisy``: the 56 noisy pairs of :mod:`experiments.pair_sets` (shipped model's threshold mask);
* ``clean``: the 16 nested validation pairs of ``refine_k.py`` (the first 2 of each class of
  :mod:`experiments.pair_sets`' ``clean``; the CUTS-like guard; nested fold-0 checkpoint).

The rule, written before any run: ``w = 10`` becomes the default if it raises the dual refinement's
mean IoU on ``noisy`` by at least 0.02 and lowers it on ``clean`` by at most 0.005. Per pair:
``area_weight_per_pair.jsonl``.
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
from experiments.refine_k import _index_in_class  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "area_weight_per_pair.jsonl"
SUMMARY = OUT / "area_weight.json"
WEIGHTS = (1.0, 10.0)
GAIN, LOSS = 0.02, 0.005


def pairs():
    """(set name, name, kind, checkpoint, partial, full, gt_full): the noisy pairs, then the first 2
    nested validation pairs of each class."""
    for which in ("noisy", "clean"):
        for t in samples(which):
            if which == "noisy" or _index_in_class(t[0]) < 2:
                yield (which, *t)


def run(spec: str) -> None:
    from mmpartial.align import RefineConfig
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou

    finished = done(LINES, "set", "name", "area_weight")
    complete = {(a, b) for a, b, _ in finished if all((a, b, w) in finished for w in WEIGHTS)}
    with LINES.open("a") as f:
        for set_name, name, kind, ckpt, partial, full, gt in pending(pairs(), spec, complete, lambda t: t[:2]):
            init = initializer(ckpt)
            mass = lumped_mass(full.V, full.F)
            for w in WEIGHTS:
                if (set_name, name, w) in finished:
                    continue
                cfg = PipelineConfig(second_opinion="off", refine="dual", mask_rule="threshold", union=False,
                                     refinement=RefineConfig(area_weight=w))
                t0 = time.perf_counter()
                r = localize_pair(partial, full, cfg, initializer=init)
                row = {"set": set_name, "name": name, "kind": kind, "area_weight": w,
                       "iou": iou(r.mask, gt, mass), "init_iou": iou(r.start, gt, mass),
                       "area": float(mass[r.mask].sum() / mass.sum()), "partial_area": r.area_ratio,
                       "truth_area": float(mass[gt].sum() / mass.sum()), "seconds": time.perf_counter() - t0}
                print(json.dumps(row), file=f, flush=True)
                print(set_name, name, w, round(row["iou"], 3), round(row["area"], 2), round(row["truth_area"], 2),
                      flush=True)


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    out = {"command": "python experiments/area_weight.py run && python experiments/area_weight.py summary",
           "weights": list(WEIGHTS), "sets": {}}
    for set_name in ("noisy", "clean"):
        by = {}
        for r in rows:
            if r["set"] == set_name:
                by.setdefault(r["area_weight"], {})[r["name"]] = r
        common = sorted(set.intersection(*(set(v) for v in by.values())))
        kinds = sorted({by[WEIGHTS[0]][x]["kind"] for x in common})
        res = {"n": len(common), "network_iou": float(np.mean([by[WEIGHTS[0]][x]["init_iou"] for x in common])), "by_weight": {}}
        for w, v in by.items():
            res["by_weight"][str(w)] = {
                "iou": float(np.mean([v[x]["iou"] for x in common])),
                "area_over_truth": float(np.median([v[x]["area"] / v[x]["truth_area"] for x in common])),
                "per_kind": {k: {"iou": float(np.mean([v[x]["iou"] for x in common if v[x]["kind"] == k])),
                                 "area_over_truth": float(np.median([v[x]["area"] / v[x]["truth_area"]
                                                                     for x in common if v[x]["kind"] == k]))}
                             for k in kinds}}
        out["sets"][set_name] = res
    iou = {s: {w: out["sets"][s]["by_weight"][str(w)]["iou"] for w in WEIGHTS} for s in out["sets"]}
    out["rule"] = f"area_weight {WEIGHTS[1]:g} becomes the default if +{GAIN} on noisy and >= -{LOSS} on clean"
    out["adopted"] = bool(iou["noisy"][WEIGHTS[1]] - iou["noisy"][WEIGHTS[0]] >= GAIN
                          and iou["clean"][WEIGHTS[1]] - iou["clean"][WEIGHTS[0]] >= -LOSS)
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


def main(argv=None) -> int:
    return run_summary_main(__doc__, run, summary, argv)


if __name__ == "__main__":
    raise SystemExit(main())
