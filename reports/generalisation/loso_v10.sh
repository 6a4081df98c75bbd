#!/usr/bin/env bash
# Leave-one-subject-out with a tenth recipe (session 25): the eighth (loso_v8.sh: 72 engine draws a subject,
# 5 epochs, stretch 0.15, the null shapes) with three times its learning rate (optim.lr 3e-3 instead of 1e-3;
# the same warm-up epoch and cosine decay to 5 %). Why: in both the eighth's and the ninth's trainings
# (cat and michael held out) the training and the validation loss still fall steeply at the last epoch
# (validation 6.92 -> 5.96 for the eighth, 6.92 -> 5.88 for the ninth) and the validation IoU rises to the
# end: the budget, not memorisation, binds; the ninth recipe's new draws every epoch did not help at the
# same budget (recipe_v9.json). A larger step is the cheapest way to go further in the same steps.
# Decided before any of its numbers; trains only: the rule and the validation are experiments/recipe_v10.py.
#   bash reports/generalisation/loso_v10.sh cat michael        (resumable: --resume auto)
set -euo pipefail
cd "$(dirname "$0")/../.."
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
source reports/generalisation/loso_common.sh
for s in "$@"; do
  loso_train loso_v10 "$s" --data.sources.null ../shared/data/shrec16/null --data.sources.stretch 0.15 \
    --data.sources.pairs_per_subject 72 --trainer.max_epochs 5 --optim.lr 0.003
done
