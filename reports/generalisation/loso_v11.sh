#!/usr/bin/env bash
# Leave-one-subject-out with an eleventh recipe (session 25): the ninth (loso_v9.sh: the eighth with new engine
# draws every epoch) trained twice as long, 10 epochs (6090 optimiser steps), cycling through its five blocks
# of draws (data.sources.redraw_cycle 5: epoch e trains on draws 72 (e mod 5) .. 72 (e mod 5) + 71 of each
# subject's stream): 360 distinct draws a subject, each seen twice. Why: the eighth's and the ninth's
# trainings still lower their training and validation losses steeply at their last epoch (under-trained at
# about 3000 steps), and at twice the steps the eighth's 72 draws would be seen 10 times each (session 24's
# probe: the network memorises what it sees often). Decided before any of its numbers; trains only: the
# rule and the validation are experiments/recipe_v11.py.
#   bash reports/generalisation/loso_v11.sh cat michael        (resumable: --resume auto)
set -euo pipefail
cd "$(dirname "$0")/../.."
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
source reports/generalisation/loso_common.sh
for s in "$@"; do
  loso_train loso_v11 "$s" --data.sources.null ../shared/data/shrec16/null --data.sources.stretch 0.15 \
    --data.sources.pairs_per_subject 72 --data.sources.redraw true --data.sources.redraw_cycle 5 \
    --trainer.max_epochs 10
done
