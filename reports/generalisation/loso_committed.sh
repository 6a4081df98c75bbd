#!/usr/bin/env bash
# The leave-one-subject-out protocol read with the committed models (checkpoints/loso_v5/, session 21's
# retraining; loso_checkpoints.py): the default pipeline, the network alone and the network refined by the
# dual alignment or by ZoomOut on every subject's test set (runs/ood/<subject>, make_sets.py), so that the protocol's rows can be rebuilt from a clean checkout.
# A test reading: nothing is chosen from it.
#   bash reports/generalisation/loso_committed.sh [SUBJECT ...]      # resumable; JOBS=2 for two workers
#   python reports/generalisation/loso_committed.py                  # -> loso_committed.json, _per_pair.jsonl
# RECIPE=loso_v8 (session 24): the same with the eighth recipe's committed models (checkpoints/loso_v8/),
# into runs/eval/loso_v8_committed; then loso_committed.py --recipe loso_v8.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
RECIPE=${RECIPE:-loso_v5}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
$PY reports/generalisation/loso_checkpoints.py restore --recipe "$RECIPE" > /dev/null
if [ "$RECIPE" = loso_v5 ]; then out=runs/eval/loso_committed; else out=runs/eval/${RECIPE}_committed; fi
for s in ${@:-cat centaur david dog horse michael victoria wolf}; do
  ck=runs/$RECIPE/ckpt/loso_$s.ckpt
  [ -f "$ck" ] || { echo "no committed model for $s"; continue; }
  [ -d runs/ood/$s ] || $PY reports/generalisation/make_sets.py --out runs/ood --subjects $s
  $PY eval.py --config configs/eval/pairs.yaml --root runs/ood/$s --init learned --refine off --mask_rule threshold \
    --checkpoint $ck --name "${RECIPE}_$s" --out $out/$s/network --progress false ${JOBS:+--jobs $JOBS}
  $PY eval.py --config configs/eval/pairs.yaml --root runs/ood/$s --init learned --refine zoomout \
    --mask_rule expected_iou --union true --views gated --second_opinion proposals \
    --checkpoint $ck --name "${RECIPE}_$s" --out $out/$s/default --progress false ${JOBS:+--jobs $JOBS}
  # issue 13's out-of-distribution line: the network's mask (p >= 0.5) refined by the dual alignment or by ZoomOut
  for refine in dual zoomout; do
    $PY eval.py --config configs/eval/pairs.yaml --root runs/ood/$s --init learned --refine $refine --mask_rule threshold \
      --checkpoint $ck --name "${RECIPE}_$s" --out $out/$s/$refine --progress false ${JOBS:+--jobs $JOBS}
  done
done
