#!/usr/bin/env bash
# Leave-one-subject-out: for each subject given, train without any of its sources, then score the
# held-out model on that subject's engine test set (runs/ood/<subject>, make_sets.py).
#   bash reports/generalisation/loso.sh cat centaur ...      (resumable: done steps are skipped)
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
EPOCHS=${EPOCHS:-5}
PAIRS=${PAIRS:-24}
for s in "$@"; do
  ck=runs/loso/ckpt/loso_$s.ckpt
  [ -d runs/ood/$s ] || $PY reports/generalisation/make_sets.py --out runs/ood --subjects $s
  if [ ! -f $ck ]; then
    $PY train.py --config configs/train/engine.yaml --fold all --no-progress \
      --data.holdout_subjects "[$s]" --data.sources.pairs_per_subject $PAIRS --trainer.max_epochs $EPOCHS \
      --checkpoint.export_dir runs/loso/ckpt --checkpoint.name loso_$s.ckpt --output.dir runs/loso/train/$s
  fi
  for refine in off zoomout dual; do
    $PY eval.py --config configs/eval/pairs.yaml --root runs/ood/$s --init learned --refine $refine \
      --checkpoint $ck --name loso_$s --out "runs/eval/loso/$s/learned-$refine" --progress false
  done
done
