#!/usr/bin/env bash
# CUTS 3-fold table under the nested protocol (issue 16): train each fold with configs/train/nested.yaml
# (checkpoint chosen on engine cuts of the SHREC'16 null shapes, never a CUTS partial), evaluate its
# test fold, then write reports/eval/nested/{summary.json,per_shape.jsonl}.
#   bash reports/eval/nested/run.sh      # resumable: a trained fold and an evaluated shape are skipped
# Settings: network-alone (--init learned --refine off), learned-zoomout (--refine zoomout),
# learned-dual (--refine dual); baselines (all-ones, random region) on. The multistart settings of
# reports/eval/run.sh are not re-run (about 1 h each on this 2-core machine; they use no checkpoint).
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-python}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
runs=runs/eval/nested
settings=("network-alone off" "learned-zoomout zoomout" "learned-dual dual"
          "learned-dual-nested dual --refine_config configs/refine/nested.yaml"  # session 5: nested choices.py
          "learned-dual-fullres dual --refine_settings.n_work null")  # session 7: full resolution (~13 s a shape)
evaluate() {  # fold (0, 1, 2 or all) [checkpoint pattern] [output folder]
  local fold=$1 ckpt=${2:-'checkpoints/nested_fold{fold}.ckpt'} out=${3:-$runs} s name refine
  for s in "${settings[@]}"; do
    read -r name refine rest <<< "$s"
    echo "== $(date -Is) eval $name fold $fold ($ckpt)"
    # shellcheck disable=SC2086
    $PY eval.py --config configs/eval/default.yaml --fold "$fold" --init learned --refine "$refine" $rest \
        --checkpoint "$ckpt" --out "$out/$name" --no-progress
  done
}
for k in 0 1 2; do
  if [ -f checkpoints/nested_fold$k.ckpt ] && [ -f runs/train-nested/fold$k/report.json ]; then
    echo "== fold $k already trained"
  else
    echo "== $(date -Is) train fold $k"
    $PY train.py --config configs/train/nested.yaml --fold $k --resume auto --no-progress
  fi
  evaluate $k
done
evaluate all   # every shape is already there: writes the 120-shape summaries
# the historical checkpoints (chosen on the test fold) through the same settings and code, so that a
# difference from the rows above is the checkpoint choice alone (summary.json: previous_protocol.same_code_rerun)
evaluate all 'checkpoints/fold{fold}.ckpt' runs/eval/nested-baseline
$PY reports/eval/nested/collect.py
echo "== $(date -Is) done"
