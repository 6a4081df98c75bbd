#!/usr/bin/env bash
# What session 16's spectral gradient (mmpartial/models/diffusionnet.py: the same function, rounded
# differently) changes in committed CUTS records: the nested table's network-alone and learned-zoomout
# settings re-run with the current code (same checkpoints, same settings as run.sh), then compared per
# shape with reports/eval/nested/per_shape.jsonl -> reports/eval/nested/spectral_gradient_rerun.json.
#   bash reports/eval/nested/spectral_gradient_rerun.sh     # about 5 min on 2 cores; resumable
set -euo pipefail
cd "$(dirname "$0")/../../.."
PY=${PY:-python}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
runs=runs/eval/spectral-gradient-rerun
for s in "network-alone off" "learned-zoomout zoomout"; do
  read -r name refine <<< "$s"
  for k in 0 1 2; do
    $PY eval.py --config configs/eval/default.yaml --fold "$k" --init learned --refine "$refine" \
        --checkpoint 'checkpoints/nested_fold{fold}.ckpt' --out "$runs/$name" --no-progress &
  done
  wait
done
$PY - "$runs" <<'EOF'
import json, subprocess, sys
from pathlib import Path
import numpy as np
runs = Path(sys.argv[1])
old = {(r["setting"], r["shape"]): r for r in map(json.loads, open("reports/eval/nested/per_shape.jsonl"))
       if r["protocol"] == "nested"}
out = {"command": "bash reports/eval/nested/spectral_gradient_rerun.sh",
       "commit": subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip(),
       "settings": {}, "per_shape": []}
for setting in ("network-alone", "learned-zoomout"):
    pairs = []
    for f in sorted((runs / setting / "per_shape").glob("*.json")):
        r = json.loads(f.read_text())
        o = old[(setting, r["name"])]
        pairs.append((o["iou"], r["iou"]))
        out["per_shape"].append({"setting": setting, "shape": r["name"], "iou_before": o["iou"], "iou_now": r["iou"]})
    d = np.array([b - a for a, b in pairs])
    out["settings"][setting] = {"n": len(pairs), "mean_before": float(np.mean([a for a, _ in pairs])),
                                "mean_now": float(np.mean([b for _, b in pairs])),
                                "max_abs_change": float(np.abs(d).max()), "median_abs_change": float(np.median(np.abs(d))),
                                "changed_by_more_than_0.001": int((np.abs(d) > 1e-3).sum()),
                                "changed_by_more_than_0.01": int((np.abs(d) > 1e-2).sum())}
Path("reports/eval/nested/spectral_gradient_rerun.json").write_text(json.dumps(out, indent=1) + "\n")
print(json.dumps(out["settings"], indent=1))
EOF
