#!/usr/bin/env bash
# Sampling density (paper Fig. 8) under the nested protocol, with per-shape records (issues 13 and 16):
# the nested fold checkpoints (checkpoints/nested_fold{0,1,2}.ckpt) on all 120 CUTS shapes with the
# full shapes' vertices kept at 100 / 50 / 25 / 10 % (eval.py --decimate), four settings: network alone,
# + ZoomOut, + dual refinement, and the default pipeline (expected-IoU mask ∪ ZoomOut).
#   bash reports/eval/nested/density.sh     # resumable; then python reports/eval/nested/density_collect.py
set -euo pipefail
cd "$(dirname "$0")/../../.."
PY=${PY:-python}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
ckpt='checkpoints/nested_fold{fold}.ckpt'
settings=("network-alone --refine off" "learned-zoomout --refine zoomout" "learned-dual --refine dual"
          "default-pipeline --refine zoomout --mask_rule expected_iou --union true")
for p in 100 50 25 10; do
  for s in "${settings[@]}"; do
    read -r name rest <<< "$s"
    if [ "$p" = 100 ] && [ "$name" != default-pipeline ]; then continue; fi  # in runs/eval/nested already
    dec=(); [ "$p" = 100 ] || dec=(--decimate "0.$p")
    echo "== $(date -Is) $name at $p %"
    # shellcheck disable=SC2086
    $PY eval.py --config configs/eval/default.yaml --fold all --init learned $rest "${dec[@]}" \
        --checkpoint "$ckpt" --out "runs/eval/nested-density/$name-$p" --no-progress
  done
done
echo "== $(date -Is) done"
