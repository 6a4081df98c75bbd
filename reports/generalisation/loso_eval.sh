#!/usr/bin/env bash
# The two evaluations of a leave-one-subject-out model on its held-out subject's test set
# (runs/ood/<subject>): the network alone (threshold mask) and the default pipeline.
#   bash reports/generalisation/loso_eval.sh RECIPE CHECKPOINT SUBJECT   -> runs/eval/RECIPE/SUBJECT/...
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
recipe=$1 ck=$2 s=$3
for args in "off --mask_rule threshold:learned-off" "zoomout --mask_rule expected_iou --union true:learned-zoomout-eiou-union"; do
  # shellcheck disable=SC2086
  $PY eval.py --config configs/eval/pairs.yaml --root runs/ood/$s --init learned --refine ${args%%:*} \
    --checkpoint $ck --name "${recipe}_$s" --out "runs/eval/$recipe/$s/${args##*:}" --progress false
done
