#!/usr/bin/env bash
# The nested CUTS table with the network design that design.sh's validation chose (issue 16): the
# design's fold-0 model is design.sh's own; folds 1 and 2 are trained here with the same arguments,
# then all 120 shapes are evaluated (network alone, + ZoomOut, + dual) into runs/eval/nested-redesign/.
#   bash reports/eval/nested/redesign.sh VARIANT "TRAIN ARGS"    e.g. no_match_score "--model.match_score false"
set -euo pipefail
cd "$(dirname "$0")/../../.."
PY=${PY:-python}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
v=$1 args=$2
for k in 1 2; do
  [ -f "runs/train-nested-design/$v/fold$k/report.json" ] && continue
  # shellcheck disable=SC2086
  $PY train.py --config configs/train/nested.yaml --fold $k --no-progress --resume auto $args \
      --checkpoint.export_dir runs/nested_design/ckpt --checkpoint.name "fold${k}_$v.ckpt" \
      --output.dir "runs/train-nested-design/$v"
done
for s in "network-alone off" "learned-zoomout zoomout" "learned-dual dual"; do
  read -r name refine <<< "$s"
  $PY eval.py --config configs/eval/default.yaml --fold all --init learned --refine "$refine" \
      --checkpoint "runs/nested_design/ckpt/fold{fold}_$v.ckpt" --out "runs/eval/nested-redesign/$name" --no-progress
done
