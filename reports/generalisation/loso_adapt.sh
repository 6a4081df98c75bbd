#!/usr/bin/env bash
# Template adaptation on the out-of-distribution protocol (session 14; a test reading, nothing chosen on it):
# a leave-one-subject-out model through the default pipeline without and with --adapt on the held-out
# subject's 16 test pairs (runs/ood/<subject>). RECIPE=loso_v7 (the default here): the seventh recipe's
# checkpoints, the only leave-one-subject-out models on this machine in session 14 (cat, centaur, david;
# loso_v7.sh, per-shape standardised inputs); RECIPE=loso_v5 (the protocol's recipe) trains a missing
# checkpoint first, as loso_v5.sh does.
#   [RECIPE=loso_v7|loso_v5] bash reports/generalisation/loso_adapt.sh cat centaur david   # resumable
#   -> runs/eval/${RECIPE}_adapt/<subject>/adapt-{false,true}
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
RECIPE=${RECIPE:-loso_v7}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
for s in "$@"; do
  ck=runs/$RECIPE/ckpt/loso_$s.ckpt
  if [ ! -f "$ck" ]; then
    [ "$RECIPE" = loso_v5 ] || { echo "$ck: no such checkpoint (run reports/generalisation/$RECIPE.sh $s)" >&2; exit 2; }
    $PY train.py --config configs/train/engine.yaml --fold all --no-progress --data.sources.null ../shared/data/shrec16/null \
      --data.sources.stretch 0.15 --data.sources.pairs_per_subject 24 --trainer.max_epochs 12 --data.holdout_subjects "[$s]" \
      --checkpoint.export_dir runs/loso_v5/ckpt --checkpoint.name "loso_$s.ckpt" --output.dir "runs/loso_v5/train/$s"
  fi
  for adapt in false true; do
    $PY eval.py --config configs/eval/pairs.yaml --root runs/ood/$s --init learned --refine zoomout --mask_rule expected_iou \
      --union true --views gated --adapt $adapt --cache runs/cache-adapt --checkpoint $ck --name "${RECIPE}_adapt_$s" \
      --out "runs/eval/${RECIPE}_adapt/$s/adapt-$adapt" --progress false
  done
done
