#!/usr/bin/env bash
# Leave-one-subject-out with a twelfth recipe (session 26): the eighth (loso_v8.sh) with every training draw's
# two shapes warped independently by a smooth random warp of space (data.sources.warp 0.3:
# mmpartial.data.sources.warped, local lengths changed by up to about 30 %, differently in each part; on top
# of the eighth's global stretch 0.15). Why: sessions 24-25 found the network fitting its seven training
# subjects' shapes, not matching (longer training: better on their other draws, worse on unseen subjects),
# and session 26's probe (experiments/pushforward_probe.py) found its learned *features* no better at matching
# an unseen subject than its mask head. A warp makes every draw a slightly different subject, so that what
# the network can memorise is less and what it must match is more. Decided before any of its numbers; trains
# only: the rule and the validation are experiments/recipe_v12.py.
#   bash reports/generalisation/loso_v12.sh cat michael        (resumable)
set -euo pipefail
cd "$(dirname "$0")/../.."
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
source reports/generalisation/loso_common.sh
for s in "$@"; do
  loso_train loso_v12 "$s" --data.sources.null ../shared/data/shrec16/null --data.sources.stretch 0.15 \
    --data.sources.warp 0.3 --data.sources.pairs_per_subject 72 --trainer.max_epochs 5
done
