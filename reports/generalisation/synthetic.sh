#!/usr/bin/env bash
# Protocol part (c): make_benchmark(seed=0) (3 classes x 2 poses x 2 partials, 2000 vertices; no model trained
# on it) with the shipped model: network alone, + ZoomOut, + dual, the default pipeline before session 11
# (expected-IoU mask ∪ ZoomOut) and the default since (views: gated first). Resumable.
#   bash reports/generalisation/synthetic.sh     # -> reports/generalisation/synthetic/ (then python reports/tables.py)
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
common=(--config configs/eval/synthetic.yaml --init learned
        --synthetic "{seed: 0, n_classes: 3, poses_per_class: 2, partials_per_pose: 2, n_vertices: 2000}"
        --baselines.n_draws 10 --checkpoint mmpartial/models/shipped/default.ckpt --progress false)
out=runs/eval/synthetic-default
$PY eval.py "${common[@]}" --refine off --out $out/learned-off
$PY eval.py "${common[@]}" --refine zoomout --out $out/learned-zoomout
$PY eval.py "${common[@]}" --refine dual --refine_settings "{}" --out $out/learned-dual
$PY eval.py "${common[@]}" --refine zoomout --mask_rule expected_iou --union true --out $out/learned-default
$PY eval.py "${common[@]}" --refine zoomout --mask_rule expected_iou --union true --views gated --out $out/learned-gated
$PY eval.py --collect $out/learned-off $out/learned-zoomout $out/learned-dual $out/learned-default $out/learned-gated \
  --labels network zoomout dual default gated --out reports/generalisation/synthetic
