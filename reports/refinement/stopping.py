"""The refinement's stopping rule measured against the 150-iteration result on all 120 CUTS shapes.

    python eval.py --config configs/eval/default.yaml --fold all --init learned --refine dual \
        --refine_settings.stall_window 10 --out runs/eval/stall/stall10
    python eval.py --config configs/eval/default.yaml --fold all --init learned --refine dual \
        --out runs/eval/stall/iter150
    python reports/refinement/stopping.py

Both start from the shipped fold checkpoints' masks (each shape with the model of the folds it was
not trained on) and differ only in the rule: the caps alone (150 iterations, 60 s) or the stall rule
(stop when the best cost falls by less than 0.1 % over 10 iterations; fixed before measuring, not
tuned). Writes ``reports/refinement/stopping.json`` (means, medians, per-shape records).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
RUNS = {"iter150": REPO / "runs/eval/stall/iter150", "stall10": REPO / "runs/eval/stall/stall10"}
KEYS = ("name", "cls", "fold", "iou", "init_iou", "all_ones_iou", "random_region_iou", "refine_s",
        "refine_iterations", "refine_eigen_s", "refine_cost")


def main() -> int:
    recs = {k: {p.stem: json.loads(p.read_text()) for p in (d / "per_shape").glob("*.json")} for k, d in RUNS.items()}
    names = sorted(set(recs["iter150"]) & set(recs["stall10"]))
    out = {"command": __doc__.split("\n\n")[1].strip(), "n_shapes": len(names), "settings": {}}
    for k in RUNS:
        r = [recs[k][n] for n in names]
        out["settings"][k] = {
            "mean_iou": float(np.mean([x["iou"] for x in r])),
            "mean_init_iou": float(np.mean([x["init_iou"] for x in r])),
            "median_refine_s": float(np.median([x["refine_s"] for x in r])),
            "median_iterations": float(np.median([x["refine_iterations"] for x in r])),
            "all_ones_iou": float(np.mean([x["all_ones_iou"] for x in r])),
            "random_region_iou": float(np.mean([x["random_region_iou"] for x in r])),
            "per_shape": [{key: x.get(key) for key in KEYS} for x in r],
        }
    a, b = out["settings"]["iter150"], out["settings"]["stall10"]
    diff = [recs["stall10"][n]["iou"] - recs["iter150"][n]["iou"] for n in names]
    out["stall_minus_iter150"] = {"mean_iou": b["mean_iou"] - a["mean_iou"], "worst_shape": float(min(diff)),
                                  "best_shape": float(max(diff)),
                                  "time_ratio": b["median_refine_s"] / a["median_refine_s"]}
    out["network_plus_dual_worse_than_network_by_0.01"] = {
        k: int(sum(x["iou"] < x["init_iou"] - 0.01 for x in out["settings"][k]["per_shape"])) for k in RUNS}
    path = REPO / "reports" / "refinement" / "stopping.json"
    path.write_text(json.dumps(out, indent=1))
    print(json.dumps({k: {m: v for m, v in s.items() if m != "per_shape"} for k, s in out["settings"].items()}
                     | {"diff": out["stall_minus_iter150"]}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
