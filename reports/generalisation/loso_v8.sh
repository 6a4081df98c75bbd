#!/usr/bin/env bash
# Leave-one-subject-out with an eighth recipe (session 24): the fifth (loso_v5.sh) with three times the
# distinct engine pairs per subject (72 instead of 24) and 5 epochs instead of 12, about the same number of
# optimiser steps (7 x 72 + 105 CUTS = 609 pairs x 5 = 3045 against 273 x 12 = 3276). Why: session 24's
# over-fitting probe (docs/generalisation.md "Session 24") trained the network on 8 engine pairs and it
# fitted them (IoU 0.91, all-ones 0.51) while other draws of the same two subjects stayed at its first
# epoch's 0.68: the network memorises draws; with 24 draws a subject, seen 12 times each, it does neither
# (train_fit.json: barely above all-ones on its own training pairs). More distinct draws at the same
# budget is the data-side answer. Decided before any of its numbers; trains only (no test reading): the
# rule and the validation are experiments/recipe_v8.py, which must pass before the protocol is read.
#   bash reports/generalisation/loso_v8.sh cat michael        (resumable: --resume auto)
set -euo pipefail
cd "$(dirname "$0")/../.."
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
source reports/generalisation/loso_common.sh
for s in "$@"; do
  loso_train loso_v8 "$s" --data.sources.null ../shared/data/shrec16/null --data.sources.stretch 0.15 \
    --data.sources.pairs_per_subject 72 --trainer.max_epochs 5
done
