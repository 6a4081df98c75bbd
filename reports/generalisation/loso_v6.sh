#!/usr/bin/env bash
# Leave-one-subject-out with a sixth recipe (session 8): the fifth (loso_v5.sh: the third recipe with
# 12 epochs) with a network twice as wide (model.width 128 instead of 64). Why: the third recipe's
# models under-fit their own training pairs (train_fit.py) and 12 epochs fitted the training subjects
# better without generalising much (loso_v5); capacity is the next thing the diagnosis points to.
# Affordable since the subnormal fix of SpectralDiffusion (session 8: a 12-epoch model in about 8 min
# on a quiet core). Decided before any of its numbers: width 128, everything else as loso_v5.sh;
# held-out subjects cat and david, as for the fourth and fifth recipes' first measurements; then
# centaur (the next alphabetically) with the time left in the session (dog was started and stopped).
#   bash reports/generalisation/loso_v6.sh cat david centaur      (resumable)
set -euo pipefail
cd "$(dirname "$0")/../.."
source reports/generalisation/loso_common.sh
for s in "$@"; do
  loso_run loso_v6 "$s" --data.sources.null ../shared/data/shrec16/null --data.sources.stretch 0.15 \
    --data.sources.pairs_per_subject 24 --trainer.max_epochs 12 --model.width 128
done
