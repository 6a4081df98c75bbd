#!/usr/bin/env bash
# Leave-one-subject-out with a fifth recipe (session 7): the third recipe (loso_v3.sh) trained for
# 12 epochs instead of 5. Why: the third recipe's models under-fit their own training pairs
# (train_fit.py: 0.503 against all-ones 0.489) and every validation curve was still rising at its last
# epoch. Decided before any of its numbers: 12 epochs (the shipped recipe's count), everything else
# as loso_v3.sh; held-out subject cat for the session's budget (the first alphabetically).
#   bash reports/generalisation/loso_v5.sh cat      (resumable)
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
for s in "$@"; do
  ck=runs/loso_v5/ckpt/loso_$s.ckpt
  if [ ! -f $ck ]; then
    $PY train.py --config configs/train/engine.yaml --fold all --no-progress \
      --data.sources.null ../shared/data/shrec16/null --data.sources.stretch 0.15 \
      --data.holdout_subjects "[$s]" --data.sources.pairs_per_subject 24 --trainer.max_epochs 12 \
      --checkpoint.export_dir runs/loso_v5/ckpt --checkpoint.name loso_$s.ckpt --output.dir runs/loso_v5/train/$s
  fi
  bash reports/generalisation/loso_eval.sh loso_v5 $ck $s
done
