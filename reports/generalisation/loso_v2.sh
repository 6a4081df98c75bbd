#!/usr/bin/env bash
# Leave-one-subject-out with the second recipe (session 4, decided before any of its numbers): WKS input
# (ahead of HKS at every epoch of the design study's procedural validation), twice the engine pairs per
# subject and 3 epochs (validation peaked in the first epochs of every earlier training).
#   bash reports/generalisation/loso_v2.sh cat centaur ...     (resumable; two queues can run side by side)
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
for s in "$@"; do
  ck=runs/loso_v2/ckpt/loso_$s.ckpt
  if [ ! -f $ck ]; then
    $PY train.py --config configs/train/engine.yaml --fold all --no-progress --model.features wks \
      --data.holdout_subjects "[$s]" --data.sources.pairs_per_subject 48 --trainer.max_epochs 3 \
      --checkpoint.export_dir runs/loso_v2/ckpt --checkpoint.name loso_$s.ckpt --output.dir runs/loso_v2/train/$s
  fi
  bash reports/generalisation/loso_eval.sh loso_v2 $ck $s
done
