"""Does the dual refinement improve ZoomOut's mask? (issue 13, item 4: "dual after ZoomOut")

    python experiments/dual_after_zoomout.py run [--shard i/n]     # resumable
    python experiments/dual_after_zoomout.py summary              # -> reports/eval/nested/dual_after_zoomout.json

On CUTS, ZoomOut on the network's features is the best refinement (nested: 0.820 against the network's
0.787) and the dual refinement lowers the network's masks (0.771). Started from the true region the dual
refinement keeps 0.93 (``spectral_calibration.py cuts``), so it may hold a good mask better than it
repairs a poor one. This starts it from ZoomOut's mask, in four variants fixed before any run:

* ``zo_dual``: the default refinement (k = 20 per metric, 1500 working vertices);
* ``zo_dual_safeguard``: the same, keeping ZoomOut's mask unless the refined binary mask costs less
  (``RefineConfig.safeguard``; the acceptance test by cost);
* ``zo_dual_fine``: a sharper cost, k = 40 per metric on 4000 working vertices (where
  ``region_descent.py`` found the cost's minima nearest the truth: 0.84 / 0.87 against 0.77);
* ``zo_dual_fine_safeguard``: both.

Pairs: the nested validation pairs of ``refine_k.py`` (engine plane cuts of the SHREC'16 null shapes,
the first 2 of each class, 16 pairs; never a CUTS partial), nested fold-0 checkpoint, threshold mask,
no union. The rule, written before any run: a variant goes to a CUTS run only if its mean IoU is at
least ``MIN_GAIN`` above ZoomOut's on these pairs. Per pair: ``dual_after_zoomout_per_pair.jsonl``.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.refine_k import CHECKPOINT, _index_in_class, pairs  # noqa: E402
from experiments.records import done, run_summary_main  # noqa: E402
from experiments.records import shard as shard_of  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "dual_after_zoomout_per_pair.jsonl"
SUMMARY = OUT / "dual_after_zoomout.json"
MIN_GAIN = 0.02
PER_CLASS = 2


def variants() -> dict:
    """name -> RefineConfig overrides of the dual refinement started from ZoomOut's mask."""
    fine = dict(k=40, n_work=4000)
    return {"zo_dual": {}, "zo_dual_safeguard": dict(safeguard=True), "zo_dual_fine": fine,
            "zo_dual_fine_safeguard": dict(fine, safeguard=True)}


def run(shard: str) -> None:
    from mmpartial.align import RefineConfig
    from mmpartial.inference import TorchInitializer
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou, trivial_baselines

    i, n = shard_of(shard)
    finished = done(LINES, "name", "setting")
    init = TorchInitializer(CHECKPOINT)
    base = dict(mask_rule="threshold", union=False)
    with LINES.open("a") as f:
        for j, s in enumerate(pairs()):
            if j % n != i or _index_in_class(s.name) >= PER_CLASS:
                continue
            if all((s.name, v) in finished for v in ["network", "zoomout", *variants()]):
                continue
            mass = lumped_mass(s.full.V, s.full.F)
            b = trivial_baselines(s, mass=mass, n_draws=5)

            def record(setting, r, seconds, extra=None):
                row = {"name": s.name, "setting": setting, "iou": iou(r.mask, s.gt_full, mass),
                       "seconds": seconds, "all_ones_iou": b["all_ones_iou"],
                       "random_region_iou": b["random_region_iou"], **(extra or {})}
                if (s.name, setting) not in finished:
                    print(json.dumps(row), file=f, flush=True)
                print(s.name, setting, round(row["iou"], 3), round(seconds, 1), flush=True)

            t0 = time.perf_counter()
            net = localize_pair(s.partial, s.full, PipelineConfig(second_opinion="off", refine="off", **base), initializer=init)
            record("network", net, time.perf_counter() - t0)
            t0 = time.perf_counter()
            zo = localize_pair(s.partial, s.full, PipelineConfig(second_opinion="off", refine="zoomout", **base), initializer=init)
            t_zo = time.perf_counter() - t0
            record("zoomout", zo, t_zo)
            for name, over in variants().items():
                if (s.name, name) in finished:
                    continue
                cfg = PipelineConfig(init="given", refine="dual", refinement=RefineConfig(**over), **base)
                t0 = time.perf_counter()
                r = localize_pair(s.partial, s.full, cfg, init_mask=zo.mask, gt_mask=s.gt_full)
                rf = r.refined
                record(name, r, t_zo + time.perf_counter() - t0,
                       {"zoomout_iou": iou(zo.mask, s.gt_full, mass), "init_mask_cost": rf.init_mask_cost,
                        "mask_cost": rf.mask_cost, "gt_mask_cost": rf.gt_mask_cost})


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    by = {}
    for r in rows:
        by.setdefault(r["setting"], {})[r["name"]] = r
    common = sorted(set.intersection(*(set(v) for v in by.values())))
    zo = by["zoomout"]
    out = {"command": "python experiments/dual_after_zoomout.py run && python experiments/dual_after_zoomout.py summary",
           "made_on": "nested validation pairs (engine plane cuts of the SHREC'16 null shapes, configs/train/nested.yaml), "
                      f"the first {PER_CLASS} of each class; no CUTS partial",
           "checkpoint": str(CHECKPOINT.relative_to(REPO)), "n": len(common), "variants": variants(), "settings": {}}
    for name, rs in by.items():
        v = [rs[x] for x in common]
        s = {"iou": float(np.mean([r["iou"] for r in v])), "median_seconds": float(np.median([r["seconds"] for r in v]))}
        if name.startswith("zo_dual"):
            s["better_than_zoomout_by_0.01"] = int(sum(rs[x]["iou"] > zo[x]["iou"] + 0.01 for x in common))
            s["worse_than_zoomout_by_0.01"] = int(sum(rs[x]["iou"] < zo[x]["iou"] - 0.01 for x in common))
            s["truth_cheaper_than_refined"] = int(sum(rs[x]["gt_mask_cost"] < rs[x]["mask_cost"] for x in common))
        out["settings"][name] = s
    first = by["network"]
    out["all_ones_iou"] = float(np.mean([first[x]["all_ones_iou"] for x in common]))
    out["random_region_iou"] = float(np.mean([first[x]["random_region_iou"] for x in common]))
    target = out["settings"]["zoomout"]["iou"] + MIN_GAIN
    passed = [k for k, v in out["settings"].items() if k.startswith("zo_dual") and v["iou"] >= target]
    out["rule"] = f"a variant goes to a CUTS run only if its mean IoU is at least {MIN_GAIN} above ZoomOut's"
    out["passed"] = passed
    out["pairs"] = common
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


def main(argv=None) -> int:
    return run_summary_main(__doc__, run, summary, argv)


if __name__ == "__main__":
    raise SystemExit(main())
