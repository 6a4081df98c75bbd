"""Does the dual refinement collapse scans by shrinking them, and does a stronger area term stop it? (issue 13)

    python experiments/area_weight.py run [--shard i/n]    # resumable
    python experiments/area_weight.py summary             # -> reports/eval/nested/area_weight.json

``refine_mode_noise.py``: the dual refinement lowers single-view scans from 0.36 to 0.25 with or
without noise. A scan's Dirichlet spectrum is high for its area (a long silhouette boundary,
occlusion holes); a smooth potential cannot cut such holes, but it can raise its eigenvalues by
shrinking the region, against only the area term ``w (area(region) / area(partial) - 1)^2`` with
``w = RefineConfig.area_weight = 1``. This records the refined region's area beside the partial's
and the truth's, with ``w`` = 1 (default) and 10 (fixed before any run), on

* ``noisy``: the 56 pairs of ``refine_mode_noise.py`` with noise (shipped model's threshold mask);
* ``clean``: the 16 nested validation pairs of ``refine_k.py`` (the CUTS-like guard; nested fold-0
  checkpoint).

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
sys.path.insert(0, str(REPO / "reports" / "generalisation"))

from experiments.records import done, run_summary_main  # noqa: E402
from experiments.records import shard as shard_of  # noqa: E402
from experiments.refine_k import CHECKPOINT, _index_in_class  # noqa: E402
from experiments.refine_k import pairs as nested_pairs  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "area_weight_per_pair.jsonl"
SUMMARY = OUT / "area_weight.json"
WEIGHTS = (1.0, 10.0)
GAIN, LOSS = 0.02, 0.005


def sets():
    """(set name, model, samples) in a fixed order."""
    from experiments.refine_mode_noise import draws
    from mmpartial.inference import SHIPPED_DIR

    yield "noisy", SHIPPED_DIR / "default.ckpt", [s for noise, s in draws() if noise > 0]
    yield "clean", CHECKPOINT, [s for s in nested_pairs() if _index_in_class(s.name) < 2]


def run(spec: str) -> None:
    from mmpartial.align import RefineConfig
    from mmpartial.inference import make_initializer
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou

    i, n = shard_of(spec)
    finished = done(LINES, "set", "name", "area_weight")
    j = -1
    with LINES.open("a") as f:
        for set_name, model, samples in sets():
            init = make_initializer(model)
            for s in samples:
                j += 1
                if j % n != i or all((set_name, s.name, w) in finished for w in WEIGHTS):
                    continue
                mass = lumped_mass(s.full.V, s.full.F)
                for w in WEIGHTS:
                    if (set_name, s.name, w) in finished:
                        continue
                    cfg = PipelineConfig(refine="dual", mask_rule="threshold", union=False,
                                         refinement=RefineConfig(area_weight=w))
                    t0 = time.perf_counter()
                    r = localize_pair(s.partial, s.full, cfg, initializer=init)
                    row = {"set": set_name, "name": s.name, "kind": (s.meta or {}).get("kind", "cut"), "area_weight": w,
                           "iou": iou(r.mask, s.gt_full, mass), "init_iou": iou(r.start, s.gt_full, mass),
                           "area": float(mass[r.mask].sum() / mass.sum()), "partial_area": r.area_ratio,
                           "truth_area": float(mass[s.gt_full].sum() / mass.sum()),
                           "seconds": time.perf_counter() - t0}
                    print(json.dumps(row), file=f, flush=True)
                    print(set_name, s.name, w, round(row["iou"], 3), round(row["area"], 2), round(row["truth_area"], 2),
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
