#!/usr/bin/env bash
# The fifth leave-one-subject-out recipe's models (loso_v5.sh's training command, without its old
# evaluation), trained in sessions 21-22 to be committed (checkpoints/loso_v5/, loso_checkpoints.py): the
# models behind the earlier protocol rows lived under runs/, and this retraining (deterministic) rebuilds
# only some of them (docs/generalisation.md, "Sessions 21-22").
#   bash reports/generalisation/loso_retrain.sh victoria michael dog centaur & bash ... horse david cat wolf
#   python reports/generalisation/loso_checkpoints.py install
set -euo pipefail
cd "$(dirname "$0")/../.."
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
for s in "$@"; do
  ck=runs/loso_v5/ckpt/loso_$s.ckpt
  [ -f "$ck" ] && continue
  echo "$(date +%T) start $s"
  .venv/bin/python train.py --config configs/train/engine.yaml --fold all --no-progress \
    --data.sources.null ../shared/data/shrec16/null --data.sources.stretch 0.15 \
    --data.sources.pairs_per_subject 24 --trainer.max_epochs 12 \
    --data.holdout_subjects "[$s]" \
    --checkpoint.export_dir "runs/loso_v5/ckpt" --checkpoint.name "loso_$s.ckpt" --output.dir "runs/loso_v5/train/$s"
  echo "$(date +%T) done $s"
done
