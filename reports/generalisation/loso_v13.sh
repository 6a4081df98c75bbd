#!/usr/bin/env bash
# Leave-one-subject-out with a thirteenth recipe (session 26): the eighth (loso_v8.sh) with dropout 0.5 in the
# DiffusionNet MLPs (model.dropout; 0 until now; 0.5 is the DiffusionNet reference implementation's value, not
# tuned). Why: session 25's eleventh recipe trained twice as long and fitted the training subjects' other draws
# better (0.607 against 0.596) while falling on unseen subjects; session 26's warp (twelfth) did not stop it.
# The standard answer to a model that fits its training subjects at the cost of new ones is regularisation.
# Same draws as the eighth (its operators are cached). Decided before any of its numbers; trains only: the rule
# and the validation are experiments/recipe_v13.py.
#   bash reports/generalisation/loso_v13.sh cat michael        (resumable)
set -euo pipefail
cd "$(dirname "$0")/../.."
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
source reports/generalisation/loso_common.sh
for s in "$@"; do
  loso_train loso_v13 "$s" --data.sources.null ../shared/data/shrec16/null --data.sources.stretch 0.15 \
    --data.sources.pairs_per_subject 72 --trainer.max_epochs 5 --model.dropout 0.5
done
