#!/usr/bin/env bash
# Leave-one-subject-out with a ninth recipe (session 25): the eighth (loso_v8.sh: 72 engine draws a subject,
# 5 epochs, stretch 0.15, the null shapes) with new engine draws every epoch (data.sources.redraw): epoch e
# trains on draws 72e .. 72e + 71 of each subject's seeded stream, so the 5 epochs see 360 distinct draws a
# subject, none twice, at the eighth's budget (the same 3045 optimiser steps; epoch 0 is the eighth's). Why:
# session 24's probe (the network memorises draws) and the eighth recipe's gain from three times the
# distinct draws (procedural subjects 0.491 against 0.454). Decided before any of its numbers; trains only:
# the rule and the validation are experiments/recipe_v9.py, which must pass before the protocol is read.
#   bash reports/generalisation/loso_v9.sh cat michael        (resumable: --resume auto)
set -euo pipefail
cd "$(dirname "$0")/../.."
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
source reports/generalisation/loso_common.sh
for s in "$@"; do
  loso_train loso_v9 "$s" --data.sources.null ../shared/data/shrec16/null --data.sources.stretch 0.15 \
    --data.sources.pairs_per_subject 72 --data.sources.redraw true --trainer.max_epochs 5
done
