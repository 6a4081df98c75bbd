#!/usr/bin/env bash
# The network design choices of the CUTS folds re-made under the nested protocol (issue 16): each
# alternative that was once rejected on fold 0's *test* IoU is trained on fold 0's training folds with
# configs/train/nested.yaml (every other setting equal, same seed and epochs) and compared with the
# shipped design (checkpoints/nested_fold0.ckpt, runs/train-nested/fold0) by the best validation IoU
# on the nested validation pairs (engine cuts of the null shapes; no CUTS partial). Test IoU is not read.
#   bash reports/eval/nested/design.sh     # resumable; then python reports/eval/nested/design_collect.py
set -euo pipefail
cd "$(dirname "$0")/../../.."
PY=${PY:-python}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
declare -A variants=(
  [xyz]="--model.features xyz"
  [no_match_score]="--model.match_score false"
  [no_infonce]="--loss.correspondence 0"
)
for v in xyz no_match_score no_infonce; do
  if [ -f "runs/train-nested-design/$v/fold0/report.json" ]; then echo "== $v done"; continue; fi
  echo "== $(date -Is) $v"
  # shellcheck disable=SC2086
  $PY train.py --config configs/train/nested.yaml --fold 0 --no-progress --resume auto ${variants[$v]} \
      --checkpoint.export_dir runs/nested_design/ckpt --checkpoint.name "fold0_$v.ckpt" \
      --output.dir "runs/train-nested-design/$v"
done
echo "== $(date -Is) done"
