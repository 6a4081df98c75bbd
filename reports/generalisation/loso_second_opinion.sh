#!/usr/bin/env bash
# Step 7 of the default pipeline (session 16, the axiomatic search's second opinion) on the
# leave-one-subject-out protocol: the fifth recipe's model retrained without subject s (loso_v5.sh's
# overrides; its checkpoints from session 8 are not on this machine), then s's test set (runs/ood/s,
# make_sets.py) through the default pipeline with and without step 7 (both with the retrained model, so
# the difference is the step's alone). Subjects for session 16's budget: cat and centaur (the first two
# alphabetically; fixed before any number), then david and dog (the next two) with the time left;
# session 17: the remaining four, horse, michael, victoria and wolf (two chains of two, one thread each).
# A test reading: nothing is chosen from it.
#   bash reports/generalisation/loso_second_opinion.sh cat centaur david dog    # resumable
#   bash reports/generalisation/loso_second_opinion.sh horse michael & bash reports/generalisation/loso_second_opinion.sh victoria wolf; then
#   python reports/generalisation/loso_second_opinion.py               # -> loso_second_opinion.json
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
for s in "$@"; do
  ck=runs/loso_v5/ckpt/loso_$s.ckpt
  [ -d runs/ood/$s ] || $PY reports/generalisation/make_sets.py --out runs/ood --subjects $s
  if [ ! -f "$ck" ]; then
    $PY train.py --config configs/train/engine.yaml --fold all --no-progress \
      --data.sources.null ../shared/data/shrec16/null --data.sources.stretch 0.15 \
      --data.sources.pairs_per_subject 24 --trainer.max_epochs 12 --data.holdout_subjects "[$s]" \
      --checkpoint.export_dir runs/loso_v5/ckpt --checkpoint.name "loso_$s.ckpt" --output.dir "runs/loso_v5/train/$s"
  fi
  s16='{loose_choice: fit, rigid_agreement: null}'   # the view step of sessions 11-18 (its records' keys)
  for so in off proposals; do
    $PY eval.py --config configs/eval/pairs.yaml --root runs/ood/$s --init learned --refine zoomout \
      --mask_rule expected_iou --union true --views gated --second_opinion $so --checkpoint "$ck" --view "$s16" \
      --name "loso_v5_$s" --out "runs/eval/loso_second_opinion/$s/$so" --progress false
  done
done
