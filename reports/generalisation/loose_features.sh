#!/usr/bin/env bash
# Session 19's view-step change (a loosely fitted single view's camera chosen by the rank sum of the fit
# score and the network's feature agreement, ViewConfig.loose_choice "features", adopted on validation by
# experiments/views_features.py) read on the test sets. It can act only where the view step places a pair
# by a loose single view, so only the pairs the committed default records place that way are run again
# (the default pipeline, as committed otherwise); every other pair keeps its committed record, which the
# new code reproduces (the change is in that branch alone). Test readings: nothing is chosen from them.
#   bash reports/generalisation/loose_features.sh          # resumable
#   python reports/generalisation/loose_features.py collect   # -> loose_features.json, loose_features_per_pair.jsonl
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
out=runs/eval/loose_features
s19='{rigid_agreement: null}'   # session 19's default view step (session 20 added the rigid image by agreement)
names() { $PY reports/generalisation/loose_features.py names "$@"; }
for s in ${SUBJECTS:-cat centaur david dog horse michael victoria wolf}; do
  [ "$(names loso $s)" = "[]" ] && continue   # an empty list would select every pair
  $PY eval.py --config configs/eval/pairs.yaml --root runs/ood/$s --init learned --refine zoomout \
    --mask_rule expected_iou --union true --views gated --second_opinion proposals --view "$s19" \
    --checkpoint runs/loso_v5/ckpt/loso_$s.ckpt --name "loso_v5_$s" --names "$(names loso $s)" \
    --out $out/loso/$s --progress false
done
for dec in 1 0.1; do
  [ "$(names cuts $dec)" = "[]" ] && continue
  $PY eval.py --config configs/eval/default.yaml --fold all --init learned --refine zoomout --mask_rule expected_iou \
    --union true --views gated --second_opinion proposals --view "$s19" --checkpoint 'checkpoints/nested_fold{fold}.ckpt' \
    --decimate $dec --names "$(names cuts $dec)" --out $out/cuts-$dec --no-progress
done
# the synthetic benchmark and the demo pair: no pair placed by a loose single view in their committed
# records (views_region rigid or none), so nothing to run again
